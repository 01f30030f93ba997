"""Slot indices, codes and channel tables of ``twin.engine``.

Generated from ``twin/engine/layouts.py`` by ``python -m twin.core.layout``:
do not edit; change the declaration and generate again (a test fails when this file
is stale)."""

# fmt: off

from twin.actuators.slots import EMAS_I
from twin.controllers.slots import DIS_E, DIS_RATE, DIS_TD, DIS_TDD, DIS_THAT, DI_KTN, EKFS_NIS, FFS_UFF, FFS_V
from twin.core.jit import njit
from twin.hydraulics.slots import HD_FHYD, HD_LOSS_OTHER, HD_LOSS_VALVE, HD_QA, HD_QB, HD_QBPA, HD_QBPB, HD_QCP, HD_QEXTA, HD_QEXTB, HD_QHA, HD_QHB, HD_QINT, HD_QPUMP, HD_QRELA, HD_QRELB, HD_QS, HD_QT, HD_VA, HD_VB, HP_XMODEL, HS_BPO, HS_PA, HS_PB, HS_PCA, HS_PCB, HS_PS, HS_VCAV_A, HS_VCAV_B, HS_X
from twin.safety.slots import VS_CAUSE, VS_LEAK_Q
from twin.sensors.slots import M_FFB, M_FLC, M_FMIX, M_FP, M_PA, M_PB, M_X

# actuator under test codes (DUT_*)
DUT_NONE = 0  # none
DUT_EMA = 1  # ema
DUT_SHA = 2  # sha
DUT_FMU = 3  # fmu
N_DUT = 4  # number of actuator under test codes

# force reference codes (REF_*)
REF_PROFILE = 0  # profile
REF_DUT_POSITION = 1  # dut_position
N_REF = 2  # number of force reference codes

# station MuJoCo addresses (ID_*)
ID_ROD_QPOS = 0  # load rod slide qpos address
ID_ROD_DOF = 1  # load rod slide dof address
ID_LC_QPOS = 2  # load-cell slide qpos address
ID_ACT = 3  # load cylinder force actuator
ID_SURF_QPOS = 4  # surface hinge qpos address (-1 none)
ID_DUT_QPOS = 5  # DUT slide qpos address (-1 none)
ID_DUT_DOF = 6  # DUT slide dof address (-1 none)
ID_ROTOR_DOF = 7  # EMA rotor dof address (-1 none)
ID_DUT_ACT = 8  # DUT actuator: EMA motor, SHA or FMU force (-1 none)
N_ID = 9  # length of the station MuJoCo addresses row

# station configuration (SC_*)
SC_LC_K = 0  # N/m: load-cell stiffness
SC_REF_MODE = 1  # force reference mode (REF_*)
SC_REF_GAIN = 2  # N/m: DUT-side load per DUT position (REF_DUT_POSITION)
SC_R = 3  # lever ratio R = load force per DUT-side force
SC_DUT_TYPE = 4  # actuator under test (DUT_*)
N_SC = 5  # length of the station configuration row

# per-step inputs of a station (RF_*)
RF_FORCE = 0  # N: force reference profile (open loop: valve command [1])
RF_DUT_CMD = 1  # m: DUT position command
RF_NOISE = 2  # unit-variance noise samples of the sensors (SEN_* order) [4]
N_RF = 6  # length of the per-step inputs of a station row

# air-load station log (CH_*)
CH_FORCE_REF = 0  # N: force_ref
CH_FORCE_MEAS = 1  # N: force_meas
CH_FORCE_HYD = 2  # N: force_hyd
CH_VALVE_CMD = 3  # 1: valve_cmd
CH_SPOOL = 4  # 1: spool
CH_P_A = 5  # Pa: p_a
CH_P_B = 6  # Pa: p_b
CH_P_S = 7  # Pa: p_s
CH_X_ROD = 8  # m: x_rod
CH_V_ROD = 9  # m/s: v_rod
CH_SURFACE_ANGLE = 10  # rad: surface_angle
CH_DUT_X = 11  # m: dut_x
CH_Q_A = 12  # m^3/s: q_a
CH_Q_B = 13  # m^3/s: q_b
CH_Q_SUPPLY = 14  # m^3/s: q_supply
CH_Q_RETURN = 15  # m^3/s: q_return
CH_Q_LEAK_INT = 16  # m^3/s: q_leak_int
CH_Q_RELIEF_A = 17  # m^3/s: q_relief_a
CH_Q_RELIEF_B = 18  # m^3/s: q_relief_b
CH_Q_BYPASS_A = 19  # m^3/s: q_bypass_a
CH_Q_BYPASS_B = 20  # m^3/s: q_bypass_b
CH_Q_PUMP = 21  # m^3/s: q_pump
CH_LOSS_VALVE = 22  # W: loss_valve
CH_LOSS_OTHER = 23  # W: loss_other
CH_VOL_A = 24  # m^3: vol_a
CH_VOL_B = 25  # m^3: vol_b
CH_VOL_GAS_A = 26  # m^3: vol_gas_a
CH_VOL_GAS_B = 27  # m^3: vol_gas_b
CH_DUT_CMD = 28  # m: dut_cmd
CH_DUT_V = 29  # m/s: dut_v
CH_DUT_LOAD = 30  # N: dut_load
CH_DUT_CURRENT = 31  # A: dut_current
CH_DUT_MOTOR_SPEED = 32  # rad/s: dut_motor_speed
CH_DUT_VALVE_CMD = 33  # 1: dut_valve_cmd
CH_DUT_P_A = 34  # Pa: dut_p_a
CH_DUT_P_B = 35  # Pa: dut_p_b
CH_V_EST = 36  # m/s: v_est
CH_VALVE_CMD_FF = 37  # 1: valve_cmd_ff
CH_FORCE_LC_MEAS = 38  # N: force_lc_meas
CH_P_A_MEAS = 39  # Pa: p_a_meas
CH_P_B_MEAS = 40  # Pa: p_b_meas
CH_DUT_X_MEAS = 41  # m: dut_x_meas
CH_FORCE_PRESSURE = 42  # N: force_pressure
CH_FORCE_MIX = 43  # N: force_mix
CH_FORCE_FEEDBACK = 44  # N: force_feedback
CH_EKF_NIS = 45  # 1: ekf_nis
CH_P_CA = 46  # Pa: p_ca
CH_P_CB = 47  # Pa: p_cb
CH_Q_HOSE_A = 48  # m^3/s: q_hose_a
CH_Q_HOSE_B = 49  # m^3/s: q_hose_b
CH_SAFETY_CAUSE = 50  # 1: safety_cause
CH_BYPASS_OPENING = 51  # 1: bypass_opening
CH_Q_LEAK_EXT = 52  # m^3/s: q_leak_ext
CH_Q_CROSS_RELIEF = 53  # m^3/s: q_cross_relief
CH_Q_LEAK_EST = 54  # m^3/s: q_leak_est
N_CH = 55  # channels of the air-load station log
STATION_CHANNELS = (
    ('force_ref', 'N', 'load-cylinder force reference (open loop: valve command reference)'),
    ('force_meas', 'N', 'load-cell force, positive in compression (cylinder pushing)'),
    ('force_hyd', 'N', 'pressure force pA*AA - pB*AB on the piston'),
    ('valve_cmd', '1', 'valve command, units of rated opening'),
    ('spool', '1', 'spool position, units of rated opening'),
    ('p_a', 'Pa', 'chamber A pressure (absolute)'),
    ('p_b', 'Pa', 'chamber B pressure (absolute)'),
    ('p_s', 'Pa', 'supply pressure (absolute)'),
    ('x_rod', 'm', 'load-cylinder rod displacement from mid-stroke'),
    ('v_rod', 'm/s', 'load-cylinder rod velocity'),
    ('surface_angle', 'rad', 'control-surface hinge angle'),
    ('dut_x', 'm', 'actuator-under-test rod displacement'),
    ('q_a', 'm^3/s', 'servo-valve flow into chamber A'),
    ('q_b', 'm^3/s', 'servo-valve flow into chamber B'),
    ('q_supply', 'm^3/s', 'flow from the supply into the servo valve'),
    ('q_return', 'm^3/s', 'flow from the servo valve to return'),
    ('q_leak_int', 'm^3/s', 'internal leakage A -> B'),
    ('q_relief_a', 'm^3/s', 'chamber A relief flow to return'),
    ('q_relief_b', 'm^3/s', 'chamber B relief flow to return'),
    ('q_bypass_a', 'm^3/s', 'chamber A by-pass flow to return'),
    ('q_bypass_b', 'm^3/s', 'chamber B by-pass flow to return'),
    ('q_pump', 'm^3/s', 'pump delivery (pump_accumulator supply)'),
    ('loss_valve', 'W', 'throttling loss in the servo-valve lands'),
    ('loss_other', 'W', 'leakage, relief and by-pass losses'),
    ('vol_a', 'm^3', 'chamber A volume'),
    ('vol_b', 'm^3', 'chamber B volume'),
    ('vol_gas_a', 'm^3', 'void (gas/vapour) volume in A, opened at the cavitation floor'),
    ('vol_gas_b', 'm^3', 'void (gas/vapour) volume in B, opened at the cavitation floor'),
    ('dut_cmd', 'm', 'actuator-under-test position command'),
    ('dut_v', 'm/s', 'actuator-under-test rod velocity'),
    ('dut_load', 'N', 'load on the actuator under test opposing its extension (load cell)'),
    ('dut_current', 'A', 'EMA motor current (0 for an SHA)'),
    ('dut_motor_speed', 'rad/s', 'EMA motor speed (0 for an SHA)'),
    ('dut_valve_cmd', '1', 'SHA valve command (0 for an EMA)'),
    ('dut_p_a', 'Pa', 'SHA chamber A pressure (0 for an EMA)'),
    ('dut_p_b', 'Pa', 'SHA chamber B pressure (0 for an EMA)'),
    ('v_est', 'm/s', "DUT speed estimated by the feed-forward's DUT model"),
    ('valve_cmd_ff', '1', 'feed-forward part of the valve command'),
    ('force_lc_meas', 'N', 'load-cell sensor output'),
    ('p_a_meas', 'Pa', 'pressure sensor A output (at the container if there is one)'),
    ('p_b_meas', 'Pa', 'pressure sensor B output (at the container if there is one)'),
    ('dut_x_meas', 'm', 'DUT position sensor output'),
    ('force_pressure', 'N', 'load pressure times area from the pressure sensors'),
    ('force_mix', 'N', 'mix-filter output'),
    ('force_feedback', 'N', 'force signal the controller fed back'),
    ('ekf_nis', '1', 'EKF normalised innovation squared'),
    ('p_ca', 'Pa', 'container A pressure (= chamber A without containers)'),
    ('p_cb', 'Pa', 'container B pressure (= chamber B without containers)'),
    ('q_hose_a', 'm^3/s', 'flow from chamber A into its container'),
    ('q_hose_b', 'm^3/s', 'flow from chamber B into its container'),
    ('safety_cause', '1', 'rig supervisor: 0 armed, else the latched trip cause'),
    ('bypass_opening', '1', 'by-pass valve opening: 0 closed (energised), 1 open'),
    ('q_leak_ext', 'm^3/s', 'external leakage of both chambers to atmosphere (injected faults)'),
    ('q_cross_relief', 'm^3/s', 'cross-port relief (force limiter) flow A -> B'),
    ('q_leak_est', 'm^3/s', "rig supervisor's oil-balance leak estimate (low-passed)"),
)

# control-loader MuJoCo addresses (SID_*)
SID_QPOS = 0  # stick pitch qpos address
SID_DOF = 1  # stick pitch dof address
SID_MOTOR = 2  # stick motor actuator
SID_PILOT = 3  # pilot force actuator
N_SID = 4  # length of the control-loader MuJoCo addresses row

# control-loader loop state (SLS_*)
SLS_GRIP = 9  # N: grip force sensor filter state
SLS_LVDT = 10  # rad: LVDT filter state
SLS_I_ACT = 11  # A: the amplifier's current of the last tick
N_SLS = 12  # length of the control-loader loop state row

# control-loader sensors (SSEN_*)
SSEN_F_ALPHA = 0  # grip force low-pass factor per step
SSEN_F_STD = 1  # N: grip force noise std
SSEN_X_ALPHA = 2  # LVDT low-pass factor per step
SSEN_X_STD = 3  # rad: LVDT noise std
N_SSEN = 4  # length of the control-loader sensors row

# light aircraft exchange (held over a frame) (SFL_*)
SFL_ELEVATOR = 0  # rad: elevator deflection G theta_d
SFL_QBAR = 1  # Pa: dynamic pressure
SFL_ALPHA = 2  # rad: angle of attack
SFL_THETA = 3  # rad: aircraft pitch angle
N_SFL = 4  # length of the light aircraft exchange (held over a frame) row

# control-loader log (SCH_*)
SCH_THETA = 0  # rad: theta
SCH_THETA_MEAS = 1  # rad: theta_meas
SCH_THETA_RATE = 2  # rad/s: theta_rate
SCH_THETA_RATE_MEAS = 3  # rad/s: theta_rate_meas
SCH_THETA_MODEL = 4  # rad: theta_model
SCH_THETA_MODEL_RATE = 5  # rad/s: theta_model_rate
SCH_ERROR = 6  # rad: error
SCH_PILOT_FORCE = 7  # N: pilot_force
SCH_PILOT_FORCE_MEAS = 8  # N: pilot_force_meas
SCH_CURRENT = 9  # A: current
SCH_SERVO_TORQUE = 10  # N m: servo_torque
SCH_FRICTION_ESTIMATE = 11  # N m: friction_estimate
SCH_CONSTRAINT_TORQUE = 12  # N m: constraint_torque
SCH_STRIBECK_TORQUE = 13  # N m: stribeck_torque
SCH_ELEVATOR = 14  # rad: elevator
SCH_QBAR = 15  # Pa: qbar
SCH_ALPHA = 16  # rad: alpha
SCH_THETA_AIRCRAFT = 17  # rad: theta_aircraft
SCH_SAFETY_CAUSE = 18  # 1: safety_cause
SCH_THETA_ENCODER = 19  # rad: theta_encoder
N_SCH = 20  # channels of the control-loader log
STICK_CHANNELS = (
    ('theta', 'rad', 'stick angle'),
    ('theta_meas', 'rad', 'LVDT output'),
    ('theta_rate', 'rad/s', 'stick rate'),
    ('theta_rate_meas', 'rad/s', 'filtered derivative of the LVDT'),
    ('theta_model', 'rad', 'model stick angle theta_d'),
    ('theta_model_rate', 'rad/s', 'model stick rate'),
    ('error', 'rad', 'theta_meas - theta_d'),
    ('pilot_force', 'N', "pilot's force at the grip"),
    ('pilot_force_meas', 'N', 'grip force sensor output'),
    ('current', 'A', 'motor current'),
    ('servo_torque', 'N m', 'K_t N i at the stick'),
    ('friction_estimate', 'N m', 'friction compensation torque'),
    ('constraint_torque', 'N m', 'MuJoCo constraint torque on the axis (Coulomb friction, stops)'),
    ('stribeck_torque', 'N m', 'explicit Stribeck excess of the gearbox'),
    ('elevator', 'rad', 'elevator deflection G theta_d'),
    ('qbar', 'Pa', 'dynamic pressure (JSBSim)'),
    ('alpha', 'rad', 'angle of attack (JSBSim)'),
    ('theta_aircraft', 'rad', 'aircraft pitch angle (JSBSim)'),
    ('safety_cause', '1', 'loader supervisor: 0 armed, else the latched trip cause'),
    ('theta_encoder', 'rad', 'motor encoder angle through the gear ratio'),
)

# control volume of the oil-mass balance codes (CV_*)
CV_A = 0  # a
CV_B = 1  # b
CV_CONTAINER_A = 2  # container_a
CV_CONTAINER_B = 3  # container_b
N_CV = 4  # number of control volume of the oil-mass balance codes

# oil-mass and power balance accumulators of a circuit (CB_*)
CB_STARTED = 0  # 1 once the first step has been booked
CB_M_PREV = 1  # kg: oil mass of each control volume after the last step (CV_*) [4]
CB_P_PREV = 5  # Pa: pressure of each control volume after the last step [4]
CB_Q_PREV = 9  # kg/s: booked net mass inflow of each control volume, last step [4]
CB_VOID_PREV = 13  # m^3: void (gas/vapour) volume of chambers A and B after the last step [2]
CB_QH_PREV = 15  # m^3/s: hose flows A and B after the last step (their inertance stores energy) [2]
CB_RES = 17  # kg: stored mass change minus booked inflow, accumulated [4]
CB_RES_MAX = 21  # kg: largest |res| so far [4]
CB_EXCH = 25  # kg: oil exchanged: sum of |booked inflow| dt [4]
CB_BOUND = 29  # kg: first-order quadrature bound: sum of dt |change of booked inflow| plus round-off [4]
CB_E_RES = 33  # J: stored-energy change minus booked net power, accumulated
CB_E_IN = 34  # J: hydraulic energy delivered: sum of |power in| dt
CB_E_BOUND = 35  # J: first-order quadrature bound of the power balance
CB_NET_PREV = 36  # W: booked net power into storage (in - mechanical - losses), last step
CB_LOSS_MIN = 37  # W: smallest loss rate booked (must be >= 0)
N_CB = 38  # length of the oil-mass and power balance accumulators of a circuit row

# force-path constraints of a station (FI_*)
FI_LP_S1 = 0  # load pin: rod-eye site (-1 none)
FI_LP_S2 = 1  # load pin: arm site
FI_DP_S1 = 2  # DUT pin: rod-eye site (-1 none)
FI_DP_S2 = 3  # DUT pin: arm site
FI_LOCK_EQ = 4  # DUT lock equality (-1 none)
FI_LOCK_Q = 5  # DUT slide qpos address of the lock
FI_SCREW_EQ = 6  # EMA ball-screw equality (-1 none)
FI_SCREW_Y = 7  # ball screw: slide qpos address
FI_SCREW_X = 8  # ball screw: rotor qpos address
N_FI = 9  # length of the force-path constraints of a station row

# largest constraint violations of the force path (FV_*)
FV_LOAD_PIN = 0  # m: load pin: largest distance between its two sites
FV_DUT_PIN = 1  # m: DUT pin: largest distance between its two sites
FV_LOCK = 2  # m: DUT lock: largest slide displacement from its target (while active)
FV_SCREW = 3  # m: ball screw: largest slide error against lead x rotor angle
FV_F_LC = 4  # N: largest load-cell force magnitude (the force through the path)
FV_WEIGHT = 5  # N: weight of the station's moving bodies (0 with gravity off; set at build)
N_FV = 6  # length of the largest constraint violations of the force path row

# control-loader energy balance accumulators (SB_*)
SB_STARTED = 0  # 1 once the first step has been booked
SB_W_PREV = 1  # rad/s: stick rate before the last step
SB_KE_PREV = 2  # J: kinetic energy before the last step
SB_RES = 3  # J: kinetic-energy change minus the work of all torques, accumulated
SB_RES_MAX = 4  # J: largest |res| so far
SB_WORK_IN = 5  # J: sum of |work of the motor and the pilot|
SB_BOUND = 6  # J: first-order bound of the kinetic-energy balance
SB_P_PREV = 7  # W: power of all torques of the last step
SB_DISSIPATED = 8  # J: energy taken by the passive feel's dissipative elements (Stribeck, damping, friction and stops)
SB_D_BOUND = 9  # J: first-order bound of the dissipated energy
SB_PD_PREV = 10  # W: dissipative power of the last step
N_SB = 11  # length of the control-loader energy balance accumulators row


@njit
def write_station_row(pk, i, r, qpos, qvel, x_cmd):
    """Write one row of the air-load station log (generated)."""
    ids = pk.ids[i]
    hs = pk.hs[i]
    diag = pk.diag[i]
    meas = pk.meas[i]
    dut_type = int(pk.sp[i, SC_DUT_TYPE])
    f_lc = -pk.sp[i, SC_LC_K] * qpos[ids[ID_LC_QPOS]]
    sq = ids[ID_SURF_QPOS]
    dq = ids[ID_DUT_QPOS]
    dd = ids[ID_DUT_DOF]
    rd = ids[ID_ROTOR_DOF]
    cont = pk.hp[i, HP_XMODEL] > 0.5
    c0 = 1 + i * N_CH
    r[c0 + CH_FORCE_REF] = pk.fref[i]
    r[c0 + CH_FORCE_MEAS] = f_lc
    r[c0 + CH_FORCE_HYD] = diag[HD_FHYD]
    r[c0 + CH_VALVE_CMD] = pk.ucur[i]
    r[c0 + CH_SPOOL] = hs[HS_X]
    r[c0 + CH_P_A] = hs[HS_PA]
    r[c0 + CH_P_B] = hs[HS_PB]
    r[c0 + CH_P_S] = hs[HS_PS]
    r[c0 + CH_X_ROD] = qpos[ids[ID_ROD_QPOS]]
    r[c0 + CH_V_ROD] = qvel[ids[ID_ROD_DOF]]
    r[c0 + CH_SURFACE_ANGLE] = qpos[sq] if sq >= 0 else 0.0
    r[c0 + CH_DUT_X] = qpos[dq] if dq >= 0 else 0.0
    r[c0 + CH_Q_A] = diag[HD_QA]
    r[c0 + CH_Q_B] = diag[HD_QB]
    r[c0 + CH_Q_SUPPLY] = diag[HD_QS]
    r[c0 + CH_Q_RETURN] = diag[HD_QT]
    r[c0 + CH_Q_LEAK_INT] = diag[HD_QINT]
    r[c0 + CH_Q_RELIEF_A] = diag[HD_QRELA]
    r[c0 + CH_Q_RELIEF_B] = diag[HD_QRELB]
    r[c0 + CH_Q_BYPASS_A] = diag[HD_QBPA]
    r[c0 + CH_Q_BYPASS_B] = diag[HD_QBPB]
    r[c0 + CH_Q_PUMP] = diag[HD_QPUMP]
    r[c0 + CH_LOSS_VALVE] = diag[HD_LOSS_VALVE]
    r[c0 + CH_LOSS_OTHER] = diag[HD_LOSS_OTHER]
    r[c0 + CH_VOL_A] = diag[HD_VA]
    r[c0 + CH_VOL_B] = diag[HD_VB]
    r[c0 + CH_VOL_GAS_A] = hs[HS_VCAV_A]
    r[c0 + CH_VOL_GAS_B] = hs[HS_VCAV_B]
    r[c0 + CH_DUT_CMD] = x_cmd
    r[c0 + CH_DUT_V] = qvel[dd] if dd >= 0 else 0.0
    r[c0 + CH_DUT_LOAD] = -f_lc / pk.sp[i, SC_R]
    r[c0 + CH_DUT_CURRENT] = pk.es[i, EMAS_I] if dut_type == DUT_EMA else 0.0
    r[c0 + CH_DUT_MOTOR_SPEED] = qvel[rd] if (dut_type == DUT_EMA and rd >= 0) else 0.0
    r[c0 + CH_DUT_VALVE_CMD] = pk.dcur[i] if dut_type == DUT_SHA else 0.0
    r[c0 + CH_DUT_P_A] = pk.dhs[i, HS_PA] if dut_type == DUT_SHA else 0.0
    r[c0 + CH_DUT_P_B] = pk.dhs[i, HS_PB] if dut_type == DUT_SHA else 0.0
    r[c0 + CH_V_EST] = pk.fs[i, FFS_V]
    r[c0 + CH_VALVE_CMD_FF] = pk.fs[i, FFS_UFF]
    r[c0 + CH_FORCE_LC_MEAS] = meas[M_FLC]
    r[c0 + CH_P_A_MEAS] = meas[M_PA]
    r[c0 + CH_P_B_MEAS] = meas[M_PB]
    r[c0 + CH_DUT_X_MEAS] = meas[M_X]
    r[c0 + CH_FORCE_PRESSURE] = meas[M_FP]
    r[c0 + CH_FORCE_MIX] = meas[M_FMIX]
    r[c0 + CH_FORCE_FEEDBACK] = meas[M_FFB]
    r[c0 + CH_EKF_NIS] = pk.ks[i, EKFS_NIS]
    r[c0 + CH_P_CA] = hs[HS_PCA] if cont else hs[HS_PA]
    r[c0 + CH_P_CB] = hs[HS_PCB] if cont else hs[HS_PB]
    r[c0 + CH_Q_HOSE_A] = diag[HD_QHA]
    r[c0 + CH_Q_HOSE_B] = diag[HD_QHB]
    r[c0 + CH_SAFETY_CAUSE] = pk.svs[i, VS_CAUSE]
    r[c0 + CH_BYPASS_OPENING] = hs[HS_BPO]
    r[c0 + CH_Q_LEAK_EXT] = diag[HD_QEXTA] + diag[HD_QEXTB]
    r[c0 + CH_Q_CROSS_RELIEF] = diag[HD_QCP]
    r[c0 + CH_Q_LEAK_EST] = pk.svs[i, VS_LEAK_Q]


@njit
def write_stick_row(r, th, th_m, w, st, force, f_m, i, row, qfrc_con, dof, strib, flight, cause, th_enc):
    """Write one row of the control-loader log (generated)."""
    c0 = 1
    r[c0 + SCH_THETA] = th
    r[c0 + SCH_THETA_MEAS] = th_m
    r[c0 + SCH_THETA_RATE] = w
    r[c0 + SCH_THETA_RATE_MEAS] = st[DIS_RATE]
    r[c0 + SCH_THETA_MODEL] = st[DIS_TD]
    r[c0 + SCH_THETA_MODEL_RATE] = st[DIS_TDD]
    r[c0 + SCH_ERROR] = st[DIS_E]
    r[c0 + SCH_PILOT_FORCE] = force
    r[c0 + SCH_PILOT_FORCE_MEAS] = f_m
    r[c0 + SCH_CURRENT] = i
    r[c0 + SCH_SERVO_TORQUE] = row[DI_KTN] * i
    r[c0 + SCH_FRICTION_ESTIMATE] = st[DIS_THAT]
    r[c0 + SCH_CONSTRAINT_TORQUE] = qfrc_con[dof]
    r[c0 + SCH_STRIBECK_TORQUE] = strib
    r[c0 + SCH_ELEVATOR] = flight[SFL_ELEVATOR]
    r[c0 + SCH_QBAR] = flight[SFL_QBAR]
    r[c0 + SCH_ALPHA] = flight[SFL_ALPHA]
    r[c0 + SCH_THETA_AIRCRAFT] = flight[SFL_THETA]
    r[c0 + SCH_SAFETY_CAUSE] = cause
    r[c0 + SCH_THETA_ENCODER] = th_enc
