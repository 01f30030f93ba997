"""Declared rows of the actuators under test (:mod:`twin.actuators.ema`, :mod:`.sha`).

Generated into :mod:`twin.actuators.slots`. Parameter rows are packed from the parameter set
itself (``c`` is :class:`~twin.actuators.ema.EMAParams` or
:class:`~twin.actuators.sha.SHAControllerParams`).
"""

from __future__ import annotations

from twin.core.layout import Layout, slot

EMA_PARAMS = Layout("EMA parameters", "EMA", (
    slot("kt", "N m/A", "motor torque constant", lambda c: c.torque_constant_n_m_a),
    slot("j", "kg m^2", "rotor + screw inertia", lambda c: c.rotor_inertia_kg_m2),
    slot("b", "N m s/rad", "viscous friction", lambda c: c.viscous_friction_n_m_s),
    slot("lead", "m", "ball-screw lead", lambda c: c.screw_lead_m),
    slot("imax", "A", "current limit", lambda c: c.current_limit_a),
    slot("wmax", "rad/s", "motor speed limit", lambda c: c.speed_limit_rad_s),
    slot("kx", "1/s", "position-loop gain", lambda c: c.position_gain_1_s),
    slot("kw", "A s/rad", "speed-loop proportional gain", lambda c: c.speed_gain_a_s_rad),
    slot("kwi", "A/rad", "speed-loop integral gain", lambda c: c.speed_integral_a_rad),
))  # fmt: skip

EMA_STATE = Layout("EMA controller state", "EMAS", (
    slot("i", "A", "motor current"),
    slot("int", "A", "speed-loop integral"),
    slot("wcmd", "rad/s", "motor speed command"),
))  # fmt: skip

SHA_CONTROLLER = Layout("SHA position-loop parameters", "SHA", (
    slot("kp", "1/m", "position gain", lambda c: c.position_gain_1_m),
    slot("ulim", "1", "valve command limit", lambda c: c.command_limit),
))  # fmt: skip
