r"""Feed-forward link of the air-load force controller with model-based DUT speed estimation
([AL] 5.2, 6.1; SPEC 2.5).

Equation page
-------------
**Inverse flow curve.** The valve's static flow curve is "measured" on the twin's own valve model
at 70 bar valve drop (ports A and B joined, as a valve test bench does, [AL] 4 and Figure 7a):
the command is swept slowly from -1 to 1 and back, through the valve's hysteresis (the play
operator of :mod:`twin.hydraulics.servo_valve`), and the flow read with its null bias, null lap,
flow gain asymmetry and leakage; normalised to the nominal flow :math:`n = q/\sqrt{\Delta p}`
[m^3/(s Pa^0.5)], the inverse of both branches is fitted as one 3rd-degree polynomial
:math:`u = c_0 + c_1 n + c_2 n^2 + c_3 n^3` (:func:`fit_inverse_flow`, [AL] 5.2 and Figure 10).
Its constant :math:`c_0` is the command of zero flow (minus the null bias); what a cubic cannot
follow (the kink of the lap, the jump of the asymmetry at null, the hysteresis loop) is left to
the feedback and to the tuned gain and bias of the link ([AL] 6.1.3).

**Feed-forward command.**

.. math::
   n = \frac{A_p v_{load}}{\sqrt{P_s - P_T - \mathrm{sgn}(v_{load}) P_L}}, \qquad
   u_{ff} = k_{ff}\,\mathrm{poly}(n) + b_{ff}

with the load rod speed :math:`v_{load} = r\,\hat v_{DUT}` (:math:`r` the lever ratio of load to
DUT rod speed from the station geometry) and the load pressure :math:`P_L = p_A - p_B`.

**Speed estimation from a DUT model** driven by the DUT's position command (delayed by
``command_delay_s``), the speed taken before the model's integrator; in real-time use
(``position_feedback = "measured"``) the measured DUT position closes the model's position loop.

*EMA model* ([AL] eqs. 12 to 16 and Figure 18): the DC-equivalent motor with its cascade,
:math:`\omega_{cmd} = \mathrm{sat}(2\pi/L\,K_x(x_{cmd} - x))`,
:math:`i = \mathrm{sat}(K_\omega(\omega_{cmd} - \omega) + I)`,
:math:`J\dot\omega = K_t i - B\omega - L F_L/(2\pi)`, :math:`\hat v = L\omega/(2\pi)`.

*SHA model* ([AL] eqs. 10, 11 and Figure 16): valve position
:math:`x_v = G_{SHA}(s)\,\mathrm{sat}_{[x_{min}, x_{max}]}(K_p(x_{cmd} - x))`,
:math:`G_{SHA} = 1/(s^2/\omega^2 + 2\delta s/\omega + 1)`, and the flow-pressure relation
:math:`\hat v = x_v\,C_q w \sqrt{(P_s - \mathrm{sgn}(x_v) F_L/A)/\rho}\,/A`
(:math:`w x_v` the opening area, :math:`F_L` the load on the DUT opposing extension).

Both models are integrated with semi-implicit Euler at the control step (what a real-time target
would run). States: model speed/valve states, integral, model position, command history.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from twin.actuators.ema import cascade_current
from twin.controllers.layouts import FEEDFORWARD
from twin.controllers.slots import (
    FF_AP,
    FF_B,
    FF_BIAS,
    FF_C0,
    FF_C1,
    FF_C2,
    FF_C3,
    FF_FBMEAS,
    FF_GAIN,
    FF_IMAX,
    FF_J,
    FF_KT,
    FF_KW,
    FF_KWI,
    FF_KX,
    FF_LEAD,
    FF_MODEL,
    FF_PSPT,
    FF_RATIO,
    FF_SA,
    FF_SCQW,
    FF_SD,
    FF_SKP,
    FF_SPS,
    FF_SRHO,
    FF_SW,
    FF_SXMAX,
    FF_SXMIN,
    FF_WMAX,
    FFM_EMA,
    FFM_SHA,
    FFS_A,
    FFS_B,
    FFS_INT,
    FFS_V,
    FFS_X,
    N_FFS,
)
from twin.core.errors import ParameterError
from twin.core.jit import njit
from twin.core.params import ParamSet, param
from twin.hydraulics.circuit import CircuitParams
from twin.hydraulics.params import SupplyParams
from twin.hydraulics.servo_valve import play_operator
from twin.hydraulics.steady import valve_port_flows

__all__ = [
    "EMAModelParams",
    "FeedForwardParams",
    "InverseFlowFit",
    "SHAModelParams",
    "ff_command",
    "fit_inverse_flow",
    "pack_feedforward",
    "simulate_dut_model",
    "speed_estimate",
]

# packed layout of the feed-forward row
# EMA model
# SHA model
# feed-forward state
FEEDFORWARD_HISTORY_LEN = 256


@dataclass(frozen=True)
class InverseFlowFit:
    """Inverse valve flow curve u(n), n = q / sqrt(dp) [m^3/(s Pa^0.5)], 3rd degree."""

    coefficients: tuple[float, float, float, float]  # c0, c1, c2, c3
    max_error: float  # max |u_fit - u| over the fitted curve [1]
    rms_error: float  # [1]
    pressure_drop_pa: float

    def __call__(self, n):
        c0, c1, c2, c3 = self.coefficients
        return c0 + n * (c1 + n * (c2 + n * c3))


@functools.lru_cache(maxsize=64)  # a pure function of frozen parameters
def fit_inverse_flow(
    p: CircuitParams, pressure_drop_pa: float = 70.0e5, points: int = 201
) -> InverseFlowFit:
    """Measure the valve's static flow curve on the twin's valve model and fit its inverse.

    The curve is taken like on a valve test bench: ports A and B joined, ``pressure_drop_pa``
    across the valve ([AL] 4: measured at 70 bar), the command swept quasi-statically from -1 to
    1 and back (``points`` commands each way) through the valve's hysteresis; the fit is through
    both branches.
    """
    pt = 1.0e5
    bench = CircuitParams(
        oil=p.oil,
        valve=p.valve,
        cylinder=p.cylinder,
        supply=SupplyParams(supply_pressure_pa=pt + pressure_drop_pa, return_pressure_pa=pt),
        bypass=p.bypass,
    )
    sweep = np.linspace(-1.0, 1.0, points)
    u = np.concatenate([sweep, sweep[::-1]])
    spool = np.empty_like(u)
    state = u[0] - 0.5 * p.valve.hysteresis  # coming from below
    for i, ui in enumerate(u):
        state = play_operator(float(ui), state, p.valve.hysteresis)
        spool[i] = min(max(state, -p.valve.spool_limit), p.valve.spool_limit)
    mid = pt + 0.5 * pressure_drop_pa
    q = np.array([valve_port_flows(bench, x, mid, mid)[0] for x in spool])
    n = q / math.sqrt(pressure_drop_pa)
    c3, c2, c1, c0 = np.polyfit(n, u, 3)
    fit = InverseFlowFit((float(c0), float(c1), float(c2), float(c3)), 0.0, 0.0, pressure_drop_pa)
    err = fit(n) - u
    return InverseFlowFit(
        fit.coefficients, float(np.max(np.abs(err))), float(np.sqrt(np.mean(err**2))),
        pressure_drop_pa,
    )  # fmt: skip


_UNCALIBRATED = "uncalibrated start of twin calibrate (the station parts carry calibrated values)"


@dataclass(frozen=True)
class EMAModelParams(ParamSet):
    """DC-equivalent EMA model for speed estimation. The calibrated parameters' defaults are
    data-sheet guesses to start a calibration from; the station parts
    (:mod:`twin.config.parts`) carry the values ``twin calibrate`` fitted."""

    torque_constant_n_m_a: float = param(
        0.98, "N m/A", f"data sheet: 40 kN stall at 32.5 A through the 5 mm lead; {_UNCALIBRATED}",
        gt=0.0,
    )  # fmt: skip
    rotor_inertia_kg_m2: float = param(
        1.5e-3, "kg m^2", f"data sheet: the motor's rotor alone; {_UNCALIBRATED}", gt=0.0
    )
    viscous_friction_n_m_s: float = param(1.0e-3, "N m s/rad", f"guess; {_UNCALIBRATED}", ge=0.0)
    screw_lead_m: float = param(0.005, "m", "EMA data sheet (twin: EMAParams)", gt=0.0)
    current_limit_a: float = param(32.5, "A", "EMA controller (twin: EMAParams)", gt=0.0)
    speed_limit_rad_s: float = param(251.3, "rad/s", "EMA controller", gt=0.0)
    position_gain_1_s: float = param(150.0, "1/s", "EMA controller", gt=0.0)
    speed_gain_a_s_rad: float = param(1.0, "A s/rad", "EMA controller", gt=0.0)
    speed_integral_a_rad: float = param(60.0, "A/rad", "EMA controller", ge=0.0)


@dataclass(frozen=True)
class SHAModelParams(ParamSet):
    """Second-order SHA model with the flow-pressure relation ([AL] eqs. 10, 11). The calibrated
    parameters' defaults are guesses to start a calibration from; the station parts
    (:mod:`twin.config.parts`) carry the values ``twin calibrate`` fitted."""

    position_gain_1_m: float = param(150.0, "1/m", f"guess; {_UNCALIBRATED}", gt=0.0)
    natural_frequency_rad_s: float = param(150.0, "rad/s", f"guess; {_UNCALIBRATED}", gt=0.0)
    damping_ratio: float = param(0.7, "1", f"guess; {_UNCALIBRATED}", gt=0.0)
    valve_max: float = param(1.0, "1", f"max valve position; {_UNCALIBRATED}", gt=0.0)
    valve_min: float = param(-1.0, "1", f"min valve position; {_UNCALIBRATED}", lt=0.0)
    flow_area_m2: float = param(
        7.47e-7,
        "m^2",
        "data sheet: Cq w x_v,max of [AL] eq. 11 lumped, from the SHA's no-load top speed "
        "0.06 m/s at 210 bar ([AL] 3.2): 1.95e-3 m^2 x 0.06 m/s / sqrt(210e5 Pa / 856 kg/m^3)",
        gt=0.0,
    )
    piston_area_m2: float = param(1.95e-3, "m^2", "SHA data (twin: SHACylinderParams)", gt=0.0)
    density_kg_m3: float = param(856.0, "kg/m^3", "[AL] 6.1", gt=0.0)
    supply_pressure_pa: float = param(210.0e5, "Pa", "[AL] 6.1: 210 bar", gt=0.0)

    def _check(self) -> None:
        if self.valve_min >= self.valve_max:
            self._fail("valve_min", "must be below valve_max")


@dataclass(frozen=True)
class FeedForwardParams(ParamSet):
    """Feed-forward link settings of one station."""

    enabled: bool = param(False, "", "scenario: feed-forward on/off", kind=bool)
    gain: float = param(1.0, "1", "[AL] 6.1.3: tunable scaling of the contribution")
    bias: float = param(0.0, "1", "[AL] 6.1.3: bias for valve asymmetry", ge=-0.2, le=0.2)
    command_delay_s: float = param(
        0.0, "s", "[AL] 6.1: command delay aligning the model (5 ms on the SHA side)", ge=0.0
    )
    position_feedback: str = param(
        "measured", "", "[AL] 6.1.1: measured position closes the model's loop in real time",
        kind=str, choices=("measured", "model"),
    )  # fmt: skip


def pack_feedforward(
    ff: FeedForwardParams,
    fit: InverseFlowFit,
    model: str,
    model_params: ParamSet | None,
    load_piston_area_m2: float,
    lever_ratio: float,
    valve_drop_pa: float,
    control_dt_s: float,
) -> np.ndarray:
    """Row (N_FF,) of the link and its DUT model (:data:`~twin.controllers.layouts.FEEDFORWARD`);
    ``model`` is "ema", "sha" or "none"."""
    if ff.command_delay_s / control_dt_s > FEEDFORWARD_HISTORY_LEN - 3:
        raise ParameterError(
            f"FeedForwardParams.command_delay_s = {ff.command_delay_s!r} s: at most "
            f"{(FEEDFORWARD_HISTORY_LEN - 3) * control_dt_s:g} s"
        )
    ctx = SimpleNamespace(ff=ff, fit=fit, model=model if model in ("ema", "sha") else "none",
                          m=model_params, ap=load_piston_area_m2, ratio=lever_ratio,
                          drop=valve_drop_pa, dt=control_dt_s)  # fmt: skip
    return FEEDFORWARD.pack(ctx)


@njit
def speed_estimate(f, fs, x_cmd, x_meas, load_n, dt) -> float:
    """Advance the DUT model one control step; returns the estimated DUT speed [m/s].

    ``x_cmd`` the (delayed) position command [m], ``x_meas`` the measured DUT position [m],
    ``load_n`` the load on the DUT [N] opposing its extension. ``fs`` is updated in place.
    """
    x_fb = x_meas if f[FF_FBMEAS] > 0.5 else fs[FFS_X]
    model = int(f[FF_MODEL])
    v = 0.0
    if model == FFM_EMA:
        lead = f[FF_LEAD]
        w = fs[FFS_A]
        i, fs[FFS_INT], _ = cascade_current(
            lead,
            f[FF_KX],
            f[FF_WMAX],
            f[FF_KW],
            f[FF_KWI],
            f[FF_IMAX],
            x_cmd,
            x_fb,
            w,
            fs[FFS_INT],
            dt,
        )  # the same cascade as the EMA's own controller (twin.actuators.ema)
        torque_load = lead * load_n / (2.0 * math.pi)
        w += dt * (f[FF_KT] * i - f[FF_B] * w - torque_load) / f[FF_J]
        fs[FFS_A] = w
        v = lead * w / (2.0 * math.pi)
    elif model == FFM_SHA:
        xv_cmd = f[FF_SKP] * (x_cmd - x_fb)
        xv_cmd = min(max(xv_cmd, f[FF_SXMIN]), f[FF_SXMAX])
        wn = f[FF_SW]
        xv = fs[FFS_A]
        xvd = fs[FFS_B]
        xvd += dt * (wn * wn * (xv_cmd - xv) - 2.0 * f[FF_SD] * wn * xvd)
        xv += dt * xvd
        fs[FFS_A] = xv
        fs[FFS_B] = xvd
        area = f[FF_SA]
        sgn = 1.0 if xv >= 0.0 else -1.0
        dp = max(f[FF_SPS] - sgn * load_n / area, 0.0)
        v = xv * f[FF_SCQW] * math.sqrt(dp / f[FF_SRHO]) / area
    fs[FFS_V] = v
    fs[FFS_X] += dt * v
    return v


@njit
def ff_command(f, v_dut, p_load) -> float:
    """Feed-forward valve command [1] from the estimated DUT speed and the load pressure."""
    v_load = f[FF_RATIO] * v_dut
    sgn = 1.0 if v_load >= 0.0 else -1.0
    drop = max(f[FF_PSPT] - sgn * p_load, 1.0e5)
    n = f[FF_AP] * v_load / math.sqrt(drop)
    u = f[FF_C0] + n * (f[FF_C1] + n * (f[FF_C2] + n * f[FF_C3]))
    return f[FF_GAIN] * u + f[FF_BIAS]


@njit
def _simulate_model(f, x_cmd, load_n, dt, every):
    n = x_cmd.shape[0]
    fs = np.zeros(N_FFS)
    x = np.zeros(n)
    v = np.zeros(n)
    xc = 0.0
    ld = 0.0
    for k in range(n):
        x[k] = fs[FFS_X]
        v[k] = fs[FFS_V]
        xc = x_cmd[k]
        ld = load_n[k]
        for _ in range(every):
            speed_estimate(f, fs, xc, fs[FFS_X], ld, dt / every)
    return x, v


def simulate_dut_model(
    model: str,
    params: EMAModelParams | SHAModelParams,
    time_s: np.ndarray,
    position_command_m: np.ndarray,
    load_n: np.ndarray,
    *,
    command_delay_s: float = 0.0,
    substeps: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """Run a DUT model offline (its own position feedback) on recorded inputs.

    Parameters
    ----------
    model : {"ema", "sha"}
    params : EMAModelParams or SHAModelParams
    time_s : ndarray
        Uniform time base [s] (the model runs at this step, split into ``substeps``).
    position_command_m, load_n : ndarray
        DUT position command [m] and the load on the DUT opposing extension [N].
    command_delay_s : float
        Delay of the command [s], rounded to whole samples.

    Returns
    -------
    position_m, speed_m_s : ndarray
        Model position and speed at ``time_s``.
    """
    t = np.asarray(time_s, dtype=float)
    dt = float(np.median(np.diff(t)))
    if np.max(np.abs(np.diff(t) - dt)) > 1e-6 * dt:
        from twin.core.errors import ParameterError

        raise ParameterError("time_s: the DUT model needs a uniform time base")
    ff = FeedForwardParams(enabled=True, position_feedback="model")
    fit = InverseFlowFit((0.0, 0.0, 0.0, 0.0), 0.0, 0.0, 70e5)
    f = pack_feedforward(ff, fit, model, params, 1.0, 1.0, 1.0, dt)
    cmd = np.asarray(position_command_m, dtype=float)
    shift = round(command_delay_s / dt)
    if shift > 0:
        cmd = np.concatenate([np.full(shift, cmd[0]), cmd[:-shift]])
    return _simulate_model(f, np.ascontiguousarray(cmd), np.ascontiguousarray(load_n, dtype=float),
                           dt, int(substeps))  # fmt: skip
