"""[AL] 6.4, Figures 29 and 30: the main job, mission-roll-pitch, on [AL]'s final rig per station
(the EMA side on containers at the ports with the mix filter and the EKF, the SHA side on the
load pressure, every station with the feed-forward of calibrated DUT models and a tuned link).

Issue 17's criteria, per station over the 10 s flight: force error RMS below 3 % of that
station's peak reference, peak error below 20 % of it. [AL]: "the air load system has no
problem following the reference signal" (no numbers). Measured: see the closing note and
PAPER_VS_TWIN below.
"""

import pytest

import twin
from twin.actuators.ema import EMAParams
from twin.actuators.sha import SHAControllerParams
from twin.config import load_scenario
from twin.config.parts import CALIBRATED_EMA_MODEL, CALIBRATED_SHA_MODEL
from twin.controllers.slots import FB_LOAD_PRESSURE, FB_MIX_EKF, FC_FB

RMS_OF_PEAK_MAX = 0.03  # issue 17
PEAK_OF_PEAK_MAX = 0.20  # issue 17


@pytest.fixture(scope="module")
def mission(tmp_path_factory):
    out = twin.run("mission-roll-pitch", out_dir=tmp_path_factory.mktemp("main-job"))
    assert out.summary["status"] == "completed", out.summary["message"]
    return out


def test_the_main_job_is_al_final_rig_with_calibrated_models():
    """Fig. 29 per station, and the feed-forward's DUT models are the calibrated ones, not the
    plant's parameters."""
    from twin.experiments import create_experiment

    sc = load_scenario("mission-roll-pitch")
    pk = create_experiment(sc).pk
    ema, sha = EMAParams(), SHAControllerParams()
    for i, st in enumerate(sc.stations):
        assert st.feedforward.enabled, st.name
        if st.part == "ema_station":
            assert pk.cp[i, FC_FB] == FB_MIX_EKF, st.name
            assert st.hydraulics.cylinder.extra_volume_model == "container"
            for k, v in CALIBRATED_EMA_MODEL.items():
                assert getattr(st.ema_model, k) == v, (st.name, k)
            assert st.ema_model.rotor_inertia_kg_m2 != ema.rotor_inertia_kg_m2
            assert st.ema_model.viscous_friction_n_m_s != ema.viscous_friction_n_m_s
        else:
            assert pk.cp[i, FC_FB] == FB_LOAD_PRESSURE, st.name
            assert st.hydraulics.cylinder.extra_volume_a_m3 == 0.0
            for k, v in CALIBRATED_SHA_MODEL.items():
                assert getattr(st.sha_model, k) == v, (st.name, k)
            assert st.sha_model.position_gain_1_m != sha.position_gain_1_m


def test_every_station_tracks_within_the_issue_criteria(mission):
    m = mission.summary["metrics"]["stations"]
    assert set(m) == {"ihl", "ihr", "ohl", "ohr", "rud"}
    for name, s in m.items():
        ref = s["force_ref_peak_n"]
        print(f"{name}: ref peak {ref:.0f} N, RMS {s['force_error_rms_n']:.0f} N "
              f"({s['force_error_rms_n'] / ref:.2%}), peak {s['force_error_peak_n']:.0f} N "
              f"({s['force_error_peak_n'] / ref:.1%})")  # fmt: skip
        assert s["force_error_rms_n"] < RMS_OF_PEAK_MAX * ref, name
        assert s["force_error_peak_n"] < PEAK_OF_PEAK_MAX * ref, name


def test_the_loads_come_from_the_hinge_moments_with_derived_m_max(mission):
    """The references are [AL] eq. 28 of the measured deflections with M_max derived per
    surface (full deflection at the test point's dynamic pressure), none clipped."""
    from twin.flight.hinge_moments import max_hinge_moment

    sc = load_scenario("mission-roll-pitch")
    for s in sc.surfaces.values():
        assert s.max_hinge_moment_n_m == 0.0  # derived, not set
        assert max_hinge_moment(s) > 0.0
    assert all(v == 0 for v in mission.summary["metrics"]["clipped_command_frames"].values())
