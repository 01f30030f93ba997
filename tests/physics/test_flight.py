"""The JSBSim side (issue 6): the patched aircraft trims at 5000 m / Mach 0.7, flies on the rig's
positions (the loop is closed), and the mission runs with all five stations tracking."""

import re

import numpy as np
import pytest

import twin
from twin.flight.aircraft import SURFACES, JSBSimAircraft, patched_aircraft_root


def test_patched_aircraft_reads_the_rig_positions():
    root = patched_aircraft_root()
    xml = (root / "aircraft" / "f16_twin" / "f16_twin.xml").read_text()
    aero = xml.split("<aerodynamics>", 1)[1]
    for s in SURFACES:
        assert f"fcs/{s}-pos-rad" not in aero
        assert f"twin/{s}-pos-rad" in aero
    assert re.search(r'<fdm_config name="f16_twin"', xml)


def test_trim_at_5000_m_mach_0_7_holds():
    ac = JSBSimAircraft(5000.0, 0.7)
    ac.engage_rig()
    for _ in range(250):  # 2 s on the trim positions
        st = ac.step()
    assert st.mach == pytest.approx(0.7, abs=0.005)
    assert st.altitude_m == pytest.approx(5000.0, abs=15.0)
    assert abs(st.q_rad_s) < 0.01 and abs(st.phi_rad) < 0.01
    assert st.qbar_pa == pytest.approx(18.5e3, rel=0.02)  # 0.5 rho(5000 m) V^2


def test_aircraft_flies_on_the_measured_positions_not_its_commands():
    """An elevator offset in the rig (measured 0.02 rad below the command) pitches the aircraft
    up, although the FCS commands the trim: JSBSim flies with the rig's actual positions."""
    base, off = JSBSimAircraft(), JSBSimAircraft()
    base.engage_rig()
    off.engage_rig()
    for _ in range(125):
        sb = base.step()
        off.set_measured({"elevator": off.trim["elevator"] - 0.02, "aileron": 0.0, "rudder": 0.0})
        so = off.step()
    assert so.theta_rad - sb.theta_rad > 0.05


@pytest.fixture(scope="module")
def mission(tmp_path_factory):
    out = twin.run("mission-roll-pitch", {"run.duration_s": 3.5},
                   tmp_path_factory.mktemp("mission"))  # fmt: skip
    assert out.summary["status"] == "completed", out.summary["message"]
    return out


def test_mission_flies_the_manoeuvre_and_loads_the_duts(mission):
    m = mission.summary["metrics"]
    assert m["flight"]["trim_mach"] == pytest.approx(0.7, abs=0.005)
    assert m["flight"]["roll_angle_range_deg"][1] > 10.0  # the roll to the right happened
    for name, s in m["stations"].items():
        # [AL] 6.4: loads about 10 % of stall. With M_max derived per surface (full deflection at
        # the test point, twin.flight.hinge_moments) the twin's roll loads the flaperon EMAs to
        # about half their stall and the SHAs to about 15 %: every station loaded, none near
        # the supervisor's DUT-force trip at 75 % of the DUTs' limit
        assert 2.0 < s["peak_dut_load_pct_stall"] < 75.0, name


def test_no_surface_command_is_clipped_in_the_nominal_mission(mission):
    clipped = mission.summary["metrics"]["clipped_command_frames"]
    assert set(clipped) == set(mission.summary["metrics"]["stations"])
    assert all(v == 0 for v in clipped.values()), clipped


def test_surface_commands_beyond_the_limit_are_counted(tmp_path):
    out = twin.run(
        "mission-roll-pitch",
        {"run.duration_s": 1.2, "flight.deflection_limit_rad": 0.001},
        tmp_path,
    )
    assert out.summary["status"] == "completed", out.summary["message"]
    assert max(out.summary["metrics"]["clipped_command_frames"].values()) > 0


def test_all_five_stations_track(mission):
    """The first 3.5 s, the roll only, where the elevators' loads are small (about 1 kN): a
    guard; the issue's criteria are checked on the full mission
    (tests/regression/test_mission_final_rig.py)."""
    for name, s in mission.summary["metrics"]["stations"].items():
        assert s["force_error_rms_n"] < 0.15 * s["force_ref_peak_n"] + 100.0, name
        assert s["position_error_rms_m"] < 2e-3, name


def test_the_loop_is_closed_a_rig_lag_changes_the_flight(tmp_path, mission):
    """A lagging EMA (position loop 15 1/s instead of 150: 67 ms) on the outer horizontals
    changes the aircraft's roll response in JSBSim."""
    over = {"run.duration_s": 3.5, "dut.ema.position_gain_1_s": 15.0}
    slow = twin.run("mission-roll-pitch", over, tmp_path)
    a = mission.results["flight.phi"]
    b = slow.results["flight.phi"]
    n = min(len(a), len(b))
    assert np.max(np.abs(a[:n] - b[:n])) > np.radians(0.5)
