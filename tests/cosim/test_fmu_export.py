"""The twin as an FMU (issue 20): ``twin fmu export`` gives an FMI 2.0 co-simulation FMU that
passes fmpy's validation and, simulated by fmpy, gives ``twin run``'s outputs.

The FMU runs the twin in this process (pythonfmu), from this tree (PYTHONPATH of the suite).
Its outputs at a communication point are the rig's values of the step's last control tick, so
they are compared with the logged channels of that tick (:data:`LIVE_OUTPUTS`).
"""

from __future__ import annotations

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
pytest.importorskip("pythonfmu")

import twin  # noqa: E402
from twin.config import load_scenario  # noqa: E402
from twin.core.errors import TwinError  # noqa: E402
from twin.cosim.fmu_export import export_fmu  # noqa: E402
from twin.experiments.station import LIVE_OUTPUTS, reference_signal  # noqa: E402

#: the 1e-9 relative of the issue, on each channel's scale (a value near zero is judged on
#: its channel's peak)
RTOL = 1e-9
ZERO_PROFILE = "reference.force_n=[0.0, 0.0, 0.0, 0.0]"  # the importer gives the reference


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    d = tmp_path_factory.mktemp("fmu")
    return {
        "own": export_fmu("ema-locked-step", d / "own.fmu"),
        "driven": export_fmu("ema-locked-step", d / "driven.fmu", [ZERO_PROFILE]),
    }


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return twin.run("ema-locked-step", out_dir=tmp_path_factory.mktemp("run")).results


def _inputs(sc, h):
    t = np.arange(0.0, sc.run.duration_s + h / 2, h)
    ref = reference_signal(sc.stations[0], t)
    return np.array([(ti, r, False, False) for ti, r in zip(t, ref, strict=True)],
                    dtype=[("time", float), ("force_reference_n", float), ("estop", bool),
                           ("reset", bool)])  # fmt: skip


def _compare(r, res, every, rtol):
    """FMU outputs at t_c = n h against the channels of the tick at t_c - dt_control."""
    worst = 0.0
    for name, _, _, channel in LIVE_OUTPUTS:
        if name == "dut_position_m":
            continue  # locked DUT: 0 in both
        a = r[name][1:]
        b = np.asarray(res[f"ema.{channel}"])[every - 1 :: every][: len(a)]
        assert len(a) == len(b) > 100
        scale = max(np.max(np.abs(b)), 1e-300)
        err = np.max(np.abs(a - b)) / scale
        assert err <= rtol, (name, err)
        worst = max(worst, err)
    return worst


def test_the_model_description_validates_with_units(fmus):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    for path in fmus.values():
        assert validate_fmu(str(path)) == []
    md = read_model_description(str(fmus["own"]), validate=True)
    units = {v.name: v.unit for v in md.modelVariables}
    assert units["load_cell_force_n"] == "N"
    assert units["pressure_a_pa"] == "Pa"
    assert units["controller.proportional_gain_1_n"] == "1/N"
    assert {u.name for u in md.unitDefinitions} >= {"N", "Pa", "1/N", "m^3"}
    assert "twin installed" in md.description
    assert md.coSimulation.needsExecutionTool
    causal = {v.name: v.causality for v in md.modelVariables}
    assert causal["force_reference_n"] == causal["estop"] == "input"
    assert causal["supervisor_state"] == "output"


def test_one_control_tick_gives_twin_runs_outputs(fmus, run):
    r = fmpy.simulate_fmu(str(fmus["own"]), stop_time=0.12, output_interval=1e-4)
    assert _compare(r, run, 1, RTOL) == 0.0  # in fact bit for bit: the same compiled loop


def test_the_importers_reference_at_one_tick_and_at_1_ms(fmus, run):
    """The force steps from the importer: at one tick as the run; at 1 ms the steps fall on
    communication points (0.01, 0.05, 0.09 s), so the held input is the profile itself and the
    bound is the same 1e-9."""
    sc = load_scenario("ema-locked-step")
    for h, every in ((1e-4, 1), (1e-3, 10)):
        r = fmpy.simulate_fmu(str(fmus["driven"]), stop_time=0.12, output_interval=h,
                              input=_inputs(sc, h))  # fmt: skip
        _compare(r, run, every, RTOL)


def test_a_sine_held_over_1_ms_stays_within_the_hold_bound(fmus, tmp_path):
    """A 20 Hz, 3 kN sine reference held by the importer over 1 ms differs from the run's
    continuous one by at most 2 pi f A h = 377 N; the force loop passes that error on to the
    load-cell force amplified at most by its impulse response's L1 norm, which the run's own
    5 kN step gives as the step response's total variation over the step (1.13): the stated
    bound is that product, 425 N (measured: 175 N)."""
    over = {"reference.type": "sine", "reference.amplitude_n": 3000.0,
            "reference.offset_n": 4000.0, "reference.frequency_hz": 20.0}  # fmt: skip
    sc = load_scenario("ema-locked-step", over)
    res = twin.run(sc, out_dir=tmp_path).results
    h = 1e-3
    r = fmpy.simulate_fmu(str(fmus["driven"]), stop_time=0.12, output_interval=h,
                          input=_inputs(sc, h))  # fmt: skip
    step = twin.load_results(twin.run("ema-locked-step", out_dir=tmp_path / "s").out_dir)
    t, f = step.time, np.asarray(step["ema.force_lc_meas"])
    sel = (t >= 0.01) & (t < 0.05)
    l1 = np.sum(np.abs(np.diff(f[sel]))) / 5000.0  # total variation / step = ||h||_1
    hold = 2 * np.pi * 20.0 * 3000.0 * h
    a = r["load_cell_force_n"][1:]
    b = np.asarray(res["ema.force_lc_meas"])[9::10][: len(a)]
    err = np.max(np.abs(a - b))
    assert 1.0 <= l1 < 3.0, l1
    assert 1.0 < err <= l1 * hold, (err, l1 * hold)  # it differs, within the bound


def test_a_parameter_the_importer_sets_reaches_the_run(fmus, tmp_path):
    gain = 1.1e-5
    r = fmpy.simulate_fmu(str(fmus["own"]), stop_time=0.03, output_interval=1e-4,
                          start_values={"controller.proportional_gain_1_n": gain})  # fmt: skip
    res = twin.run("ema-locked-step", {"run.duration_s": 0.03,
                                       "controller.proportional_gain_1_n": gain},
                   tmp_path).results  # fmt: skip
    _compare(r, res, 1, RTOL)
    base = fmpy.simulate_fmu(str(fmus["own"]), stop_time=0.03, output_interval=1e-4)
    assert np.max(np.abs(base["load_cell_force_n"] - r["load_cell_force_n"])) > 10.0


def test_what_an_fmu_cannot_hold_is_refused_on_one_line(tmp_path):
    for scenario, out, over, what in (
        ("mission-roll-pitch", "m.fmu", [], "one air-load station"),
        ("ema-locked-step", "x.zip", [], "must end in .fmu"),
        ("ema-locked-step", "x.fmu", ["realtime.pace=true"], "stepped by its importer"),
        ("ema-locked-step", "x.fmu", ["controller.nope=1"], "unknown key"),
    ):
        with pytest.raises(TwinError, match=what) as e:
            export_fmu(scenario, tmp_path / out, over)
        assert "\n" not in str(e.value)
