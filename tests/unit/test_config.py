"""The configuration tree is the object tree (issue 14): shared and per-station sections, the
precedence of layers, ``extends``, refusals of keys that nothing would read, ``twin show`` and
the generated key reference."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from twin.campaign import load_campaign
from twin.cli import main
from twin.config import list_scenarios, load_scenario, scenario_from_dict
from twin.config.show import key_reference, show_scenario
from twin.controllers.slots import FB_LOAD_PRESSURE, FB_MIX_EKF, FC_FB, FC_KP, FF_ON
from twin.core.errors import ScenarioError
from twin.experiments import create_experiment
from twin.hydraulics.slots import HP_VA0, HP_VCA, HP_XMODEL

DOCS = Path(__file__).resolve().parents[2] / "docs" / "scenario-keys.md"
MISSION_SET = {"hydraulics.cylinder.extra_volume_a_m3": 2.5e-3,
               "controller.proportional_gain_1_n": 3e-5}  # fmt: skip
SHORT_MISSION = {"run.duration_s": 0.02, "flight.settle_s": 0.02, "run.log_rate_hz": 10000.0}


def _rows(name: str, over: dict | None = None):
    return create_experiment(load_scenario(name, over)).pk


def test_key_reference_is_current():
    """docs/scenario-keys.md is generated: python -m twin.config.show writes it again."""
    assert DOCS.read_text() == key_reference()


@pytest.mark.parametrize("name", sorted(list_scenarios()))
def test_show_prints_toml_that_loads_back_as_the_same_scenario(name):
    sc = load_scenario(name)
    text = show_scenario(sc)
    again = scenario_from_dict(tomllib.loads(text))
    assert again.to_dict() == sc.to_dict()


def test_the_command_of_the_issue_reaches_all_five_stations(tmp_path):
    """twin run mission-roll-pitch --set hydraulics.cylinder.extra_volume_a_m3=2.5e-3 --set
    controller.proportional_gain_1_n=3e-5: every station's packed circuit and controller take
    them, and the logged chamber A volume at t = 0 is the basic one plus 2.5 L."""
    base, new = _rows("mission-roll-pitch"), _rows("mission-roll-pitch", MISSION_SET)
    lumped = [0, 1, 4]  # the SHA stations; the EMA stations hold theirs in containers (Fig. 29)
    np.testing.assert_allclose(new.hp[lumped, HP_VA0] - base.hp[lumped, HP_VA0], 2.5e-3, rtol=0,
                               atol=1e-15)  # fmt: skip
    np.testing.assert_array_equal(new.hp[[2, 3], HP_VCA], 2.5e-3)
    np.testing.assert_array_equal(new.cp[:, FC_KP], 3e-5)
    runs = {}
    for tag, over in (("base", {}), ("set", MISSION_SET)):
        sc = load_scenario("mission-roll-pitch", {**SHORT_MISSION, **over})
        runs[tag] = create_experiment(sc).run(tmp_path / tag).results
    for st in ("ihl", "ihr", "rud"):
        v0 = runs["base"][f"{st}.vol_a"][0]
        assert v0 == pytest.approx(0.145e-3, rel=0.02)  # the basic volume, half of 2.9e-4 m^3
        assert runs["set"][f"{st}.vol_a"][0] == pytest.approx(v0 + 2.5e-3, rel=1e-12)


def test_the_same_through_a_campaign_file(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text(
        '[campaign]\nname = "m"\nscenario = "mission-roll-pitch"\n'
        'metrics = ["metrics.flight.flight_time_s"]\n'
        '[set]\n"controller.proportional_gain_1_n" = 3e-5\n'
        '[grid]\n"stations.ohr.hydraulics.cylinder.extra_volume_model" = ["container", "lumped"]\n'
    )
    camp = load_campaign(f)
    assert len(camp.cases) == 2
    pk = [_rows("mission-roll-pitch", dict(c.overrides)) for c in camp.cases]
    np.testing.assert_array_equal(pk[0].cp[:, FC_KP], 3e-5)
    diff = pk[1].hp[:, HP_VA0] - pk[0].hp[:, HP_VA0]
    np.testing.assert_allclose(diff, [0.0, 0.0, 0.0, 2.5e-3, 0.0], rtol=0, atol=1e-15)


def test_the_mission_is_al_final_rig_and_each_station_runs_with_its_own(tmp_path):
    """mission-roll-pitch is [AL]'s Figure 29 per station: the EMA side on containers with the
    mix filter and the EKF, the SHA side on the load pressure; every station's feed-forward on."""
    sc = load_scenario("mission-roll-pitch")
    pk = create_experiment(sc).pk
    names = sc.station_names
    for i, st in enumerate(names):
        ema = st in ("ohl", "ohr")
        assert pk.cp[i, FC_FB] == (FB_MIX_EKF if ema else FB_LOAD_PRESSURE), st
        assert pk.hp[i, HP_XMODEL] == (1.0 if ema else 0.0), st
        assert pk.hp[i, HP_VCA] == (2.5e-3 if ema else 0.0), st
        assert pk.fp[i, FF_ON] == 1.0, st
    out = create_experiment(load_scenario("mission-roll-pitch", SHORT_MISSION)).run(tmp_path)
    assert out.summary["status"] == "completed", out.summary["message"]
    got = out.summary["scenario_parameters"]["stations"]
    assert got["ohl"]["controller"]["feedback"] == "mix_ekf"
    assert got["rud"]["controller"]["feedback"] == "load_pressure"


def test_layers_of_precedence(tmp_path):
    """component default < part default < kind default < shared < station < --set shared
    < --set station."""
    f = tmp_path / "m.toml"
    f.write_text('extends = "mission-roll-pitch"\nname = "m"\n'
                 "[controller]\nproportional_gain_1_n = 2e-5\n"
                 "[stations.ihl.controller]\nproportional_gain_1_n = 4e-5\n")  # fmt: skip

    def kp(over=None):
        return {s.name: s.controller.proportional_gain_1_n
                for s in load_scenario(f, over).stations}  # fmt: skip

    assert load_scenario("mission-roll-pitch").station_config("ihl").controller.\
        proportional_gain_1_n == 1.594e-5  # the sha_station part's default  # fmt: skip
    from twin.config.parts import KINDS

    assert KINDS["mission"].defaults["sha_station"]["feedforward.command_delay_s"].value == 0.005
    # the mission file's station key sits above the kind's default ([AL]'s 5 ms)
    assert load_scenario("mission-roll-pitch").station_config("ihl").feedforward.\
        command_delay_s == 0.0  # fmt: skip
    # mission-roll-pitch's own station keys (the EMA side's gain for its volumes) stay above the
    # extending file's shared key
    assert kp() == {"ihl": 4e-5, "ihr": 2e-5, "ohl": 1.38e-4, "ohr": 1.38e-4, "rud": 2e-5}
    assert kp({"controller.proportional_gain_1_n": 1e-5}) == dict.fromkeys(
        ("ihl", "ihr", "ohl", "ohr", "rud"), 1e-5)  # fmt: skip
    assert kp({"controller.proportional_gain_1_n": 1e-5,
               "stations.ohr.controller.proportional_gain_1_n": 5e-5})["ohr"] == 5e-5  # fmt: skip


def test_extends_overrides_what_it_names_and_refuses_a_cycle(tmp_path):
    child = tmp_path / "child.toml"
    child.write_text('extends = "ema-dut-step"\nname = "child"\n[reference]\n'
                     "force_per_dut_position_n_m = 3e5\n")  # fmt: skip
    sc, base = load_scenario(child), load_scenario("ema-dut-step")
    assert sc.reference.force_per_dut_position_n_m == 3e5
    assert sc.dut_command == base.dut_command and sc.run == base.run
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    a.write_text('extends = "b.toml"\nname = "a"\n')
    b.write_text('extends = "a.toml"\nname = "b"\n')
    with pytest.raises(ScenarioError, match="extends: a cycle"):
        load_scenario(a)


@pytest.mark.parametrize(("name", "over", "match"), [
    ("sha-dut-step", {"kind": "stick"}, r"station = 'sha_station': kind = 'stick' runs on stick"),
    ("stick-weak-short", {"reference.force_n": [1.0]}, r"reference\.force_n = \[1\.0\] N: not "
     r"used by the stick"),
    ("ema-locked-step", {"events": [{"kind": "estop", "time_s": 0.3}]},
     r"events\[0\]\.time_s = 0\.3 s: after the run's end at 0\.12 s"),
    ("ema-locked-step", {"controller.proportional_gain": 1e-5},
     r"unknown key controller\.proportional_gain; did you mean proportional_gain_1_n\?"),
    ("mission-roll-pitch", {"stations.ohx.controller.proportional_gain_1_n": 1e-5},
     r"'ohx' is not a station of 'iron_bird'; known: ihl, ihr, ohl, ohr, rud"),
    ("mission-roll-pitch", {"reference.force_n": [1.0]},
     r"reference\.force_n = \[1\.0\] N: used by no station \(ihl: not used by kind 'mission'"),
    ("mission-roll-pitch", {"stations.ohl.dut.sha.position_gain_1_m": 100.0},
     r"stations\.ohl\.dut\.sha\.position_gain_1_m = 100\.0 1/m: not used by the ema_station"),
    ("mission-roll-pitch", {"stations.ohl.mechanics.gravity_on": False},
     r"gravity acts on the rig's one MuJoCo model"),
    ("ema-locked-step", {"stations.ema.run.duration_s": 1.0}, r"\[run\] is the rig's"),
    ("ema-safety", {"events": [{"time_s": 0.01}]}, r"events\[0\]\.kind: missing"),
    ("ema-locked-step", {"feedforward.gain": 2.0},
     r"feedforward\.gain = 2\.0: used with feedforward\.enabled = true"),
])  # fmt: skip
def test_keys_nothing_would_read_are_refused_on_one_line(name, over, match):
    with pytest.raises(ScenarioError, match=match) as e:
        load_scenario(name, over)
    assert "\n" not in str(e.value)


def test_an_override_that_switches_a_choice_leaves_the_old_keys_idle_not_refused():
    """--set reference.type=sine on a file that gives steps: the file's step keys go idle (and
    twin show says so); setting a sine key alone on that file is refused."""
    sc = load_scenario("ema-locked-step", {"reference.type": "sine", "reference.amplitude_n": 1e3})
    assert ("ema", "reference", "times_s") in sc.resolution.idle
    assert "IDLE: used with reference.type = 'steps' or 'table'" in show_scenario(sc)
    with pytest.raises(ScenarioError, match=r"reference\.amplitude_n = 1000\.0 N: used with"):
        load_scenario("ema-locked-step", {"reference.amplitude_n": 1e3})


def test_a_table_given_to_set_sets_its_keys_and_keeps_the_others():
    sc = load_scenario("ema-locked-step", {"run": {"duration_s": 0.02}})
    base = load_scenario("ema-locked-step")
    assert sc.run.duration_s == 0.02 and sc.run.physics_dt_s == base.run.physics_dt_s


def test_a_single_station_takes_station_sections_too():
    a = load_scenario("ema-locked-step", {"stations.ema.controller.proportional_gain_1_n": 2e-5})
    b = load_scenario("ema-locked-step", {"controller.proportional_gain_1_n": 2e-5})
    assert a.controller == b.controller


def test_show_cli(capsys):
    assert main(["show", "mission-roll-pitch", "--station", "rud", "--set",
                 "stations.rud.controller.proportional_gain_1_n=2e-5"]) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert "[stations.rud.controller]" in out and "[stations.ohl.controller]" not in out
    assert "proportional_gain_1_n = 2e-05  # 1/N | --set | default 1.594e-05" in out
    assert main(["show", "mission-roll-pitch", "--station", "nope"]) == 2
