"""Declared rows and channels of the Hopsan *Position Servo* peer case
(:mod:`twin.experiments.hopsan.runner`). Generated into :mod:`twin.experiments.hopsan.slots`."""

from __future__ import annotations

from twin.core.layout import Channel, Channels, Layout, slot

SERVO_CONTROL = Layout("position-servo controller", "PSC", (
    slot("kp", "m/m", "proportional gain", lambda c: c.case.proportional_gain_m_m),
    slot("ki", "1/s", "integral gain", lambda c: c.case.integral_gain_1_s),
    slot("xref", "m", "spool stroke (the valve's command range)",
         lambda c: c.case.spool_stroke_m),
    slot("xoff", "m", "rod offset of mid-stroke", lambda c: 0.5 * c.case.stroke_m),
    slot("dt", "s", "time step", lambda c: c.dt),
    slot("t0", "s", "time of the first step", lambda c: c.t0),
    slot("integ0", "m s", "initial integral", lambda c: c.integ0),
))  # fmt: skip

SERVO_CHANNELS = Channels(
    "position-servo log", "PSCH", "CHANNELS",
    (
        Channel("time", "s", "simulation time", "t"),
        Channel("reference", "m", "position reference (Step#out)", "reference"),
        Channel("position", "m", "mass position (Position_Sensor#out)", "x"),
        Channel("velocity", "m/s", "mass velocity (Mass#P2#Velocity)", "v"),
        Channel("valve_input", "m", "spool demand before the stroke clip (4_3_Servo_Valve#in)",
                "u"),
        Channel("spool", "m", "spool position (4_3_Servo_Valve#xv)", "s[HS_X] * xref"),
        Channel("p_a", "Pa", "chamber A pressure (4_3_Servo_Valve#PA#Pressure)", "s[HS_PA]"),
        Channel("p_b", "Pa", "chamber B pressure (4_3_Servo_Valve#PB#Pressure)", "s[HS_PB]"),
        Channel("p_s", "Pa", "supply pressure (4_3_Servo_Valve#PP#Pressure)", "s[HS_PS]"),
        Channel("q_a", "m^3/s", "valve flow into chamber A (4_3_Servo_Valve#PA#Flow)",
                "diag[HD_QA]"),
        Channel("q_b", "m^3/s", "valve flow into chamber B (4_3_Servo_Valve#PB#Flow)",
                "diag[HD_QB]"),
        Channel("q_relief", "m^3/s", "supply relief flow to tank", "diag[HD_QSREL]"),
        Channel("q_pump", "m^3/s", "pump delivery", "diag[HD_QPUMP]"),
        Channel("force", "N", "piston force applied to the mass (Cylinder_C#P3#Force)", "force"),
        Channel("vol_gas_a", "m^3", "volume released at the cavitation floor in chamber A",
                "s[HS_VCAV_A]"),
        Channel("vol_gas_b", "m^3", "volume released at the cavitation floor in chamber B",
                "s[HS_VCAV_B]"),
    ),
    writer="write_servo_row",
    args="r, t, reference, x, v, u, s, xref, diag, force",
)  # fmt: skip

VCS_CHANNELS = Channels(
    "valve-cylinder-spring log", "VCSCH", "VCS_CHANNELS",
    (
        Channel("time", "s", "simulation time", "t"),
        Channel("spool_command", "m", "spool demand (4_3_Servo_Valve#in)", "cmd"),
        Channel("spool_position", "m", "spool position (4_3_Servo_Valve#xv)", "s[HS_X] * xref"),
        Channel("p_a", "Pa", "chamber A pressure (4_3_Servo_Valve#PA#Pressure)", "s[HS_PA]"),
        Channel("p_b", "Pa", "chamber B pressure (4_3_Servo_Valve#PB#Pressure)", "s[HS_PB]"),
        Channel("q_a", "m^3/s", "valve flow into chamber A", "diag[HD_QA]"),
        Channel("q_b", "m^3/s", "valve flow into chamber B", "diag[HD_QB]"),
        Channel("q_supply", "m^3/s", "flow from the supply into the valve", "diag[HD_QS]"),
        Channel("q_tank", "m^3/s", "flow from the valve to the tank", "diag[HD_QT]"),
        Channel("piston_position", "m", "piston (= mass) displacement from mid stroke", "x"),
        Channel("piston_velocity", "m/s", "its velocity", "v"),
        Channel("spring_force", "N", "force in the spring (load cell), + compression",
                "k_spring * x"),
        Channel("rod_force", "N", "force of the cylinder rod on the mass", "force"),
    ),
    writer="write_vcs_row",
    args="r, t, cmd, x, v, s, xref, diag, force, k_spring",
)  # fmt: skip
