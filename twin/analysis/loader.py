r"""The control loader's predictions ([CL], SPEC 3): its loop at the loop rate and the
stability of the error dynamics, the limit cycle the current limit holds, the model stick's
oscillation after a push (describing functions with the aircraft loop), and the measures and
analytic values the checks use. The twin runs they are compared with are in
:mod:`twin.analysis.loader_study`.

Equation page
-------------
**The loop at the loop rate** (one tick of :func:`twin.engine.stick_kernel.stick_ticks`, step
:math:`h`, state :math:`s_k = (\theta, \omega, x, r, \xi, i_{k-1})`): the LVDT's low-pass
:math:`x_k = x_{k-1} + a_x(\theta_k - x_{k-1})`; the rate filter on its backward difference
:math:`r_k = r_{k-1} + a_r((x_k - x_{k-1})/h - r_{k-1})`; the friction observer
:math:`\xi_k = \xi_{k-1} + hL(K_tN i_{k-1} + T_{pm} - K_1x_k - Cr_k + LJr_k - \xi_{k-1})`,
:math:`\hat T = \xi_k - LJr_k`; the inversion ([CL] eq. 5)
:math:`i_k = \mathrm{sat}([J(\ddot\theta_d - K_d(r_k - \dot\theta_d) - K_p(x_k - \theta_d)) +
K_1x_k + Cr_k - T_{pm} + \hat T]/(K_tN))`; then MuJoCo's ``implicitfast`` step of the stick
(its damper :math:`b = C + b_v` implicit, the spring explicit):
:math:`\omega_{k+1} = \omega_k + h(K_tNi_k + T_p - K_1\theta_k - b\omega_k)/(J + hb)`,
:math:`\theta_{k+1} = \theta_k + h\omega_{k+1}`. Unsaturated and without friction this is
exactly linear, :math:`s_{k+1} = A s_k + B u_k` with :math:`u = (\theta_d, \dot\theta_d,
\ddot\theta_d, T_{pm}, T_p)`, and :math:`A = A_0 + K_pA_p + K_dA_d` (:class:`LoaderLoop`). The
error dynamics is stable where the spectral radius :math:`\rho(A) < 1` ([CL] Fig. 17).

**The current limit** bounds an unstable loop: the error grows until the current saturates,
then oscillates at the limit. Broken at the amplifier, the loop is :math:`i_{cmd} = L(z)\,i`
(:meth:`LoaderLoop.current_loop`; closed and unsaturated, :math:`1 - L = 0`); with the
saturation's describing function :math:`N(a)` (:func:`saturation_df`) a limit cycle is where
:math:`L(e^{j\omega h}) = 1/N(a)`, real and above 1 (:func:`saturated_cycle`). A plant
following a model sine of amplitude :math:`A` under the limit: :math:`i_{cmd} = R\,A/(1 -
N(a)L)` with :math:`a = |i_{cmd}|`, R the command per model sine with the current broken
(:meth:`LoaderLoop.under_limit`).

**The model stick after a push** ([CL] Figs. 4 to 11): the aircraft stick
:math:`J_d\ddot\theta_d + c\,\dot\theta_d + K_{1d}\theta_d + K_{2d}\theta_d^3 + K_a\theta_d =
-G^2\bar qS_ec_eK_{h\alpha}\alpha_t` with :math:`c = C_d + G^2\bar qS_ec_eK_{h\dot\delta}` and
:math:`K_a = G^2\bar qS_ec_eK_{h\delta}`; the aircraft loop :math:`\alpha_t = H(j\omega)G\theta_d`
(the tail's angle of attack relative to the trim, downwash included, from JSBSim's c172p
through the twin's frame exchange, measured by :func:`aircraft_loop`). Harmonic
balance with the cubic's describing function :math:`K_{2d}\theta^3 \to \tfrac34K_{2d}A^2\theta`:

.. math::
   J_d\omega^2 = K_{1d} + K_a + \tfrac34K_{2d}A^2 + k_H(\omega), \qquad
   c + c_H(\omega) = 0 \text{ for a limit cycle}

with :math:`k_H + j\omega c_H = G^2\bar qS_ec_eK_{h\alpha}H(j\omega)`; off a limit cycle the
oscillation decays (or grows) at :math:`\sigma = (c + c_H)/(2J_d)`. Undamped (:math:`c = 0`),
a rectangular push of torque T and duration :math:`T_p` leaves the amplitude
:math:`2(T/K)|\sin(\omega T_p/2)|` (:func:`pulse_amplitude`, the model stick's stops as an
inelastic clamp).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import scipy.optimize

from twin.controllers.loader import MODEL_STICK_TRAVEL_RAD as MODEL_STOP_RAD
from twin.core.errors import ParameterError

__all__ = [
    "FRICTIONLESS",
    "INPUTS",
    "PASSIVE",
    "STATE",
    "LoaderLoop",
    "ModelStickPrediction",
    "SaturatedCycle",
    "aircraft_loop",
    "critical_ray_gain",
    "decay_rate",
    "discrete_damping_ratio",
    "dominant_frequency",
    "growth_rate",
    "harmonic",
    "limit_cycle_search",
    "line_spectrum_fraction",
    "loader_loop",
    "log_decrement_damping",
    "model_stick_prediction",
    "observer_step",
    "peaks",
    "poincare_section",
    "pulse_amplitude",
    "saturated_cycle",
    "saturation_df",
]

#: overrides: a stick without gearbox friction; the motor off (open loop, no current)
FRICTIONLESS = {"friction.coulomb_n_m": 0.0, "friction.static_n_m": 0.0,
                "friction.viscous_n_m_s_rad": 0.0}  # fmt: skip
PASSIVE = {"loader.mode": "open_loop", "loader.friction_compensation": "none",
           "pilot.open_loop_current_a": 0.0}  # fmt: skip

#: the loop's state, in order (plant angle and rate, LVDT filter, rate filter, observer,
#: the last tick's current)
STATE = ("theta_rad", "omega_rad_s", "lvdt_rad", "rate_rad_s", "xi_n_m", "current_prev_a")
#: the loop's inputs, in order (the model stick and the pilot's torque, measured and true)
INPUTS = ("theta_d_rad", "theta_d_rate_rad_s", "theta_d_acc_rad_s2", "pilot_meas_n_m",
          "pilot_n_m")  # fmt: skip


@dataclass(frozen=True)
class LoaderLoop:
    """The control loader's loop at its rate, linear where it is (see the module's equation
    page); the numbers are those the twin packs for a scenario (:func:`loader_loop`).

    Attributes
    ----------
    dt_s : float
        Loop (= physics) step [s].
    j_kg_m2 : float
        Plant inertia at the stick (MuJoCo's, the inversion uses the same) [kg m^2].
    ktn_n_m_a : float
        K_t N at the stick [N m/A].
    current_limit_a : float
        Amplifier limit [A].
    k1_n_m_rad, k2_n_m_rad3, c_n_m_s_rad : float
        The plant's K1 [N m/rad], K2 [N m/rad^3] and C [N m s/rad] as the inversion uses them.
    k1_plant_n_m_rad, k2_plant_n_m_rad3, damping_plant_n_m_s_rad : float
        The plant's own K1, K2 and MuJoCo joint damping (C plus the gearbox's viscous) [SI].
    lvdt_alpha, rate_alpha : float
        Low-pass factors per step of the LVDT and of the rate filter [1].
    observer_rad_s : float
        Friction observer bandwidth L [rad/s]; 0 without the observer.
    kp_1_s2, kd_1_s : float
        The inversion's gains [1/s^2], [1/s].
    """

    dt_s: float
    j_kg_m2: float
    ktn_n_m_a: float
    current_limit_a: float
    k1_n_m_rad: float
    k2_n_m_rad3: float
    c_n_m_s_rad: float
    k1_plant_n_m_rad: float
    k2_plant_n_m_rad3: float
    damping_plant_n_m_s_rad: float
    lvdt_alpha: float
    rate_alpha: float
    observer_rad_s: float
    kp_1_s2: float
    kd_1_s: float

    def with_gains(self, kp_1_s2: float, kd_1_s: float) -> LoaderLoop:
        """The same loop with other gains."""
        return replace(self, kp_1_s2=float(kp_1_s2), kd_1_s=float(kd_1_s))

    # -- one tick ----------------------------------------------------------------------------
    def tick(self, s: np.ndarray, u: np.ndarray, saturate: bool = True,
             current: float | None = None,
             cubic: bool = True) -> tuple[np.ndarray, float]:  # fmt: skip
        """One tick: the state after it and the commanded current [A].

        Parameters
        ----------
        s : ndarray (6,)
            State (:data:`STATE`).
        u : ndarray (5,)
            Inputs (:data:`INPUTS`) of this tick.
        saturate : bool
            Apply the amplifier's limit (the twin does); off for the linear map.
        current : float, optional
            Apply this current [A] instead of the command (the loop broken at the amplifier).
        cubic : bool
            Keep the K2 terms (off: the loop linearised about the centre, where they vanish).
        """
        h, j, ktn = self.dt_s, self.j_kg_m2, self.ktn_n_m_a
        th, om, x, r, xi, i_prev = s
        td, tdd, acc, tpm, tp = u
        x1 = x + self.lvdt_alpha * (th - x)
        r1 = r + self.rate_alpha * ((x1 - x) / h - r)
        passive = self.k1_n_m_rad * x1 + self.c_n_m_s_rad * r1
        spring = self.k1_plant_n_m_rad * th
        if cubic:
            passive = passive + self.k2_n_m_rad3 * x1**3
            spring = spring + self.k2_plant_n_m_rad3 * th**3
        lo = self.observer_rad_s
        if lo > 0.0:
            xi1 = xi + h * lo * (ktn * i_prev + tpm - passive + lo * j * r1 - xi)
            that = xi1 - lo * j * r1
        else:
            xi1 = that = 0.0 * xi
        v = acc - self.kd_1_s * (r1 - tdd) - self.kp_1_s2 * (x1 - td)
        i_cmd = (j * v + passive - tpm + that) / ktn
        i = i_cmd if current is None else current
        if saturate and current is None:
            i = min(max(i, -self.current_limit_a), self.current_limit_a)
        b = self.damping_plant_n_m_s_rad
        om1 = om + h * (ktn * i + tp - spring - b * om) / (j + h * b)
        th1 = th + h * om1
        return np.array([th1, om1, x1, r1, xi1, i]), i_cmd

    # -- the linear map ----------------------------------------------------------------------
    def matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) of the unsaturated loop, :math:`s_{k+1} = As_k + Bu_k`."""
        n, m = len(STATE), len(INPUTS)
        z = np.zeros(m)
        a = np.column_stack([self._lin(e, z)[0] for e in np.eye(n)])
        b = np.column_stack([self._lin(np.zeros(n), e)[0] for e in np.eye(m)])
        return a, b

    def _lin(self, s, u, current=None):
        return self.tick(s, u, saturate=False, current=current, cubic=False)

    def gain_matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A0, Ap, Ad) with :math:`A = A_0 + K_pA_p + K_dA_d` (the loop is affine in the
        gains)."""
        a0 = self.with_gains(0.0, 0.0).matrices()[0]
        ap = self.with_gains(1.0, 0.0).matrices()[0] - a0
        ad = self.with_gains(0.0, 1.0).matrices()[0] - a0
        return a0, ap, ad

    def spectral_radius(self, kp_1_s2: Any, kd_1_s: Any) -> np.ndarray:
        """Largest |eigenvalue| of the error dynamics at gains (arrays broadcast) [1]."""
        a0, ap, ad = self.gain_matrices()
        kp, kd = np.broadcast_arrays(np.asarray(kp_1_s2, float), np.asarray(kd_1_s, float))
        a = a0 + kp[..., None, None] * ap + kd[..., None, None] * ad
        return np.max(np.abs(np.linalg.eigvals(a)), axis=-1)

    def simulate(self, s0: np.ndarray, u: np.ndarray, saturate: bool = True) -> np.ndarray:
        """Run the loop over the inputs ``u`` (n, 5); returns the states (n + 1, 6)."""
        out = np.empty((len(u) + 1, len(STATE)))
        out[0] = s0
        for k in range(len(u)):
            out[k + 1] = self.tick(out[k], u[k], saturate)[0]
        return out

    # -- frequency responses -----------------------------------------------------------------
    def error_response(self, f_hz: Any) -> np.ndarray:
        """Tracking error :math:`(\\theta - \\theta_d)/\\theta_d` for the model stick moving as
        a sine of frequency ``f_hz`` [Hz] (its derivatives as the model's semi-implicit Euler
        forms them; no pilot torque) [complex, 1]."""
        a, b = self.matrices()
        out = []
        for f in np.atleast_1d(np.asarray(f_hz, float)):
            z, u = self._sine(f)
            s = np.linalg.solve(z * np.eye(len(STATE)) - a, b @ u)
            out.append(s[0] - 1.0)
        return np.array(out)

    def broken(self) -> tuple[np.ndarray, ...]:
        """The loop broken at the amplifier: (Ao, Bu, Bi, Ci, Du) with :math:`s_{k+1} = A_os_k
        + B_uu_k + B_ii_k` and the commanded current :math:`i_{cmd} = C_is_k + D_uu_k`."""
        n, m = len(STATE), len(INPUTS)
        z0, s0 = np.zeros(m), np.zeros(n)
        ao = np.column_stack([self._lin(e, z0, 0.0)[0] for e in np.eye(n)])
        bu = np.column_stack([self._lin(s0, e, 0.0)[0] for e in np.eye(m)])
        bi = self._lin(s0, z0, 1.0)[0]
        ci = np.array([self._lin(e, z0, 0.0)[1] for e in np.eye(n)])
        du = np.array([self._lin(s0, e, 0.0)[1] for e in np.eye(m)])
        return ao, bu, bi, ci, du

    def _sine(self, f_hz: float) -> tuple[complex, np.ndarray]:
        z = np.exp(2j * np.pi * f_hz * self.dt_s)
        d = (1.0 - 1.0 / z) / self.dt_s
        return z, np.array([1.0, d, d * d, 0.0, 0.0])

    def current_loop(self, f_hz: Any) -> np.ndarray:
        """The loop broken at the amplifier: :math:`L(e^{j\\omega h})`, the commanded current
        per applied current [complex, 1] (closed loop: :math:`1 - L = 0`; with a saturation of
        describing function N: :math:`L = 1/N`)."""
        ao, _, bi, ci, _ = self.broken()
        n = len(STATE)
        out = []
        for f in np.atleast_1d(np.asarray(f_hz, float)):
            z = np.exp(2j * np.pi * f * self.dt_s)
            out.append(ci @ np.linalg.solve(z * np.eye(n) - ao, bi))
        return np.array(out)

    def under_limit(self, f_hz: float, amplitude_rad: float) -> dict[str, float]:
        """The plant following a model stick that moves as ``amplitude_rad`` sin(2 pi f t),
        with the amplifier's limit as its describing function (harmonic balance of the first
        harmonic): ``current_cmd_a`` (the commanded current's amplitude), ``gain`` (N, 1 when
        unsaturated), ``theta_rad`` (the plant's amplitude) and ``error_rad`` (the tracking
        error's)."""
        ao, bu, bi, ci, du = self.broken()
        z, u = self._sine(f_hz)
        m = np.linalg.solve(z * np.eye(len(STATE)) - ao, np.column_stack([bu @ u, bi]))
        r = ci @ m[:, 0] + du @ u  # command per reference, the current broken
        lg = ci @ m[:, 1]  # command per applied current
        p_i, p_u = m[0, 1], m[0, 0]
        lim = self.current_limit_a

        def cmd(n: float) -> complex:
            return amplitude_rad * r / (1.0 - n * lg)

        n = 1.0
        if abs(cmd(1.0)) > lim:  # saturated: a = |cmd(N(a))|
            hi = 2.0 * lim
            while abs(cmd(float(saturation_df(hi, lim)))) > hi:
                hi *= 2.0
            a = scipy.optimize.brentq(lambda x: abs(cmd(float(saturation_df(x, lim)))) - x,
                                      lim, hi)  # fmt: skip
            n = float(saturation_df(a, lim))
        c = cmd(n)
        theta = p_i * n * c + p_u * amplitude_rad
        return {"current_cmd_a": abs(c), "gain": n, "theta_rad": abs(theta),
                "error_rad": abs(theta - amplitude_rad)}  # fmt: skip


def loader_loop(scenario: Any) -> LoaderLoop:
    """The loop of a ``kind = "stick"`` scenario, with the numbers its experiment packs."""
    from twin.controllers.slots import (
        DI_C,
        DI_COMP,
        DI_IMAX,
        DI_J,
        DI_K1,
        DI_K2,
        DI_KDG,
        DI_KP,
        DI_KTN,
        DI_LOBS,
        DI_PK1,
        DI_PK2,
        DI_RATEA,
        DIC_OBSERVER,
        DIC_TABLE,
    )
    from twin.engine.slots import SSEN_X_ALPHA
    from twin.experiments.stick import StickExperiment

    exp = StickExperiment(scenario, friction_table=np.zeros((2, 41)))
    row = exp.row
    comp = int(row[DI_COMP])
    if comp == DIC_TABLE:
        raise ParameterError("loader.friction_compensation = 'table': the look-up table is not "
                             "linear; analyse with 'observer' or 'none'")  # fmt: skip
    return LoaderLoop(
        dt_s=exp.dt,
        j_kg_m2=float(row[DI_J]),
        ktn_n_m_a=float(row[DI_KTN]),
        current_limit_a=float(row[DI_IMAX]),
        k1_n_m_rad=float(row[DI_K1]),
        k2_n_m_rad3=float(row[DI_K2]),
        c_n_m_s_rad=float(row[DI_C]),
        k1_plant_n_m_rad=float(row[DI_PK1]),
        k2_plant_n_m_rad3=float(row[DI_PK2]),
        damping_plant_n_m_s_rad=float(exp.model.dof_damping[exp.dof]),
        lvdt_alpha=float(exp.sen[SSEN_X_ALPHA]),
        rate_alpha=float(row[DI_RATEA]),
        observer_rad_s=float(row[DI_LOBS]) if comp == DIC_OBSERVER else 0.0,
        kp_1_s2=float(row[DI_KP]),
        kd_1_s=float(row[DI_KDG]),
    )


def growth_rate(loop: LoaderLoop, kp_1_s2: Any, kd_1_s: Any) -> np.ndarray:
    """ln(rho) / h: the error dynamics' slowest decay (< 0) or fastest growth (> 0) [1/s]."""
    return np.log(loop.spectral_radius(kp_1_s2, kd_1_s)) / loop.dt_s


def saturation_df(amplitude_a: Any, limit_a: float) -> np.ndarray:
    """Describing function of a saturation at ``limit_a`` for a sine of ``amplitude_a`` [1]."""
    a = np.maximum(np.asarray(amplitude_a, float), 1e-300)
    r = np.minimum(limit_a / a, 1.0)
    return np.where(a <= limit_a, 1.0, (2.0 / np.pi) * (np.arcsin(r) + r * np.sqrt(1.0 - r * r)))


@dataclass(frozen=True)
class SaturatedCycle:
    """The limit cycle the current limit holds an unstable loop in (describing function).

    ``frequency_hz`` where the broken loop's phase is zero, ``loop_gain`` its gain there
    (> 1: unstable), ``current_amplitude_a`` the commanded current's first harmonic and
    ``error_amplitude_rad`` the stick's (its first harmonic)."""

    frequency_hz: float
    loop_gain: float
    current_amplitude_a: float
    error_amplitude_rad: float


def saturated_cycle(loop: LoaderLoop, f_lo_hz: float = 1.0) -> SaturatedCycle | None:
    """The describing-function limit cycle of the saturated loop: :math:`L(e^{j\\omega h}) =
    1/N(a)` (real, > 1) for the saturation's describing function N; None where the loop's
    gain is below 1 at every phase crossing (no cycle: stable, or too weak to sustain one)."""
    f = np.logspace(math.log10(f_lo_hz), math.log10(0.5 / loop.dt_s), 4000)
    lg = loop.current_loop(f)
    im = lg.imag
    idx = np.flatnonzero((np.sign(im[1:]) != np.sign(im[:-1])) & (lg.real[:-1] > 0))
    best = None
    for k in idx:
        fk = float(scipy.optimize.brentq(lambda x: loop.current_loop(x)[0].imag, f[k], f[k + 1]))
        gk = float(loop.current_loop(fk)[0].real)
        if gk > 1.0 and (best is None or gk > best[1]):
            best = (fk, gk)
    if best is None:
        return None
    fk, gk = best
    lim = loop.current_limit_a
    a = float(scipy.optimize.brentq(lambda x: saturation_df(x, lim) - 1.0 / gk, lim,
                                    lim * 1e6))  # fmt: skip
    applied = float(saturation_df(a, lim)) * a
    return SaturatedCycle(fk, gk, a, applied * abs(_plant_per_current(loop, fk)))


def _plant_per_current(loop: LoaderLoop, f_hz: float) -> complex:
    ao, _, bi, _, _ = loop.broken()
    n = len(STATE)
    z = np.exp(2j * np.pi * f_hz * loop.dt_s)
    return complex(np.linalg.solve(z * np.eye(n) - ao, bi)[0])


# -- the model stick after a push: the aircraft loop and the describing function ----------------
def aircraft_loop(scenario: Any, f_hz: float, amplitude_rad: float, periods: int = 8,
                  settle_s: float = 2.0) -> complex:  # fmt: skip
    """The aircraft loop's describing function :math:`H = \\alpha_t/\\delta` [1] at the model
    stick's oscillation: JSBSim's trimmed light aircraft fed, frame by frame as the twin feeds
    it, the elevator :math:`\\delta = G\\theta_d` of a model stick moving as
    ``amplitude_rad`` sin(2 pi f t); the first harmonic of the tail's angle of attack
    relative to the trim, held over each frame as the twin holds it, against the stick's.

    Parameters
    ----------
    scenario : Scenario
        A ``kind = "stick"`` scenario (its ``loader_flight``, ``model_stick`` and run step).
    f_hz : float
        Oscillation frequency [Hz].
    amplitude_rad : float
        Model stick amplitude [rad].
    periods : int
        Whole periods analysed, after ``settle_s`` [s] of the same motion.
    """
    from twin.flight.light_aircraft import LightAircraft

    if not (f_hz > 0.0 and amplitude_rad > 0.0):
        raise ParameterError(f"aircraft loop at f_hz = {f_hz} Hz, amplitude_rad = "
                             f"{amplitude_rad} rad: both must be > 0")  # fmt: skip
    st = scenario.stations[0]
    fl, ms = st.loader_flight, st.model_stick
    dt = scenario.run.physics_dt_s
    frame = round(1.0 / (fl.rate_hz * dt))
    ac = LightAircraft(fl.altitude_m, fl.airspeed_m_s, fl.rate_hz)
    w = 2.0 * math.pi * f_hz
    t_end = settle_s + periods / f_hz
    n = math.ceil(t_end / (frame * dt)) + 1
    held = 0.0
    coef = 0.0j
    for k in range(n):
        # frame k runs ticks k*frame .. (k+1)*frame - 1 with alpha_t held from the last exchange
        t0, t1 = k * frame * dt, (k + 1) * frame * dt
        lo, hi = max(t0, settle_s), min(t1, t_end)
        if hi > lo:
            coef += held * (np.exp(-1j * w * lo) - np.exp(-1j * w * hi)) / (1j * w)
        # the exchange at the frame's end: the model stick of its last tick
        th_d = amplitude_rad * math.sin(w * ((k + 1) * frame - 1) * dt)
        ac.step(ms.gearing * th_d, ms.elevator_max_rad)
        held = (ac.alpha_rad - ac.trim_alpha_rad) * (1.0 - ms.downwash_gradient)
    # first harmonic of alpha_t as Im(c e^{jwt}) against delta = Im(G A e^{jwt})
    c_alpha = 2.0j * coef / (t_end - settle_s)
    return complex(c_alpha / (ms.gearing * amplitude_rad))


@dataclass(frozen=True)
class ModelStickPrediction:
    """Harmonic balance of the model stick at amplitude ``amplitude_rad`` (module page).

    Attributes: ``frequency_hz``; ``stiffness_n_m_rad`` (K1d + K_a + 3/4 K2d A^2 + k_H);
    ``damping_n_m_s_rad`` (C_d + G^2 qbar S c Kh_delta_dot, the structural part) and
    ``aircraft_damping_n_m_s_rad`` (c_H, the aircraft loop's); ``decay_rate_1_s``
    ((c + c_H)/(2 J_d), > 0 decays); ``aircraft_loop`` (H); ``qbar_pa``."""

    amplitude_rad: float
    frequency_hz: float
    stiffness_n_m_rad: float
    damping_n_m_s_rad: float
    aircraft_damping_n_m_s_rad: float
    decay_rate_1_s: float
    aircraft_loop: complex
    qbar_pa: float


def model_stick_prediction(scenario: Any, amplitude_rad: float,
                           qbar_pa: float | None = None) -> ModelStickPrediction:  # fmt: skip
    """The model stick's frequency and decay rate at an oscillation amplitude, from the cubic
    spring's describing function and the aircraft loop's (:func:`aircraft_loop`, measured on
    JSBSim at that amplitude and frequency); the hinge moment at ``qbar_pa`` [Pa] (default:
    the trimmed aircraft's)."""
    from twin.flight.light_aircraft import LightAircraft

    st = scenario.stations[0]
    ms, fl = st.model_stick, st.loader_flight
    qbar = (LightAircraft(fl.altitude_m, fl.airspeed_m_s, fl.rate_hz).qbar_pa
            if qbar_pa is None else float(qbar_pa))  # fmt: skip
    qsc = qbar * ms.elevator_area_m2 * ms.elevator_chord_m
    g2 = ms.gearing**2
    k_lin = ms.k1_n_m_rad + g2 * qsc * ms.kh_delta_1_rad + 0.75 * ms.k2_n_m_rad3 * amplitude_rad**2
    c = ms.damping_n_m_s_rad + g2 * qsc * ms.kh_delta_dot_s
    k_alpha = g2 * qsc * ms.kh_alpha_1_rad
    w = math.sqrt(k_lin / ms.inertia_kg_m2)
    h = 0j
    for _ in range(3):  # fixed point: the loop's stiffness moves the frequency a little
        h = aircraft_loop(scenario, w / (2 * math.pi), amplitude_rad)
        w = math.sqrt(max(k_lin + k_alpha * h.real, 1e-12) / ms.inertia_kg_m2)
    c_h = k_alpha * h.imag / w
    return ModelStickPrediction(
        amplitude_rad=float(amplitude_rad),
        frequency_hz=w / (2 * math.pi),
        stiffness_n_m_rad=ms.inertia_kg_m2 * w * w,
        damping_n_m_s_rad=c,
        aircraft_damping_n_m_s_rad=c_h,
        decay_rate_1_s=(c + c_h) / (2 * ms.inertia_kg_m2),
        aircraft_loop=h,
        qbar_pa=qbar,
    )


def pulse_amplitude(scenario: Any, prediction: ModelStickPrediction,
                    stop_rad: float = MODEL_STOP_RAD) -> float:  # fmt: skip
    """Amplitude [rad] an undamped linear oscillator of the predicted stiffness and frequency
    is left with after the scenario's rectangular push, :math:`2(T/K)|\\sin(\\omega T_p/2)|`
    (T the push's torque at the grip, T_p its duration) when it stays clear of the model
    stick's stops; with them, piecewise: each time it reaches a stop it is held there at rest
    (the model stick's inelastic stop), and after the push an oscillation larger than the
    stops is clipped to them."""
    st = scenario.stations[0]
    w = 2 * math.pi * prediction.frequency_hz
    centre = st.pilot.force_n * st.stick.grip_arm_m / prediction.stiffness_n_m_rad
    th, v, t, t_end = 0.0, 0.0, 0.0, st.pilot.duration_s
    for _ in range(10000):
        a, b = th - centre, v / w
        r = math.hypot(a, b)
        phi = math.atan2(b, a)
        hit = math.inf
        for side in (stop_rad, -stop_rad):
            c = (side - centre) / r if r > 0 else math.inf
            if abs(c) <= 1.0:
                beta = math.acos(c)
                for base in (phi + beta, phi - beta):
                    x = base % (2 * math.pi)
                    x = x if x > 1e-9 else x + 2 * math.pi
                    hit = min(hit, x / w)
        if t + hit >= t_end:
            tau = t_end - t
            th = centre + r * math.cos(w * tau - phi)
            v = -w * r * math.sin(w * tau - phi)
            break
        t += hit
        th, v = math.copysign(stop_rad, centre + r * math.cos(w * hit - phi)), 0.0
    return min(math.hypot(th, v / w), stop_rad)


def decay_rate(t: np.ndarray, x: np.ndarray, t0: float, f_hz: float, periods: int = 4,
               floor: float = 1e-3) -> float:  # fmt: skip
    """Decay rate [1/s] of an oscillation of frequency ``f_hz`` after ``t0``: least squares on
    the logarithm of its RMS over consecutive windows of ``periods`` whole periods, while the
    RMS stays above ``floor`` times the first window's (> 0 decays, < 0 grows; nan with
    fewer than two such windows: decayed within a window)."""
    w = periods / f_hz
    edges = np.arange(t0, t[-1] - w + 1e-12, w)
    rms = np.array([np.sqrt(np.mean((x[(t >= a) & (t < a + w)]
                                     - np.mean(x[(t >= a) & (t < a + w)])) ** 2))
                    for a in edges])  # fmt: skip
    if rms.size == 0:
        return float("nan")
    keep = np.flatnonzero(rms < floor * rms[0])
    n = int(keep[0]) if keep.size else rms.size
    if n < 2:
        return float("nan")
    return float(-np.polyfit(edges[:n] + 0.5 * w, np.log(rms[:n]), 1)[0])


def dominant_frequency(t: np.ndarray, x: np.ndarray) -> float:
    """Frequency [Hz] of the largest spectral peak (Hann window, parabolic interpolation)."""
    x = x - np.mean(x)
    n = len(x)
    spec = np.abs(np.fft.rfft(x * np.hanning(n)))
    k = int(np.argmax(spec[1:])) + 1
    if 1 <= k < len(spec) - 1:
        a, b, c = np.log(spec[k - 1 : k + 2] + 1e-300)
        k = k + 0.5 * (a - c) / (a - 2 * b + c)
    return float(k / (n * (t[1] - t[0])))


# -- the transient: spectrum, divergence of nearby runs, Poincare section ----------------------
def line_spectrum_fraction(t: np.ndarray, x: np.ndarray, f0_hz: float,
                           width_hz: float | None = None) -> float:  # fmt: skip
    """Fraction [1] of a signal's variance (Hann-windowed periodogram) within ``width_hz`` of
    the harmonics of ``f0_hz`` (default: four bins): near 1 for a periodic or slowly
    modulated oscillation, well below for a broadband (chaotic) one."""
    x = x - np.mean(x)
    n = len(x)
    dt = t[1] - t[0]
    p = np.abs(np.fft.rfft(x * np.hanning(n))) ** 2
    f = np.fft.rfftfreq(n, dt)
    width = width_hz if width_hz is not None else 4.0 / (n * dt)
    harm = np.round(f / f0_hz)
    near = (harm >= 1) & (np.abs(f - harm * f0_hz) <= width)
    return float(np.sum(p[near]) / np.sum(p[1:]))


def poincare_section(t: np.ndarray, theta_d: np.ndarray, x: np.ndarray,
                     rate: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """The plant's (angle, rate) each time the model stick crosses zero upwards (linear
    interpolation between samples): (times, angles, rates)."""
    k = np.flatnonzero((theta_d[:-1] < 0.0) & (theta_d[1:] >= 0.0))
    f = -theta_d[k] / (theta_d[k + 1] - theta_d[k])
    return (t[k] + f * (t[k + 1] - t[k]), x[k] + f * (x[k + 1] - x[k]),
            rate[k] + f * (rate[k + 1] - rate[k]))  # fmt: skip


def critical_ray_gain(loop: LoaderLoop, kp0: float = 400.0, kd0: float = 12.0) -> float:
    """The factor k at which gains scaled along [CL]'s (Kp = kp0 k^2, Kd = kd0 k: the same
    error damping ratio, k times the bandwidth) first make the error dynamics unstable."""
    k = np.logspace(0.0, 4.0, 4001)
    unstable = np.flatnonzero(loop.spectral_radius(kp0 * k**2, kd0 * k) >= 1.0)
    if unstable.size == 0:
        raise ParameterError(f"no instability along Kp = {kp0} k^2, Kd = {kd0} k up to k = 1e4")
    j = int(unstable[0])
    return float(scipy.optimize.brentq(
        lambda x: loop.spectral_radius(kp0 * x**2, kd0 * x) - 1.0, k[j - 1], k[j]))  # fmt: skip


# -- analytic checks of the stick ----------------------------------------------------------------
def peaks(t: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The local maxima of ``x`` (parabolic interpolation through three samples): (times,
    values)."""
    k = np.flatnonzero((x[1:-1] > x[:-2]) & (x[1:-1] >= x[2:])) + 1
    a, b, c = x[k - 1], x[k], x[k + 1]
    den = a - 2 * b + c
    off = np.where(den != 0, 0.5 * (a - c) / np.where(den != 0, den, 1.0), 0.0)
    dt = t[1] - t[0]
    return t[k] + off * dt, b - 0.25 * (a - c) * off


def log_decrement_damping(t: np.ndarray, x: np.ndarray) -> float:
    """Damping ratio [1] from the logarithmic decrement of successive positive peaks:
    :math:`\\delta = \\ln(x_n/x_{n+1})`, :math:`\\zeta = \\delta/\\sqrt{4\\pi^2 + \\delta^2}`
    (the mean decrement over all peaks, by least squares on ln x_n)."""
    _, xp = peaks(t, x)
    xp = xp[xp > 0]
    if xp.size < 3:
        raise ParameterError(f"{xp.size} positive peaks: too few for a logarithmic decrement")
    delta = -float(np.polyfit(np.arange(xp.size), np.log(xp), 1)[0])
    return delta / math.sqrt(4 * math.pi**2 + delta**2)


def discrete_damping_ratio(loop: LoaderLoop) -> float:
    """The damping ratio [1] of the motor-off passive stick as MuJoCo's ``implicitfast`` step
    integrates it (spring explicit, damper implicit): from the eigenvalue z of its 2 x 2 map,
    :math:`s = \\ln z/h`, :math:`\\zeta = -\\mathrm{Re}\\,s/|s|`."""
    h, j, b, k = loop.dt_s, loop.j_kg_m2, loop.damping_plant_n_m_s_rad, loop.k1_plant_n_m_rad
    # omega' = omega + h(-k theta - b omega)/(j + h b); theta' = theta + h omega'
    g = h / (j + h * b)
    a = np.array([[1.0 - h * g * k, h * (1.0 - g * b)], [-g * k, 1.0 - g * b]])
    z = np.linalg.eigvals(a)[0]
    s = np.log(complex(z)) / h
    return float(-s.real / abs(s))


def observer_step(scenario: Any, torque_n_m: float, duration_s: float,
                  rate_rad_s: float = 0.2) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """The compiled controller's friction observer (:func:`twin.controllers.loader.di_step`)
    on a stick sliding at ``rate_rad_s``, when a friction torque ``torque_n_m`` appears at
    tick 0: the motor's current holds the speed (its torque balances the feel and, from tick
    0 on, the friction; open loop), the observer sees it a tick later. Returns (t [s], the
    estimate [N m] less its value before the step) at every tick from the step on."""
    from twin.controllers.loader import di_step
    from twin.controllers.slots import (
        DI_C,
        DI_K1,
        DI_K2,
        DI_KTN,
        DI_MODE,
        DIS_RATE,
        DIS_THAT,
        DIS_THPREV,
        N_DIS,
    )
    from twin.experiments.stick import StickExperiment

    exp = StickExperiment(scenario, friction_table=np.zeros((2, 41)))
    row = exp.row.copy()
    row[DI_MODE] = 1.0  # open loop: the current below
    # a linear spring: the observer compares this tick's feel with the last tick's current, a
    # constant K1 w h at constant speed (taken out with the baseline); a cubic would drift
    row[DI_K2] = 0.0
    h = exp.dt
    st = np.zeros(N_DIS)
    n = round(duration_s / h)
    warm = 5000  # ticks of sliding without the friction: the observer settles (0.5 s, 75/L)
    th0 = 0.01
    st[DIS_RATE] = rate_rad_s
    st[DIS_THPREV] = th0 - rate_rad_s * h
    table = np.zeros((2, 41))
    out = np.empty(n)
    before = 0.0
    for k in range(-warm, n):
        th = th0 + rate_rad_s * (k + warm) * h
        passive = row[DI_K1] * th + row[DI_K2] * th**3 + row[DI_C] * rate_rad_s
        i = (passive + (torque_n_m if k >= 0 else 0.0)) / row[DI_KTN]
        di_step(row, st, table, th, 0.0, 0.0, 0.0, i, h)
        if k == -1:
            before = st[DIS_THAT]
        if k >= 0:
            out[k] = st[DIS_THAT] - before
    return np.arange(n) * h, out


def harmonic(t: np.ndarray, x: np.ndarray, f_hz: float) -> complex:
    """First harmonic of ``x`` at ``f_hz`` as the phasor c of Im(c e^{j 2 pi f t}) (least
    squares with a mean and a linear trend) [unit of x]."""
    w = 2 * math.pi * f_hz
    tc = t - t.mean()
    a = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t), tc])
    s, c, _, _ = np.linalg.lstsq(a, x, rcond=None)[0]
    return complex(s, c)


def limit_cycle_search(scenario: Any, f_lo_hz: float = 6.0, f_hi_hz: float = 12.0,
                       amplitude_rad: float = 0.1) -> dict[str, float]:  # fmt: skip
    """Where the describing function could put a limit cycle of the undamped model stick:
    the frequency [Hz] at which the aircraft loop's damping c_H changes sign (between
    ``f_lo_hz`` and ``f_hi_hz``) and the amplitude [rad] at which the cubic spring would
    bring the stick mode to it, :math:`\\tfrac34K_{2d}A^2 = J_d\\omega^2 - K_{1d} - K_a - k_H`
    (with structural damping c > 0 no amplitude balances: none exists at all)."""
    f = float(scipy.optimize.brentq(lambda x: aircraft_loop(scenario, x, amplitude_rad).imag,
                                    f_lo_hz, f_hi_hz, xtol=1e-3))  # fmt: skip
    p0 = model_stick_prediction(scenario, amplitude_rad)
    ms = scenario.stations[0].model_stick
    k_alpha = (ms.gearing**2 * p0.qbar_pa * ms.elevator_area_m2 * ms.elevator_chord_m
               * ms.kh_alpha_1_rad)  # fmt: skip
    # K1d + K_a: the predicted stiffness less the aircraft loop's and the cubic's parts
    k_lin = (p0.stiffness_n_m_rad - k_alpha * p0.aircraft_loop.real
             - 0.75 * ms.k2_n_m_rad3 * amplitude_rad**2)  # fmt: skip
    w = 2 * math.pi * f
    h = aircraft_loop(scenario, f, amplitude_rad)
    need = ms.inertia_kg_m2 * w * w - k_lin - k_alpha * h.real
    amp = math.sqrt(need / (0.75 * ms.k2_n_m_rad3)) if need > 0 and ms.k2_n_m_rad3 > 0 else math.inf
    return {"frequency_hz": f, "amplitude_rad": amp, "stick_frequency_hz": p0.frequency_hz}
