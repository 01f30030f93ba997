"""The actuators under test meet SPEC 2.1 ([AL] 3.2, 6.3): stall load about 40 kN, top speed
(EMA 0.2 m/s, SHA 0.06 m/s), step-response times (EMA: small steps settle within about 30 ms;
SHA: 63 % of a small step in about 90 ms and 63 % of top speed in about 13 ms).

"DUT alone" tests run with the load system's by-pass valve de-energised (both load chambers to
return), as a rig engineer would characterise an actuator; the stall tests load the DUT with
the force-controlled load cylinder on a slow ramp until the DUT is back-driven.
"""

import math

import numpy as np
import pytest

import twin
from twin.actuators.ema import EMAParams
from twin.actuators.sha import SHACylinderParams, SHASupplyParams

ALONE = {
    "mechanics.dut_locked": False,
    "feedforward.enabled": False,
    "reference.type": "steps",
    "reference.times_s": [0.0],
    "reference.force_n": [0.0],
    "hydraulics.bypass.energised": False,
}


def _run(name, over, tmp_path):
    out = twin.run(name, over, tmp_path)
    assert out.summary["status"] == "completed", out.summary["message"]
    return out.results, out.summary


def _plateau_speed(res, st, t0, t1):
    sel = (res.time > t0) & (res.time < t1)
    return float(np.mean(res[f"{st}.dut_v"][sel]))


def _stall_load(name, st, tmp_path, ramp_n):
    over = {
        **ALONE,
        "hydraulics.bypass.energised": True,
        "reference.type": "table",
        "reference.times_s": [0.0, 0.1, 2.1],
        "reference.force_n": [0.0, 0.0, ramp_n],
        "dut.command.position_m": [0.0, 0.0],
        "run.duration_s": 2.1,
        "run.log_rate_hz": 1000.0,
        # a back-drive test overloads the DUT on purpose: supervisor and force limiter off
        "safety.enabled": False,
        "hydraulics.cylinder.cross_port_relief_pa": 0.0,
    }
    res, _ = _run(name, over, tmp_path)
    x = res[f"{st}.dut_x"]
    back = np.flatnonzero(np.abs(x) > 0.5e-3)
    assert back.size, "the DUT was never back-driven"
    return float(abs(res[f"{st}.dut_load"][back[0]]))


# ---- EMA ---------------------------------------------------------------------------------
def test_ema_top_speed(tmp_path):
    res, _ = _run("ema-dut-step", {**ALONE, "dut.command.position_m": [0.0, 0.04],
                                   "run.duration_s": 0.2}, tmp_path)  # fmt: skip
    assert _plateau_speed(res, "ema", 0.06, 0.16) == pytest.approx(0.2, rel=0.03)


@pytest.mark.parametrize("step_m", [0.5e-3, 1e-3, 2e-3])
def test_ema_small_steps_settle_within_30_ms(tmp_path, step_m):
    res, summ = _run("ema-dut-step", {**ALONE, "dut.command.position_m": [0.0, step_m],
                                      "run.duration_s": 0.1}, tmp_path)  # fmt: skip
    t, x = res.time, res["ema.dut_x"]
    outside = np.flatnonzero(np.abs(x - step_m) > 0.05 * step_m)
    settle_s = t[outside[-1]] - 0.02
    assert settle_s < 0.030  # [AL] 6.3: "reaches its final value within 30 ms" (5 % band)
    assert summ["metrics"]["dut_overshoot_pct"] < 5.0


def test_ema_stall_load(tmp_path):
    p = EMAParams()
    stall = p.torque_constant_n_m_a * p.current_limit_a * 2 * math.pi / p.screw_lead_m
    assert 40e3 < stall < 42e3  # [AL] 3.2: slightly over 40 kN
    got = _stall_load("ema-dut-step", "ema", tmp_path, -50e3)
    # back-driven once the load exceeds motor stall plus friction (viscous, seals): within 5 %
    assert got == pytest.approx(stall, rel=0.05)


# ---- SHA ---------------------------------------------------------------------------------
def test_sha_top_speed_and_acceleration(tmp_path):
    res, _ = _run("sha-dut-step", {**ALONE, "dut.command.position_m": [0.0, 0.04],
                                   "run.duration_s": 0.3}, tmp_path)  # fmt: skip
    v_top = _plateau_speed(res, "sha", 0.15, 0.25)
    assert v_top == pytest.approx(0.06, rel=0.05)  # [AL] 3.2: about 0.06 m/s
    t, v = res.time, res["sha.dut_v"]
    t63 = t[np.flatnonzero(v >= 0.632 * v_top)[0]] - 0.02
    assert t63 == pytest.approx(0.013, abs=0.003)  # [AL] 6.3: 63 % of max speed in 13 ms


@pytest.mark.parametrize("step_m", [0.5e-3, 1e-3])
def test_sha_small_step_63_percent_in_90_ms(tmp_path, step_m):
    _, summ = _run("sha-dut-step", {**ALONE, "dut.command.position_m": [0.0, step_m],
                                    "run.duration_s": 0.4}, tmp_path)  # fmt: skip
    assert summ["metrics"]["dut_t63_s"] == pytest.approx(0.090, rel=0.15)


def test_sha_stall_load(tmp_path):
    cyl, sup = SHACylinderParams(), SHASupplyParams()
    stall = cyl.piston_area_a_m2 * (sup.supply_pressure_pa - sup.return_pressure_pa)
    assert 40e3 < stall < 42e3
    got = _stall_load("sha-dut-step", "sha", tmp_path, -30e3)
    assert got == pytest.approx(stall, rel=0.06)  # plus seal friction (400 N) and ramp lag
