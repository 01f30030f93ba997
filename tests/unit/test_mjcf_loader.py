"""twin.mjcf loader: paths, scenes, name-to-id resolution and its error messages."""

from __future__ import annotations

import dataclasses
import math
import os

import mujoco
import numpy as np
import pytest

from twin import mjcf
from twin.core.errors import ParameterError
from twin.mjcf import (
    MJCF_DIR,
    STATION_NAMES,
    STATION_OPTIONAL_NAMES,
    StationIds,
    known_parts,
    list_scenes,
    load_model,
    mjcf_path,
    set_ema_drive,
    station_ids,
    update_screw_invweight,
)

RIG_TIMESTEP_S = 1e-4  # [AL] 3.3


def test_known_parts_and_paths():
    assert {"load_cylinder", "ema_station", "sha_station"} <= set(known_parts())
    assert "common" not in known_parts()
    for part in known_parts():
        scene = mjcf_path(part)
        alone = mjcf_path(part, scene=False)
        assert scene == MJCF_DIR / part / "scene.xml" and scene.is_absolute()
        assert alone == MJCF_DIR / part / f"{part}.xml"
        assert scene in list_scenes()


def test_list_scenes_finds_every_scene_file():
    assert list_scenes() == sorted(MJCF_DIR.glob("*/scene.xml"))
    assert all(p.is_absolute() for p in list_scenes())


@pytest.mark.parametrize("part", known_parts())
@pytest.mark.parametrize("scene", (True, False))
def test_every_part_compiles_alone_and_in_its_scene(part, scene):
    model = load_model(part, scene=scene)
    assert isinstance(model, mujoco.MjModel)
    if scene:
        assert model.opt.timestep == pytest.approx(RIG_TIMESTEP_S)


def test_unknown_part_raises_parameter_error_listing_known_parts():
    with pytest.raises(ParameterError, match="unknown MJCF part 'rudder_station'") as err:
        mjcf_path("rudder_station")
    for part in known_parts():
        assert part in str(err.value)
    with pytest.raises(ParameterError, match="unknown MJCF part"):
        load_model("common")
    assert isinstance(err.value, ValueError)


@pytest.mark.parametrize("station", ("ema_station", "sha_station"))
def test_station_ids_resolves_every_field(station):
    model = load_model(station)
    ids = station_ids(model)
    assert isinstance(ids, StationIds)
    by_name = {
        "surface_hinge": ids.surface_hinge_joint,
        "dut_slide": ids.dut_slide_joint,
        "load_rod_slide": ids.load_rod_joint,
        "load_load_cell_slide": ids.load_cell_joint,
    }
    for name, joint in by_name.items():
        assert model.joint(name).id == joint
        assert model.jnt_qposadr[joint] == getattr(ids, f"{_field(name)}_qpos")
        assert model.jnt_dofadr[joint] == getattr(ids, f"{_field(name)}_dof")
    assert model.equality("dut_lock").id == ids.dut_lock_eq
    assert model.equality("dut_pin").id == ids.dut_pin_eq
    assert model.equality("load_pin").id == ids.load_pin_eq
    assert model.actuator("load_force").id == ids.load_force_actuator
    assert model.actuator("dut_force").id == ids.dut_force_actuator
    assert model.body("surface").id == ids.surface_body
    sites = {
        "hinge_axis": ids.hinge_site,
        "arm_load_pin": ids.arm_load_pin_site,
        "arm_dut_pin": ids.arm_dut_pin_site,
        "load_trunnion": ids.load_trunnion_site,
        "dut_trunnion_site": ids.dut_trunnion_site,
        "load_rod_eye": ids.load_rod_eye_site,
        "dut_rod_eye": ids.dut_rod_eye_site,
    }
    for name, site in sites.items():
        assert model.site(name).id == site
    # The EMA drive: resolved on the EMA station, -1 on the SHA station.
    drive = (
        ids.dut_rotor_qpos,
        ids.dut_rotor_dof,
        ids.dut_rotor_joint,
        ids.dut_screw_eq,
        ids.dut_motor_actuator,
    )
    if station == "ema_station":
        rotor = model.joint("dut_rotor_hinge")
        assert drive == (
            rotor.qposadr[0],
            rotor.dofadr[0],
            rotor.id,
            model.equality("dut_screw").id,
            model.actuator("dut_motor").id,
        )
    else:
        assert drive == (-1,) * 5
        assert model.nu == 2 and model.neq == 3  # dut_force, load_force; pins and lock
    # Every field is an int and the struct is frozen.
    assert all(isinstance(getattr(ids, f.name), int) for f in dataclasses.fields(ids))
    with pytest.raises(dataclasses.FrozenInstanceError):
        ids.surface_body = 0  # type: ignore[misc]


def test_station_ids_fields_match_the_name_tables():
    fields = {f.name for f in dataclasses.fields(StationIds)}
    expected = set()
    for key, (kind, _) in {**STATION_NAMES, **STATION_OPTIONAL_NAMES}.items():
        expected |= {f"{key}_qpos", f"{key}_dof", f"{key}_joint"} if kind == "joint" else {key}
    assert fields == expected
    # The optional fields default to -1, so older constructions keep working.
    defaults = {f.name: f.default for f in dataclasses.fields(StationIds)}
    assert all(defaults[f"dut_rotor_{s}"] == -1 for s in ("qpos", "dof", "joint"))
    assert defaults["dut_screw_eq"] == defaults["dut_motor_actuator"] == -1


def test_load_model_applies_the_screw_fix_only_where_there_is_a_screw():
    ema = load_model("ema_station")
    raw = mujoco.MjModel.from_xml_path(str(mjcf_path("ema_station")))
    ids = station_ids(ema)
    c = ema.eq_data[ids.dut_screw_eq, 1]
    # As compiled: 1 / (rotor body inertia 1e-6 kg m^2); fixed: C^2 times that.
    assert raw.dof_invweight0[ids.dut_rotor_dof] == pytest.approx(1e6, rel=1e-9)
    assert ema.dof_invweight0[ids.dut_rotor_dof] == pytest.approx(c**2 * 1e6, rel=1e-9)
    others = np.arange(ema.nv) != ids.dut_rotor_dof
    np.testing.assert_array_equal(ema.dof_invweight0[others], raw.dof_invweight0[others])
    assert update_screw_invweight(ema) == [ids.dut_screw_eq]  # idempotent
    assert ema.dof_invweight0[ids.dut_rotor_dof] == pytest.approx(c**2 * 1e6, rel=1e-9)
    for part in ("sha_station", "load_cylinder"):
        model = mujoco.MjModel.from_xml_path(str(mjcf_path(part)))
        before = model.dof_invweight0.copy()
        assert update_screw_invweight(model) == []
        np.testing.assert_array_equal(model.dof_invweight0, before)
        np.testing.assert_array_equal(load_model(part).dof_invweight0, before)


def test_set_ema_drive_writes_the_run_time_parameters():
    model = load_model("ema_station")
    ids = station_ids(model)
    set_ema_drive(
        model,
        ids,
        screw_lead_m=0.004,
        rotor_inertia_kg_m2=1.5e-3,
        rotor_damping_n_m_s_per_rad=0.02,
    )
    c = 0.004 / (2.0 * math.pi)
    assert model.eq_data[ids.dut_screw_eq, 1] == c  # polycoef index 1 = C = L / (2 pi)
    assert model.dof_armature[ids.dut_rotor_dof] == 1.5e-3
    assert model.dof_damping[ids.dut_rotor_dof] == 0.02
    # (M^-1)_rr with the armature: 1 / (1.5e-3 + 1e-6) kg m^2 (the rotor is on the barrel axis).
    assert model.dof_invweight0[ids.dut_rotor_dof] == pytest.approx(c**2 / 1.501e-3, rel=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    (
        ({"screw_lead_m": 0.0}, r"screw_lead_m = 0.0 m: must be finite and > 0"),
        ({"screw_lead_m": -0.005}, r"screw_lead_m = -0.005 m"),
        ({"rotor_inertia_kg_m2": -1e-3}, r"rotor_inertia_kg_m2 = -0.001 kg m\^2: .* >= 0"),
        ({"rotor_inertia_kg_m2": math.nan}, r"rotor_inertia_kg_m2 = nan"),
        ({"rotor_damping_n_m_s_per_rad": -0.1}, r"rotor_damping_n_m_s_per_rad = -0.1 N m s/rad"),
    ),
)
def test_set_ema_drive_rejects_bad_values(kwargs, match):
    model = load_model("ema_station")
    ids = station_ids(model)
    before = (model.eq_data.copy(), model.dof_armature.copy(), model.dof_damping.copy())
    args = {"screw_lead_m": 0.005, "rotor_inertia_kg_m2": 2e-3} | kwargs
    with pytest.raises(ParameterError, match=match):
        set_ema_drive(model, ids, **args)
    np.testing.assert_array_equal(model.eq_data, before[0])
    np.testing.assert_array_equal(model.dof_armature, before[1])
    np.testing.assert_array_equal(model.dof_damping, before[2])


def test_set_ema_drive_on_the_sha_station_names_the_model():
    model = load_model("sha_station")
    with pytest.raises(ParameterError, match="'sha_station_scene' has no EMA drive"):
        set_ema_drive(model, station_ids(model), screw_lead_m=0.005, rotor_inertia_kg_m2=2e-3)


def _field(joint_name: str) -> str:
    return {
        "surface_hinge": "surface_hinge",
        "dut_slide": "dut_slide",
        "load_rod_slide": "load_rod",
        "load_load_cell_slide": "load_cell",
    }[joint_name]


def test_load_cylinder_part_names():
    model = load_model("load_cylinder")
    for body in ("barrel", "rod", "load_cell"):
        model.body(body)
    for joint in ("rod_slide", "load_cell_slide"):
        model.joint(joint)
    for site in ("trunnion", "rod_eye"):
        model.site(site)
    model.actuator("force")
    for sensor in ("rod_slide_pos", "rod_slide_vel", "load_cell_slide_pos", "load_cell_slide_vel"):
        model.sensor(sensor)
    # The barrel is welded to the world in the scene; the hydraulic force moves rod + load cell.
    assert model.body("barrel").parentid[0] == 0 and model.body("barrel").jntnum[0] == 0
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    rod_dof = model.joint("rod_slide").dofadr[0]
    assert data.M[model.dof_Madr[rod_dof]] == pytest.approx(3.0 + 1.5)


def test_station_ids_with_missing_prefix_names_element_and_model():
    model = load_model("ema_station")
    with pytest.raises(ParameterError) as err:
        station_ids(model, prefix="ema_l_")
    message = str(err.value)
    assert "'ema_l_surface_hinge'" in message
    assert "joint" in message
    assert "'ema_station_scene'" in message


def test_station_ids_with_prefix_in_a_two_station_rig():
    """Later rigs attach whole stations with a prefix; every station resolves on its own."""
    rig = mujoco.MjSpec()
    rig.modelname = "two_station_rig"
    # Same options as the station, otherwise MuJoCo 4 warns about an attach conflict.
    rig.option.timestep = RIG_TIMESTEP_S
    rig.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    stations = (("ema_l_", "ema_station", -1.0), ("ema_r_", "ema_station", 1.0))
    stations += (("sha_l_", "sha_station", -3.0),)
    for prefix, part, y_m in stations:
        station = mujoco.MjSpec.from_file(str(mjcf_path(part, scene=False)))
        frame = rig.worldbody.add_frame(name=f"{prefix}frame", pos=[0.0, y_m, 0.0])
        rig.attach(station, prefix=prefix, frame=frame)
    model = rig.compile()
    left, right = station_ids(model, "ema_l_"), station_ids(model, "ema_r_")
    sha = station_ids(model, "sha_l_")
    assert model.joint("ema_l_load_load_cell_slide").id == left.load_cell_joint
    assert model.actuator("ema_r_load_force").id == right.load_force_actuator
    assert model.equality("ema_r_dut_screw").id == right.dut_screw_eq
    assert model.joint("sha_l_dut_slide").id == sha.dut_slide_joint and sha.dut_screw_eq == -1
    assert left.surface_hinge_qpos != right.surface_hinge_qpos
    # A compiled spec has MuJoCo's soft screws; the fix finds them by type, whatever the prefix.
    assert update_screw_invweight(model) == sorted([left.dut_screw_eq, right.dut_screw_eq])
    with pytest.raises(ParameterError, match="'two_station_rig' has no joint"):
        station_ids(model)


def test_station_ids_on_a_model_without_a_station():
    model = load_model("load_cylinder")
    with pytest.raises(ParameterError, match="'load_cylinder_scene' has no joint named"):
        station_ids(model)


def test_public_names_are_exported():
    for name in mjcf.__all__:
        assert hasattr(mjcf, name)


@pytest.mark.xfail(
    strict=True,
    raises=ValueError,
    reason="MuJoCo 4.0.1 resolves <asset><model file> of an included file twice against the "
    "model directory when the top-level file is a relative path; load_model uses absolute paths",
)
def test_scene_with_attached_part_loads_from_a_relative_path(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo may write MUJOCO_LOG.TXT into the working directory
    relative = os.path.relpath(mjcf_path("ema_station"), tmp_path)
    mujoco.MjModel.from_xml_path(relative)
