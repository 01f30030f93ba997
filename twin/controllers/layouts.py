"""Declared rows of the controllers: the air-load force controller, the feed-forward link with
its DUT models, the EKF (:mod:`twin.controllers.force`, :mod:`.feedforward`, :mod:`.filters`)
and the control loader's dynamic inversion (:mod:`twin.controllers.loader`).

Generated into :mod:`twin.controllers.slots`. Each parameter row is packed from a context ``c``
named in its pack function.
"""

from __future__ import annotations

import math

from twin.core.layout import Codes, Layout, slot

# ---- force controller (ctx: p ForceControllerParams, dt control step, ap piston area) -------
FEEDBACKS = Codes("fed-back force signal", "FB", ("load_cell", "load_pressure", "mix", "mix_ekf"))
FORCE_MODES = Codes("force controller mode", "FCM", ("force", "open_loop"))

FORCE_CONTROLLER = Layout("force controller parameters", "FC", (
    slot("kp", "1/N", "proportional gain", lambda c: c.p.proportional_gain_1_n),
    slot("ulim", "1", "valve command limit", lambda c: c.p.command_limit),
    slot("mode", "1", "mode code (FCM_*)", lambda c: FORCE_MODES.code(c.p.mode)),
    slot("fb", "1", "feedback code (FB_*)", lambda c: FEEDBACKS.code(c.p.feedback)),
    slot("mixa", "1", "mix-filter low-pass factor per control tick",
         lambda c: 1.0 - math.exp(-2.0 * math.pi * c.p.mix_corner_hz * c.dt)),
    slot("ap", "m^2", "piston area (force <-> load pressure)", lambda c: c.ap),
))  # fmt: skip

# ---- feed-forward (ctx: ff, fit, model, m (model params), ap, ratio, drop, dt) --------------
DUT_MODELS = Codes("feed-forward DUT model", "FFM", ("none", "ema", "sha"))


def _ema(attr):
    return lambda c: getattr(c.m, attr) if c.model == "ema" else 0.0


def _sha(attr):
    return lambda c: getattr(c.m, attr) if c.model == "sha" else 0.0


FEEDFORWARD = Layout("feed-forward parameters", "FF", (
    slot("on", "1", "1: feed-forward enabled", lambda c: 1.0 if c.ff.enabled else 0.0),
    slot("gain", "1", "gain of the link", lambda c: c.ff.gain),
    slot("bias", "1", "bias of the link", lambda c: c.ff.bias),
    slot("c0", "1", "inverse flow curve coefficient c0", lambda c: c.fit.coefficients[0]),
    slot("c1", "1/(m^3/(s Pa^0.5))", "inverse flow curve coefficient c1",
         lambda c: c.fit.coefficients[1]),
    slot("c2", "1/(m^3/(s Pa^0.5))^2", "inverse flow curve coefficient c2",
         lambda c: c.fit.coefficients[2]),
    slot("c3", "1/(m^3/(s Pa^0.5))^3", "inverse flow curve coefficient c3",
         lambda c: c.fit.coefficients[3]),
    slot("ap", "m^2", "load piston area", lambda c: c.ap),
    slot("ratio", "1", "load rod speed per DUT speed", lambda c: c.ratio),
    slot("pspt", "Pa", "valve pressure drop at no load (supply - return)", lambda c: c.drop),
    slot("model", "1", "DUT model code (FFM_*)", lambda c: DUT_MODELS.code(c.model)),
    slot("fbmeas", "1", "1: the measured DUT position closes the model's loop",
         lambda c: 1.0 if c.ff.position_feedback == "measured" else 0.0),
    slot("delay", "1", "DUT command delay in control ticks",
         lambda c: c.ff.command_delay_s / c.dt),
    slot("kt", "N m/A", "EMA model torque constant", _ema("torque_constant_n_m_a")),
    slot("j", "kg m^2", "EMA model inertia", _ema("rotor_inertia_kg_m2")),
    slot("b", "N m s/rad", "EMA model viscous friction", _ema("viscous_friction_n_m_s")),
    slot("lead", "m", "EMA model screw lead", _ema("screw_lead_m")),
    slot("imax", "A", "EMA model current limit", _ema("current_limit_a")),
    slot("wmax", "rad/s", "EMA model speed limit", _ema("speed_limit_rad_s")),
    slot("kx", "1/s", "EMA model position gain", _ema("position_gain_1_s")),
    slot("kw", "A s/rad", "EMA model speed gain", _ema("speed_gain_a_s_rad")),
    slot("kwi", "A/rad", "EMA model speed integral gain", _ema("speed_integral_a_rad")),
    slot("skp", "1/m", "SHA model position gain", _sha("position_gain_1_m")),
    slot("sw", "rad/s", "SHA model natural frequency", _sha("natural_frequency_rad_s")),
    slot("sd", "1", "SHA model damping ratio", _sha("damping_ratio")),
    slot("sxmax", "1", "SHA model maximum valve position", _sha("valve_max")),
    slot("sxmin", "1", "SHA model minimum valve position", _sha("valve_min")),
    slot("scqw", "m^2", "SHA model Cq w x_v,max", _sha("flow_area_m2")),
    slot("sa", "m^2", "SHA model piston area", _sha("piston_area_m2")),
    slot("srho", "kg/m^3", "SHA model oil density", _sha("density_kg_m3")),
    slot("sps", "Pa", "SHA model supply pressure", _sha("supply_pressure_pa")),
))  # fmt: skip

FEEDFORWARD_STATE = Layout("feed-forward state", "FFS", (
    slot("v", "m/s", "estimated DUT speed"),
    slot("x", "m", "model DUT position"),
    slot("a", "", "model state 1 (EMA: motor speed [rad/s]; SHA: valve position [1])"),
    slot("b", "", "model state 2 (SHA: valve velocity [1/s])"),
    slot("int", "A", "EMA model speed-loop integral"),
    slot("uff", "1", "feed-forward valve command"),
))  # fmt: skip

# ---- EKF (ctx: e EKFParams, dt, a1, a2, oil, vol, drop, ap, kl) -----------------------------
EKF_PARAMS = Layout("EKF parameters", "EKF", (
    slot("ts", "s", "sample time", lambda c: c.dt),
    slot("tau", "s", "valve time constant", lambda c: c.e.valve_time_constant_s),
    slot("cq", "1", "discharge coefficient", lambda c: c.e.discharge_coefficient),
    slot("a1", "m^2", "opening curve A1 (x|x| term)", lambda c: c.a1),
    slot("a2", "m^2", "opening curve A2 (linear term)", lambda c: c.a2),
    slot("rho", "kg/m^3", "oil density", lambda c: c.rho),
    slot("c4bv", "Pa/m^3", "4 beta / V", lambda c: 4.0 * c.beta / c.vol),
    slot("drop", "Pa", "supply - return", lambda c: c.drop),
    slot("ap", "m^2", "mean piston area", lambda c: c.ap),
    slot("kl", "m^3/(s Pa)", "laminar leakage (null pressure gain)", lambda c: c.kl),
    slot("q1", "1", "process noise variance of the spool",
         lambda c: c.e.process_noise_spool**2),
    slot("q2", "Pa^2", "process noise variance of the load pressure",
         lambda c: c.e.process_noise_pressure_pa**2),
    slot("r", "Pa^2", "measurement noise variance", lambda c: c.e.measurement_noise_pa**2),
))  # fmt: skip

EKF_STATE = Layout("EKF state", "EKFS", (
    slot("x1", "1", "spool position estimate"),
    slot("x2", "Pa", "load pressure estimate"),
    slot("p11", "1", "covariance P11"),
    slot("p12", "Pa", "covariance P12"),
    slot("p21", "Pa", "covariance P21"),
    slot("p22", "Pa^2", "covariance P22"),
    slot("y", "Pa", "innovation"),
    slot("nis", "1", "normalised innovation squared"),
))  # fmt: skip

# ---- control loader (ctx: stick, model, di, fric, j_plant, dt) ------------------------------
FRICTION_COMPENSATIONS = Codes("friction compensation", "DIC", ("none", "table", "observer"))

LOADER_PARAMS = Layout("dynamic-inversion controller parameters", "DI", (
    slot("j", "kg m^2", "plant inertia at the stick (MuJoCo)", lambda c: c.j_plant),
    slot("k1", "N m/rad", "plant K1 in the inversion (eq. 5: the loader knows its stick)",
         lambda c: c.stick.k1_n_m_rad),
    slot("k2", "N m/rad^3", "plant K2 in the inversion", lambda c: c.stick.k2_n_m_rad3),
    slot("c", "N m s/rad", "plant C in the inversion", lambda c: c.stick.damping_n_m_s_rad),
    slot("ktn", "N m/A", "K_t N at the stick",
         lambda c: c.stick.torque_constant_n_m_a * c.stick.gear_ratio),
    slot("imax", "A", "amplifier current limit", lambda c: c.stick.current_limit_a),
    slot("arm", "m", "grip arm", lambda c: c.stick.grip_arm_m),
    slot("jd", "kg m^2", "model stick inertia", lambda c: c.model.inertia_kg_m2),
    slot("k1d", "N m/rad", "model stick K1", lambda c: c.model.k1_n_m_rad),
    slot("k2d", "N m/rad^3", "model stick K2", lambda c: c.model.k2_n_m_rad3),
    slot("cd", "N m s/rad", "model stick C", lambda c: c.model.damping_n_m_s_rad),
    slot("g", "rad/rad", "elevator gearing", lambda c: c.model.gearing),
    slot("qsc", "m^3", "elevator area x chord (times qbar at run time)",
         lambda c: c.model.elevator_area_m2 * c.model.elevator_chord_m),
    slot("ch0", "1", "hinge-moment coefficient Ch0", lambda c: c.model.ch0),
    slot("kdd", "s", "Kh_delta_dot", lambda c: c.model.kh_delta_dot_s),
    slot("kd_", "1/rad", "Kh_delta", lambda c: c.model.kh_delta_1_rad),
    slot("ka", "1/rad", "Kh_alpha", lambda c: c.model.kh_alpha_1_rad),
    slot("dw", "1", "downwash gradient", lambda c: c.model.downwash_gradient),
    slot("kp", "1/s^2", "dynamic-inversion Kp", lambda c: c.di.kp_1_s2),
    slot("kdg", "1/s", "dynamic-inversion Kd", lambda c: c.di.kd_1_s),
    slot("comp", "1", "friction compensation code (DIC_*)",
         lambda c: FRICTION_COMPENSATIONS.code(c.di.friction_compensation)),
    slot("lobs", "rad/s", "friction observer bandwidth", lambda c: c.di.observer_bandwidth_rad_s),
    slot("ratea", "1", "LVDT rate filter factor per tick",
         lambda c: 1.0 - math.exp(-2 * math.pi * c.di.rate_filter_hz * c.dt)),
    slot("mode", "1", "0 closed loop, 1 open loop",
         lambda c: 0.0 if c.di.mode == "closed_loop" else 1.0),
    slot("ts", "N m", "static friction", lambda c: c.fric.static_n_m),
    slot("tc", "N m", "Coulomb friction", lambda c: c.fric.coulomb_n_m),
    slot("ws", "rad/s", "Stribeck velocity", lambda c: c.fric.stribeck_velocity_rad_s),
    slot("vsm", "rad/s", "Stribeck smoothing velocity", lambda c: c.fric.smoothing_velocity_rad_s),
    slot("pk1", "N m/rad", "plant's own K1 (its passive feel, applied to MuJoCo)",
         lambda c: c.stick.k1_n_m_rad),
    slot("pk2", "N m/rad^3", "plant's own K2 (its passive feel, applied to MuJoCo)",
         lambda c: c.stick.k2_n_m_rad3),
    slot("tdmax", "rad", "model stick travel (the plant's hard stops, twin/mjcf/stick)",
         lambda c: c.stop_rad),
))  # fmt: skip

LOADER_STATE = Layout("dynamic-inversion controller state", "DIS", (
    slot("td", "rad", "model stick angle theta_d"),
    slot("tdd", "rad/s", "model stick rate"),
    slot("tddd", "rad/s^2", "model stick acceleration"),
    slot("thprev", "rad", "last LVDT reading (rate filter)"),
    slot("rate", "rad/s", "filtered stick rate"),
    slot("xi", "N m", "friction observer state"),
    slot("that", "N m", "friction torque estimate"),
    slot("i", "A", "motor current command"),
    slot("e", "rad", "tracking error"),
))  # fmt: skip
