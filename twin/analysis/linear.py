r"""Linearised air-load station ([AL] 5.1, SPEC 2.4) from the twin's own parameter objects.

At an operating point (load pressure :math:`P_L`, spool opening) the load flow
:math:`q_L = (q_A - q_B)/2` of the nonlinear valve model is differentiated numerically:
:math:`K_q = \partial q_L/\partial \hat x` [m^3/s per unit command] and
:math:`K_c = -\partial q_L/\partial P_L` plus the internal leakage [m^3/(s Pa)]. With
:math:`x_{sv} = K_{sv} G_{sv}(s) u` (:math:`K_{sv} = 1`: the command is in units of rated
opening) and the total volume :math:`V`:

**[AL] model** (rigid piston, force = :math:`A_p P_L`):

.. math:: \frac{F}{u} = \frac{K_v G_{sv}(s)}{s/\omega_s + 1}, \quad
   K_v = \frac{A_p K_q K_{sv}}{K_c}, \quad \omega_s = \frac{4 K_c \beta}{V}

**Twin model** adds what the twin has and [AL]'s linear model leaves out for the locked-DUT case:
piston + rod mass :math:`m`, seal viscous friction :math:`b`, and the load cell (stiffness
:math:`k`, damping :math:`c`) between the rod and the locked structure; the measured force is the
load-cell force:

.. math::
   \tfrac{V}{4\beta} s P_L = q_L - K_c P_L - A_p s x, \quad
   m s^2 x = A_p P_L - (c s + k) x - b s x, \quad F_{meas} = (c s + k) x

The loop gain is :math:`L(s) = K_p\,F_{meas}/u`; margins and the closed-loop bandwidth come from
python-control on the frequency response (the transport delay is kept exact).
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from twin.hydraulics.circuit import CircuitParams
from twin.hydraulics.servo_valve import spool_transfer_function
from twin.hydraulics.steady import flow_gains, load_flow

__all__ = [
    "LoopMargins",
    "OperatingPoint",
    "StationMechanics",
    "closed_loop_step",
    "disturbance_response",
    "feedback_response",
    "loop_margins",
    "operating_point",
    "plant_response",
    "station_mechanics",
    "station_transfer_functions",
    "tune_gain",
]


@dataclass(frozen=True)
class OperatingPoint:
    """Linearisation point of a station and its gains ([AL] eqs. 5, 8, 9)."""

    load_pressure_pa: float
    piston_speed_m_s: float
    spool: float  # [1] opening that passes A_p v (plus leakage) at the load pressure
    kq_m3_s: float  # K_q per unit command
    kc_m3_s_pa: float  # K_c
    kv_n: float  # K_v = A_p K_q / K_c [N per unit command]
    ws_rad_s: float  # volume break frequency 4 K_c beta / V
    volume_m3: float


def operating_point(
    p: CircuitParams, load_pressure_pa: float = 0.0, piston_speed_m_s: float = 0.0
) -> OperatingPoint:
    """The spool opening holding ``load_pressure_pa`` at ``piston_speed_m_s`` and the gains there.

    The opening solves q_L(x, P_L) = A_p v + C_i P_L (continuity at steady state).
    """
    import scipy.optimize

    area = 0.5 * (p.cylinder.piston_area_a_m2 + p.cylinder.piston_area_b_m2)
    need = area * piston_speed_m_s + p.cylinder.internal_leakage_m3_s_pa * load_pressure_pa
    lim = p.valve.spool_limit

    def res(x: float) -> float:
        return load_flow(p, x, load_pressure_pa) - need

    if res(-lim) > 0 or res(lim) < 0:
        from twin.core.errors import ParameterError

        raise ParameterError(
            f"operating point P_L = {load_pressure_pa!r} Pa, v = {piston_speed_m_s!r} m/s: "
            "beyond what the valve can pass"
        )
    xs = scipy.optimize.brentq(res, -lim, lim, xtol=1e-14)
    kq, kc = flow_gains(p, load_pressure_pa, xs)
    vol = _total_volume(p)
    beta = p.oil.bulk_modulus_pa
    return OperatingPoint(load_pressure_pa, piston_speed_m_s, xs, kq, kc, area * kq / kc,
                          4.0 * kc * beta / vol, vol)  # fmt: skip


def _total_volume(p: CircuitParams) -> float:
    c = p.cylinder
    return (
        c.dead_volume_a_m3
        + c.dead_volume_b_m3
        + c.extra_volume_a_m3
        + c.extra_volume_b_m3
        + 0.5 * c.stroke_m * (c.piston_area_a_m2 + c.piston_area_b_m2)
    )


@dataclass(frozen=True)
class StationMechanics:
    """What the twin model adds to [AL]'s: the load rod's mass, its seal damping and the load
    cell between rod and locked structure (values as the twin sets them on the MJCF)."""

    piston_mass_kg: float = 3.0
    load_cell_stiffness_n_m: float = 1.0e8
    load_cell_damping_n_s_m: float = 0.0


def station_mechanics(scenario) -> StationMechanics:
    """The mechanics of a scenario's station, read from its MJCF and parameters (one source)."""
    import mujoco

    from twin.engine.build import load_cell_damping_n_s_m
    from twin.mjcf import load_model

    m = load_model(scenario.station)
    name = "load_rod" if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "load_rod") >= 0 else "rod"
    mass = float(m.body_mass[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)])
    mech = scenario.mechanics
    return StationMechanics(mass, mech.load_cell_stiffness_n_m,
                            load_cell_damping_n_s_m(mech, mass))  # fmt: skip


def station_transfer_functions(
    p: CircuitParams,
    op: OperatingPoint | None = None,
    *,
    model: str = "twin",
    mech: StationMechanics | None = None,
) -> tuple[control.TransferFunction, control.TransferFunction]:
    """Rational parts of the command path F/x_sv [N per unit spool] and of the disturbance path
    F/v [N s/m] (load rod end moved at v, valve still) of the locked-DUT station.

    The full command path is ``F/x_sv * G_sv(s)`` with the valve's delay kept exact
    (:func:`plant_response`). Signs: F is the load-cell force, positive in compression; v is
    the rod end's speed along the rod's extension.
    """
    op = op or operating_point(p)
    mech = mech or StationMechanics()
    kq, kc = op.kq_m3_s, op.kc_m3_s_pa
    beta = p.oil.bulk_modulus_pa
    ap = 0.5 * (p.cylinder.piston_area_a_m2 + p.cylinder.piston_area_b_m2)
    cap = op.volume_m3 / (4.0 * beta)
    if model == "al":
        ws = op.ws_rad_s
        return (control.tf([ap * kq / kc], [1.0 / ws, 1.0]),
                control.tf([-ap * ap / kc], [1.0 / ws, 1.0]))  # fmt: skip
    if model != "twin":
        raise ValueError(f"model = {model!r}: must be 'al' or 'twin'")
    m, b = mech.piston_mass_kg, p.cylinder.seal_viscous_n_s_m
    k, c = mech.load_cell_stiffness_n_m, mech.load_cell_damping_n_s_m
    z = np.array([c, k])  # load cell impedance Z = c s + k
    mm = np.array([m, b + c, k])  # M = m s^2 + b s + Z
    hyd = np.array([cap, kc])  # C s + K_c
    d0 = np.polyadd(np.polymul(hyd, mm), [ap * ap, 0.0])  # M (C s + K_c) + A^2 s
    p_u = control.tf(np.polymul(z, [ap * kq]), d0)
    # F/v = -Z [(m s + b)(C s + K_c) + A^2] / D0
    p_v = control.tf(-np.polymul(z, np.polyadd(np.polymul([m, b], hyd), [ap * ap])), d0)
    return p_u, p_v


def _eval(tf: control.TransferFunction, f_hz) -> np.ndarray:
    w = 2 * np.pi * np.asarray(f_hz, dtype=float)
    return np.asarray(tf(1j * w)).reshape(-1)


def plant_response(
    p: CircuitParams,
    f_hz: np.ndarray,
    *,
    model: str = "twin",
    load_pressure_pa: float = 0.0,
    piston_speed_m_s: float = 0.0,
    piston_mass_kg: float = 3.0,
    load_cell_stiffness_n_m: float = 1.0e8,
    load_cell_damping_n_s_m: float = 0.0,
    mech: StationMechanics | None = None,
) -> np.ndarray:
    """Frequency response F_meas/u [N per unit command] of the locked-DUT station, valve
    dynamics and delay included, at an operating point."""
    op = operating_point(p, load_pressure_pa, piston_speed_m_s)
    mech = mech or StationMechanics(piston_mass_kg, load_cell_stiffness_n_m,
                                    load_cell_damping_n_s_m)  # fmt: skip
    p_u, _ = station_transfer_functions(p, op, model=model, mech=mech)
    return _eval(p_u, f_hz) * spool_transfer_function(p.valve, f_hz)


def feedback_response(scenario, f_hz) -> np.ndarray:
    """Dynamics of the fed-back force signal relative to the true load-cell force: the load
    cell's amplifier low-pass (load-cell feedback; the other sources are not linearised here)."""
    w = 2 * np.pi * np.asarray(f_hz, dtype=float)
    bw = 2 * np.pi * scenario.sensors.load_cell.bandwidth_hz
    return 1.0 / (1.0 + 1j * w / bw)


def disturbance_response(
    p: CircuitParams,
    f_hz: np.ndarray,
    gain_1_n: float,
    *,
    model: str = "twin",
    load_pressure_pa: float = 0.0,
    piston_speed_m_s: float = 0.0,
    mech: StationMechanics | None = None,
    closed_loop: bool = True,
) -> np.ndarray:
    """Force per rod-end speed F/v [N s/m], open loop (valve still) or closed by the P loop."""
    op = operating_point(p, load_pressure_pa, piston_speed_m_s)
    p_u, p_v = station_transfer_functions(p, op, model=model, mech=mech)
    d = _eval(p_v, f_hz)
    if not closed_loop:
        return d
    loop = gain_1_n * _eval(p_u, f_hz) * spool_transfer_function(p.valve, f_hz)
    return d / (1.0 + loop)


@dataclass(frozen=True)
class LoopMargins:
    """Stability margins of the force loop and closed-loop bandwidth."""

    gain_1_n: float
    gain_margin_db: float
    phase_crossover_hz: float
    phase_margin_deg: float
    gain_crossover_hz: float
    bandwidth_hz: float


def _first_crossing(f: np.ndarray, y: np.ndarray, level: float) -> float:
    """Lowest frequency where ``y`` falls through ``level`` (log-linear interpolation)."""
    idx = np.flatnonzero((y[:-1] > level) & (y[1:] <= level))
    if idx.size == 0:
        return float("nan")
    i = idx[0]
    fr = (y[i] - level) / (y[i] - y[i + 1])
    return float(np.exp(np.log(f[i]) + fr * (np.log(f[i + 1]) - np.log(f[i]))))


def loop_margins(gain_1_n: float, f_hz: np.ndarray, plant: np.ndarray) -> LoopMargins:
    """Margins of L = K_p * plant at its *first* gain and phase crossovers.

    The phase is unwrapped over the (ascending, dense) grid so the transport delay does not
    produce spurious crossovers; python-control's ``margin`` on the same data agrees where
    the crossovers are unique (tests check it).
    """
    loop = gain_1_n * plant
    mag_db = 20 * np.log10(np.abs(loop))
    phase = np.degrees(np.unwrap(np.angle(loop)))
    f_pc = _first_crossing(f_hz, phase, -180.0)
    f_gc = _first_crossing(f_hz, mag_db, 0.0)
    gm = -float(np.interp(np.log(f_pc), np.log(f_hz), mag_db))
    pm = 180.0 + float(np.interp(np.log(f_gc), np.log(f_hz), phase))
    cl = np.abs(loop / (1.0 + loop))
    dc = cl[0]
    bw = _first_crossing(f_hz, cl, dc / np.sqrt(2.0))
    return LoopMargins(float(gain_1_n), gm, f_pc, pm, f_gc, bw)


def tune_gain(
    f_hz: np.ndarray,
    plant: np.ndarray,
    *,
    phase_margin_deg: float | None = 60.0,
    gain_margin_db: float | None = None,
) -> LoopMargins:
    """The gain that gives the target phase margin (or, if given instead, gain margin)."""
    if gain_margin_db is not None:
        base = loop_margins(1.0, f_hz, plant)
        return loop_margins(10 ** ((base.gain_margin_db - gain_margin_db) / 20.0), f_hz, plant)
    lo, hi = 1e-12, 1e2
    for _ in range(200):
        mid = np.sqrt(lo * hi)
        pm = loop_margins(mid, f_hz, plant).phase_margin_deg
        if np.isnan(pm) or pm > phase_margin_deg:
            lo = mid
        else:
            hi = mid
        if hi / lo < 1 + 1e-10:
            break
    return loop_margins(np.sqrt(lo * hi), f_hz, plant)


def closed_loop_step(
    scenario,
    *,
    load_pressure_pa: float = 0.0,
    dt_s: float = 1.0e-5,
    n: int = 2**15,
) -> tuple[np.ndarray, np.ndarray]:
    """Step response of the linearised closed force loop of a locked-DUT station, in units of
    the reference step: the load-cell force :math:`F/F_{ref} = K_p P / (1 + K_p P H)` with the
    plant :math:`P` of :func:`plant_response` (valve delay exact) and :math:`H` the fed-back
    signal's dynamics (:func:`feedback_response`), inverted from the frequency response by an
    inverse FFT (sampling ``dt_s``, ``n`` samples; the response must have decayed within
    ``n dt_s``). Returns the times [s] and the response [1]."""
    f = np.fft.rfftfreq(n, dt_s)
    f[0] = 1e-6 / (n * dt_s)  # the DC value, without dividing by zero in the delay term
    plant = plant_response(scenario.hydraulics, f, load_pressure_pa=load_pressure_pa,
                           mech=station_mechanics(scenario))  # fmt: skip
    kp = scenario.controller.proportional_gain_1_n
    closed = kp * plant / (1.0 + kp * plant * feedback_response(scenario, f))
    g = np.fft.irfft(closed, n)  # impulse response times dt
    return np.arange(n) * dt_s, np.cumsum(g) - 0.5 * g  # trapezoidal step response
