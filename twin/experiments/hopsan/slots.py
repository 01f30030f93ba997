"""Slot indices, codes and channel tables of ``twin.experiments.hopsan``.

Generated from ``twin/experiments/hopsan/layouts.py`` by ``python -m twin.core.layout``:
do not edit; change the declaration and generate again (a test fails when this file
is stale)."""

# fmt: off

from twin.core.jit import njit
from twin.hydraulics.slots import HD_QA, HD_QB, HD_QPUMP, HD_QS, HD_QSREL, HD_QT, HS_PA, HS_PB, HS_PS, HS_VCAV_A, HS_VCAV_B, HS_X

# position-servo controller (PSC_*)
PSC_KP = 0  # m/m: proportional gain
PSC_KI = 1  # 1/s: integral gain
PSC_XREF = 2  # m: spool stroke (the valve's command range)
PSC_XOFF = 3  # m: rod offset of mid-stroke
PSC_DT = 4  # s: time step
PSC_T0 = 5  # s: time of the first step
PSC_INTEG0 = 6  # m s: initial integral
N_PSC = 7  # length of the position-servo controller row

# position-servo log (PSCH_*)
PSCH_TIME = 0  # s: time
PSCH_REFERENCE = 1  # m: reference
PSCH_POSITION = 2  # m: position
PSCH_VELOCITY = 3  # m/s: velocity
PSCH_VALVE_INPUT = 4  # m: valve_input
PSCH_SPOOL = 5  # m: spool
PSCH_P_A = 6  # Pa: p_a
PSCH_P_B = 7  # Pa: p_b
PSCH_P_S = 8  # Pa: p_s
PSCH_Q_A = 9  # m^3/s: q_a
PSCH_Q_B = 10  # m^3/s: q_b
PSCH_Q_RELIEF = 11  # m^3/s: q_relief
PSCH_Q_PUMP = 12  # m^3/s: q_pump
PSCH_FORCE = 13  # N: force
PSCH_VOL_GAS_A = 14  # m^3: vol_gas_a
PSCH_VOL_GAS_B = 15  # m^3: vol_gas_b
N_PSCH = 16  # channels of the position-servo log
CHANNELS = (
    ('time', 's', 'simulation time'),
    ('reference', 'm', 'position reference (Step#out)'),
    ('position', 'm', 'mass position (Position_Sensor#out)'),
    ('velocity', 'm/s', 'mass velocity (Mass#P2#Velocity)'),
    ('valve_input', 'm', 'spool demand before the stroke clip (4_3_Servo_Valve#in)'),
    ('spool', 'm', 'spool position (4_3_Servo_Valve#xv)'),
    ('p_a', 'Pa', 'chamber A pressure (4_3_Servo_Valve#PA#Pressure)'),
    ('p_b', 'Pa', 'chamber B pressure (4_3_Servo_Valve#PB#Pressure)'),
    ('p_s', 'Pa', 'supply pressure (4_3_Servo_Valve#PP#Pressure)'),
    ('q_a', 'm^3/s', 'valve flow into chamber A (4_3_Servo_Valve#PA#Flow)'),
    ('q_b', 'm^3/s', 'valve flow into chamber B (4_3_Servo_Valve#PB#Flow)'),
    ('q_relief', 'm^3/s', 'supply relief flow to tank'),
    ('q_pump', 'm^3/s', 'pump delivery'),
    ('force', 'N', 'piston force applied to the mass (Cylinder_C#P3#Force)'),
    ('vol_gas_a', 'm^3', 'volume released at the cavitation floor in chamber A'),
    ('vol_gas_b', 'm^3', 'volume released at the cavitation floor in chamber B'),
)

# valve-cylinder-spring log (VCSCH_*)
VCSCH_TIME = 0  # s: time
VCSCH_SPOOL_COMMAND = 1  # m: spool_command
VCSCH_SPOOL_POSITION = 2  # m: spool_position
VCSCH_P_A = 3  # Pa: p_a
VCSCH_P_B = 4  # Pa: p_b
VCSCH_Q_A = 5  # m^3/s: q_a
VCSCH_Q_B = 6  # m^3/s: q_b
VCSCH_Q_SUPPLY = 7  # m^3/s: q_supply
VCSCH_Q_TANK = 8  # m^3/s: q_tank
VCSCH_PISTON_POSITION = 9  # m: piston_position
VCSCH_PISTON_VELOCITY = 10  # m/s: piston_velocity
VCSCH_SPRING_FORCE = 11  # N: spring_force
VCSCH_ROD_FORCE = 12  # N: rod_force
N_VCSCH = 13  # channels of the valve-cylinder-spring log
VCS_CHANNELS = (
    ('time', 's', 'simulation time'),
    ('spool_command', 'm', 'spool demand (4_3_Servo_Valve#in)'),
    ('spool_position', 'm', 'spool position (4_3_Servo_Valve#xv)'),
    ('p_a', 'Pa', 'chamber A pressure (4_3_Servo_Valve#PA#Pressure)'),
    ('p_b', 'Pa', 'chamber B pressure (4_3_Servo_Valve#PB#Pressure)'),
    ('q_a', 'm^3/s', 'valve flow into chamber A'),
    ('q_b', 'm^3/s', 'valve flow into chamber B'),
    ('q_supply', 'm^3/s', 'flow from the supply into the valve'),
    ('q_tank', 'm^3/s', 'flow from the valve to the tank'),
    ('piston_position', 'm', 'piston (= mass) displacement from mid stroke'),
    ('piston_velocity', 'm/s', 'its velocity'),
    ('spring_force', 'N', 'force in the spring (load cell), + compression'),
    ('rod_force', 'N', 'force of the cylinder rod on the mass'),
)


@njit
def write_servo_row(r, t, reference, x, v, u, s, xref, diag, force):
    """Write one row of the position-servo log (generated)."""
    c0 = 0
    r[c0 + PSCH_TIME] = t
    r[c0 + PSCH_REFERENCE] = reference
    r[c0 + PSCH_POSITION] = x
    r[c0 + PSCH_VELOCITY] = v
    r[c0 + PSCH_VALVE_INPUT] = u
    r[c0 + PSCH_SPOOL] = s[HS_X] * xref
    r[c0 + PSCH_P_A] = s[HS_PA]
    r[c0 + PSCH_P_B] = s[HS_PB]
    r[c0 + PSCH_P_S] = s[HS_PS]
    r[c0 + PSCH_Q_A] = diag[HD_QA]
    r[c0 + PSCH_Q_B] = diag[HD_QB]
    r[c0 + PSCH_Q_RELIEF] = diag[HD_QSREL]
    r[c0 + PSCH_Q_PUMP] = diag[HD_QPUMP]
    r[c0 + PSCH_FORCE] = force
    r[c0 + PSCH_VOL_GAS_A] = s[HS_VCAV_A]
    r[c0 + PSCH_VOL_GAS_B] = s[HS_VCAV_B]


@njit
def write_vcs_row(r, t, cmd, x, v, s, xref, diag, force, k_spring):
    """Write one row of the valve-cylinder-spring log (generated)."""
    c0 = 0
    r[c0 + VCSCH_TIME] = t
    r[c0 + VCSCH_SPOOL_COMMAND] = cmd
    r[c0 + VCSCH_SPOOL_POSITION] = s[HS_X] * xref
    r[c0 + VCSCH_P_A] = s[HS_PA]
    r[c0 + VCSCH_P_B] = s[HS_PB]
    r[c0 + VCSCH_Q_A] = diag[HD_QA]
    r[c0 + VCSCH_Q_B] = diag[HD_QB]
    r[c0 + VCSCH_Q_SUPPLY] = diag[HD_QS]
    r[c0 + VCSCH_Q_TANK] = diag[HD_QT]
    r[c0 + VCSCH_PISTON_POSITION] = x
    r[c0 + VCSCH_PISTON_VELOCITY] = v
    r[c0 + VCSCH_SPRING_FORCE] = k_spring * x
    r[c0 + VCSCH_ROD_FORCE] = force
