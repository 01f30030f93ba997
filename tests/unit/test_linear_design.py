"""The shipped force-loop gain meets [AL]'s design rule on the linearised station (SPEC 2.4)."""

import control
import numpy as np
import pytest

from twin.analysis.linear import loop_margins, plant_response, tune_gain
from twin.controllers.force import ForceControllerParams
from twin.hydraulics.circuit import CircuitParams
from twin.hydraulics.steady import flow_gains

F_HZ = np.logspace(-1, 3.5, 6000)


def _twin_plant(p=None):
    from twin.analysis.linear import feedback_response, station_mechanics
    from twin.config import load_scenario

    sc = load_scenario("ema-locked-step")
    mech = station_mechanics(sc)
    plant = plant_response(p or CircuitParams(), F_HZ, model="twin", mech=mech)
    return plant * feedback_response(sc, F_HZ)  # the load cell's amplifier is in the loop


def test_shipped_gain_gives_al_margins():
    m = loop_margins(ForceControllerParams().proportional_gain_1_n, F_HZ, _twin_plant())
    # [AL] 5.1: "gain and phase margins around 10 dB and 60 deg ... closed-loop response of
    # around 110-120 Hz"
    assert m.phase_margin_deg == pytest.approx(60.0, abs=1.0)
    assert 9.0 < m.gain_margin_db < 12.5
    assert 105.0 < m.bandwidth_hz < 135.0


def test_shipped_gain_is_the_design_value():
    """Guards against parameter changes that silently detune the loop."""
    design = tune_gain(F_HZ, _twin_plant(), phase_margin_deg=60.0)
    assert ForceControllerParams().proportional_gain_1_n == pytest.approx(design.gain_1_n, rel=0.01)


def test_margins_agree_with_python_control():
    k = ForceControllerParams().proportional_gain_1_n
    plant = _twin_plant()
    ours = loop_margins(k, F_HZ, plant)
    gm, pm, _wpc, wgc = control.margin(control.frd(k * plant, 2 * np.pi * F_HZ))[:4]
    assert 20 * np.log10(gm) == pytest.approx(ours.gain_margin_db, abs=0.05)
    assert pm == pytest.approx(ours.phase_margin_deg, abs=0.2)
    assert wgc / (2 * np.pi) == pytest.approx(ours.gain_crossover_hz, rel=0.01)


def test_al_model_and_twin_model_differ_by_mechanical_compliance():
    """At low frequency both are integrators; the twin's gain is lower by the capacity ratio
    (V/4beta) / (V/4beta + A^2/k) because the piston also moves into the load cell."""
    p = CircuitParams()
    f = np.array([30.0])  # well above w_s (1.1 Hz), well below the valve and the load cell
    al = abs(plant_response(p, f, model="al")[0])
    tw = abs(plant_response(p, f, model="twin", load_cell_stiffness_n_m=1e8)[0])
    c = p.cylinder
    vol = c.dead_volume_a_m3 + c.dead_volume_b_m3 + c.stroke_m * c.piston_area_a_m2
    cap_oil = vol / (4 * p.oil.bulk_modulus_pa)
    cap_mech = c.piston_area_a_m2**2 / 1e8
    assert tw / al == pytest.approx(cap_oil / (cap_oil + cap_mech), rel=0.01)


def test_flow_gain_at_null():
    kq, kc = flow_gains(CircuitParams())
    # K_q = q_rated sqrt((Ps - Pt)/70 bar) per unit command, Ps - Pt = 299 bar
    assert kq == pytest.approx(38 / 60000 * np.sqrt(299 / 70), rel=0.01)
    assert 0 < kc < 1e-11


@pytest.mark.parametrize("name", ["ema-locked-step", "sha-dut-step", "ema-dut-step-volumes"])
def test_scenario_gains_are_designed_to_equal_margins(name):
    """[AL] 5.2: the gain is re-tuned so the margins are equal for each station and volume."""
    from twin.config import load_scenario

    sc = load_scenario(name)
    design = tune_gain(F_HZ, _twin_plant(sc.hydraulics), phase_margin_deg=60.0)
    assert sc.controller.proportional_gain_1_n == pytest.approx(design.gain_1_n, rel=0.01)
    assert 10.0 < design.gain_margin_db < 12.0
