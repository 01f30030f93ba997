r"""Feed-forward link of the air-load force controller with model-based DUT speed estimation
([AL] 5.2, 6.1; SPEC 2.5).

Equation page
-------------
**Inverse flow curve.** The valve's static flow curve is "measured" on the twin's own valve model
at 70 bar valve drop (ports A and B joined, as a valve test bench does), normalised to the
nominal flow :math:`n = q/\sqrt{\Delta p}` [m^3/(s Pa^0.5)], and its inverse fitted as a
3rd-degree polynomial :math:`u = c_0 + c_1 n + c_2 n^2 + c_3 n^3` (:func:`fit_inverse_flow`).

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

import math
from dataclasses import dataclass

import numpy as np

from twin.actuators.ema import cascade_current
from twin.core.jit import njit
from twin.core.params import ParamSet, param
from twin.hydraulics.circuit import CircuitParams
from twin.hydraulics.params import SupplyParams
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
F_ON, F_GAIN, F_BIAS, F_C0, F_C1, F_C2, F_C3, F_AP, F_RATIO, F_PSPT = 0, 1, 2, 3, 4, 5, 6, 7, 8, 9
F_MODEL, F_FBMEAS, F_DELAY = 10, 11, 12
# EMA model
F_KT, F_J, F_B, F_LEAD, F_IMAX, F_WMAX, F_KX, F_KW, F_KWI = 13, 14, 15, 16, 17, 18, 19, 20, 21
# SHA model
F_SKP, F_SW, F_SD, F_SXMAX, F_SXMIN = 22, 23, 24, 25, 26
F_SCQW, F_SA, F_SRHO, F_SPS = 27, 28, 29, 30
N_F = 31
MODEL_NONE, MODEL_EMA, MODEL_SHA = 0, 1, 2
# feed-forward state
FS_V, FS_X, FS_A, FS_B, FS_INT, FS_UFF = 0, 1, 2, 3, 4, 5  # v_est, x_model, model states
N_FS = 6
FF_DELAY_LEN = 256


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


def fit_inverse_flow(
    p: CircuitParams, pressure_drop_pa: float = 70.0e5, points: int = 201
) -> InverseFlowFit:
    """Measure the valve's static flow curve on the twin's valve model and fit its inverse.

    The curve is taken like on a valve test bench: ports A and B joined, ``pressure_drop_pa``
    across the valve ([AL] 4: measured at 70 bar), commands from -1 to 1.
    """
    pt = 1.0e5
    bench = CircuitParams(
        oil=p.oil,
        valve=p.valve,
        cylinder=p.cylinder,
        supply=SupplyParams(supply_pressure_pa=pt + pressure_drop_pa, return_pressure_pa=pt),
        bypass=p.bypass,
    )
    u = np.linspace(-1.0, 1.0, points)
    mid = pt + 0.5 * pressure_drop_pa
    q = np.array([valve_port_flows(bench, x, mid, mid)[0] for x in u])
    n = q / math.sqrt(pressure_drop_pa)
    c3, c2, c1, c0 = np.polyfit(n, u, 3)
    fit = InverseFlowFit((float(c0), float(c1), float(c2), float(c3)), 0.0, 0.0, pressure_drop_pa)
    err = fit(n) - u
    return InverseFlowFit(
        fit.coefficients, float(np.max(np.abs(err))), float(np.sqrt(np.mean(err**2))),
        pressure_drop_pa,
    )  # fmt: skip


@dataclass(frozen=True)
class EMAModelParams(ParamSet):
    """DC-equivalent EMA model for speed estimation (defaults: the twin's EMA; calibrate)."""

    torque_constant_n_m_a: float = param(1.0, "N m/A", "model of the EMA: calibrate", gt=0.0)
    rotor_inertia_kg_m2: float = param(2.0e-3, "kg m^2", "model of the EMA: calibrate", gt=0.0)
    viscous_friction_n_m_s: float = param(2.0e-3, "N m s/rad", "model: calibrate", ge=0.0)
    screw_lead_m: float = param(0.005, "m", "EMA data sheet (twin: EMAParams)", gt=0.0)
    current_limit_a: float = param(32.5, "A", "EMA controller (twin: EMAParams)", gt=0.0)
    speed_limit_rad_s: float = param(251.3, "rad/s", "EMA controller", gt=0.0)
    position_gain_1_s: float = param(150.0, "1/s", "EMA controller", gt=0.0)
    speed_gain_a_s_rad: float = param(1.0, "A s/rad", "EMA controller", gt=0.0)
    speed_integral_a_rad: float = param(60.0, "A/rad", "EMA controller", ge=0.0)


@dataclass(frozen=True)
class SHAModelParams(ParamSet):
    """Second-order SHA model with the flow-pressure relation ([AL] eqs. 10, 11)."""

    position_gain_1_m: float = param(185.0, "1/m", "model: calibrate", gt=0.0)
    natural_frequency_rad_s: float = param(188.0, "rad/s", "model: calibrate", gt=0.0)
    damping_ratio: float = param(0.9, "1", "model: calibrate", gt=0.0)
    valve_max: float = param(1.0, "1", "model: calibrate (max valve position)", gt=0.0)
    valve_min: float = param(-1.0, "1", "model: calibrate (min valve position)", lt=0.0)
    flow_area_m2: float = param(
        7.56e-7,
        "m^2",
        "model: Cq w x_v,max of [AL] eq. 11 lumped; default gives 0.0607 m/s at no load and "
        "210 bar (calibrate)",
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
    """Flat row for the compiled loop."""
    f = np.zeros(N_F)
    f[F_ON] = 1.0 if ff.enabled else 0.0
    f[F_GAIN], f[F_BIAS] = ff.gain, ff.bias
    f[F_C0 : F_C3 + 1] = fit.coefficients
    f[F_AP], f[F_RATIO], f[F_PSPT] = load_piston_area_m2, lever_ratio, valve_drop_pa
    f[F_FBMEAS] = 1.0 if ff.position_feedback == "measured" else 0.0
    f[F_DELAY] = ff.command_delay_s / control_dt_s
    if f[F_DELAY] > FF_DELAY_LEN - 3:
        from twin.core.errors import ParameterError

        raise ParameterError(
            f"FeedForwardParams.command_delay_s = {ff.command_delay_s!r} s: at most "
            f"{(FF_DELAY_LEN - 3) * control_dt_s:g} s"
        )
    if model == "ema":
        m = model_params
        f[F_MODEL] = MODEL_EMA
        f[F_KT], f[F_J], f[F_B] = (
            m.torque_constant_n_m_a,
            m.rotor_inertia_kg_m2,
            m.viscous_friction_n_m_s,
        )
        f[F_LEAD], f[F_IMAX], f[F_WMAX] = m.screw_lead_m, m.current_limit_a, m.speed_limit_rad_s
        f[F_KX], f[F_KW], f[F_KWI] = (
            m.position_gain_1_s,
            m.speed_gain_a_s_rad,
            m.speed_integral_a_rad,
        )
    elif model == "sha":
        m = model_params
        f[F_MODEL] = MODEL_SHA
        f[F_SKP], f[F_SW], f[F_SD] = (
            m.position_gain_1_m,
            m.natural_frequency_rad_s,
            m.damping_ratio,
        )
        f[F_SXMAX], f[F_SXMIN], f[F_SCQW] = m.valve_max, m.valve_min, m.flow_area_m2
        f[F_SA], f[F_SRHO], f[F_SPS] = m.piston_area_m2, m.density_kg_m3, m.supply_pressure_pa
    else:
        f[F_MODEL] = MODEL_NONE
    return f


@njit
def speed_estimate(f, fs, x_cmd, x_meas, load_n, dt) -> float:
    """Advance the DUT model one control step; returns the estimated DUT speed [m/s].

    ``x_cmd`` the (delayed) position command [m], ``x_meas`` the measured DUT position [m],
    ``load_n`` the load on the DUT [N] opposing its extension. ``fs`` is updated in place.
    """
    x_fb = x_meas if f[F_FBMEAS] > 0.5 else fs[FS_X]
    model = int(f[F_MODEL])
    v = 0.0
    if model == MODEL_EMA:
        lead = f[F_LEAD]
        w = fs[FS_A]
        i, fs[FS_INT], _ = cascade_current(
            lead,
            f[F_KX],
            f[F_WMAX],
            f[F_KW],
            f[F_KWI],
            f[F_IMAX],
            x_cmd,
            x_fb,
            w,
            fs[FS_INT],
            dt,
        )  # the same cascade as the EMA's own controller (twin.actuators.ema)
        torque_load = lead * load_n / (2.0 * math.pi)
        w += dt * (f[F_KT] * i - f[F_B] * w - torque_load) / f[F_J]
        fs[FS_A] = w
        v = lead * w / (2.0 * math.pi)
    elif model == MODEL_SHA:
        xv_cmd = f[F_SKP] * (x_cmd - x_fb)
        xv_cmd = min(max(xv_cmd, f[F_SXMIN]), f[F_SXMAX])
        wn = f[F_SW]
        xv = fs[FS_A]
        xvd = fs[FS_B]
        xvd += dt * (wn * wn * (xv_cmd - xv) - 2.0 * f[F_SD] * wn * xvd)
        xv += dt * xvd
        fs[FS_A] = xv
        fs[FS_B] = xvd
        area = f[F_SA]
        sgn = 1.0 if xv >= 0.0 else -1.0
        dp = max(f[F_SPS] - sgn * load_n / area, 0.0)
        v = xv * f[F_SCQW] * math.sqrt(dp / f[F_SRHO]) / area
    fs[FS_V] = v
    fs[FS_X] += dt * v
    return v


@njit
def ff_command(f, v_dut, p_load) -> float:
    """Feed-forward valve command [1] from the estimated DUT speed and the load pressure."""
    v_load = f[F_RATIO] * v_dut
    sgn = 1.0 if v_load >= 0.0 else -1.0
    drop = max(f[F_PSPT] - sgn * p_load, 1.0e5)
    n = f[F_AP] * v_load / math.sqrt(drop)
    u = f[F_C0] + n * (f[F_C1] + n * (f[F_C2] + n * f[F_C3]))
    return f[F_GAIN] * u + f[F_BIAS]


@njit
def _simulate_model(f, x_cmd, load_n, dt, every):
    n = x_cmd.shape[0]
    fs = np.zeros(N_FS)
    x = np.zeros(n)
    v = np.zeros(n)
    xc = 0.0
    ld = 0.0
    for k in range(n):
        x[k] = fs[FS_X]
        v[k] = fs[FS_V]
        xc = x_cmd[k]
        ld = load_n[k]
        for _ in range(every):
            speed_estimate(f, fs, xc, fs[FS_X], ld, dt / every)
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
