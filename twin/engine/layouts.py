"""Declared rows and channel tables of the compiled loops (:mod:`twin.engine.kernel` for the
air-load stations, :mod:`twin.engine.stick_kernel` for the control loader).

Generated into :mod:`twin.engine.slots`, with the compiled row writers of both channel tables:
a logged channel is one :class:`~twin.core.layout.Channel` line here (name, unit, what it is,
the expression of its value in the writer), nothing else.
"""

from __future__ import annotations

from twin.controllers.layouts import LOADER_STATE
from twin.core.layout import Channel, Channels, Codes, Layout, slot

# ---- air-load stations ----------------------------------------------------------------------
DUT_TYPES = Codes("actuator under test", "DUT", ("none", "ema", "sha", "fmu"))
REFERENCE_MODES = Codes("force reference", "REF", ("profile", "dut_position"))

STATION_IDS = Layout("station MuJoCo addresses", "ID", (
    slot("rod_qpos", "1", "load rod slide qpos address", lambda c: c.rod_qpos),
    slot("rod_dof", "1", "load rod slide dof address", lambda c: c.rod_dof),
    slot("lc_qpos", "1", "load-cell slide qpos address", lambda c: c.lc_qpos),
    slot("act", "1", "load cylinder force actuator", lambda c: c.act),
    slot("surf_qpos", "1", "surface hinge qpos address (-1 none)", lambda c: c.surf_qpos),
    slot("dut_qpos", "1", "DUT slide qpos address (-1 none)", lambda c: c.dut_qpos),
    slot("dut_dof", "1", "DUT slide dof address (-1 none)", lambda c: c.dut_dof),
    slot("rotor_dof", "1", "EMA rotor dof address (-1 none)", lambda c: c.rotor_dof),
    slot("dut_act", "1", "DUT actuator: EMA motor, SHA or FMU force (-1 none)",
         lambda c: c.dut_act),
), dtype="int64")  # fmt: skip

STATION_CONFIG = Layout("station configuration", "SC", (
    slot("lc_k", "N/m", "load-cell stiffness", lambda c: c.lc_k),
    slot("ref_mode", "1", "force reference mode (REF_*)", lambda c: REFERENCE_MODES.code(c.ref)),
    slot("ref_gain", "N/m", "DUT-side load per DUT position (REF_DUT_POSITION)",
         lambda c: c.ref_gain),
    slot("r", "1", "lever ratio R = load force per DUT-side force", lambda c: c.ratio),
    slot("dut_type", "1", "actuator under test (DUT_*)", lambda c: DUT_TYPES.code(c.dut)),
))  # fmt: skip


REFERENCES = Layout("per-step inputs of a station", "RF", (
    slot("force", "N", "force reference profile (open loop: valve command [1])"),
    slot("dut_cmd", "m", "DUT position command"),
    slot("noise", "1", "unit-variance noise samples of the sensors (SEN_* order)", size=4),
))  # fmt: skip

STATION_CHANNELS = Channels(
    "air-load station log", "CH", "STATION_CHANNELS",
    (
        Channel("force_ref", "N", "load-cylinder force reference (open loop: valve command "
                "reference)", "pk.fref[i]"),
        Channel("force_meas", "N", "load-cell force, positive in compression (cylinder pushing)",
                "f_lc"),
        Channel("force_hyd", "N", "pressure force pA*AA - pB*AB on the piston", "diag[HD_FHYD]"),
        Channel("valve_cmd", "1", "valve command, units of rated opening", "pk.ucur[i]"),
        Channel("spool", "1", "spool position, units of rated opening", "hs[HS_X]"),
        Channel("p_a", "Pa", "chamber A pressure (absolute)", "hs[HS_PA]"),
        Channel("p_b", "Pa", "chamber B pressure (absolute)", "hs[HS_PB]"),
        Channel("p_s", "Pa", "supply pressure (absolute)", "hs[HS_PS]"),
        Channel("x_rod", "m", "load-cylinder rod displacement from mid-stroke",
                "qpos[ids[ID_ROD_QPOS]]"),
        Channel("v_rod", "m/s", "load-cylinder rod velocity", "qvel[ids[ID_ROD_DOF]]"),
        Channel("surface_angle", "rad", "control-surface hinge angle",
                "qpos[sq] if sq >= 0 else 0.0"),
        Channel("dut_x", "m", "actuator-under-test rod displacement",
                "qpos[dq] if dq >= 0 else 0.0"),
        Channel("q_a", "m^3/s", "servo-valve flow into chamber A", "diag[HD_QA]"),
        Channel("q_b", "m^3/s", "servo-valve flow into chamber B", "diag[HD_QB]"),
        Channel("q_supply", "m^3/s", "flow from the supply into the servo valve", "diag[HD_QS]"),
        Channel("q_return", "m^3/s", "flow from the servo valve to return", "diag[HD_QT]"),
        Channel("q_leak_int", "m^3/s", "internal leakage A -> B", "diag[HD_QINT]"),
        Channel("q_relief_a", "m^3/s", "chamber A relief flow to return", "diag[HD_QRELA]"),
        Channel("q_relief_b", "m^3/s", "chamber B relief flow to return", "diag[HD_QRELB]"),
        Channel("q_bypass_a", "m^3/s", "chamber A by-pass flow to return", "diag[HD_QBPA]"),
        Channel("q_bypass_b", "m^3/s", "chamber B by-pass flow to return", "diag[HD_QBPB]"),
        Channel("q_pump", "m^3/s", "pump delivery (pump_accumulator supply)", "diag[HD_QPUMP]"),
        Channel("loss_valve", "W", "throttling loss in the servo-valve lands",
                "diag[HD_LOSS_VALVE]"),
        Channel("loss_other", "W", "leakage, relief and by-pass losses", "diag[HD_LOSS_OTHER]"),
        Channel("vol_a", "m^3", "chamber A volume", "diag[HD_VA]"),
        Channel("vol_b", "m^3", "chamber B volume", "diag[HD_VB]"),
        Channel("vol_gas_a", "m^3", "void (gas/vapour) volume in A, opened at the cavitation "
                "floor", "hs[HS_VCAV_A]"),
        Channel("vol_gas_b", "m^3", "void (gas/vapour) volume in B, opened at the cavitation "
                "floor", "hs[HS_VCAV_B]"),
        Channel("dut_cmd", "m", "actuator-under-test position command", "x_cmd"),
        Channel("dut_v", "m/s", "actuator-under-test rod velocity",
                "qvel[dd] if dd >= 0 else 0.0"),
        Channel("dut_load", "N", "load on the actuator under test opposing its extension "
                "(load cell)", "-f_lc / pk.sp[i, SC_R]"),
        Channel("dut_current", "A", "EMA motor current (0 for an SHA)",
                "pk.es[i, EMAS_I] if dut_type == DUT_EMA else 0.0"),
        Channel("dut_motor_speed", "rad/s", "EMA motor speed (0 for an SHA)",
                "qvel[rd] if (dut_type == DUT_EMA and rd >= 0) else 0.0"),
        Channel("dut_valve_cmd", "1", "SHA valve command (0 for an EMA)",
                "pk.dcur[i] if dut_type == DUT_SHA else 0.0"),
        Channel("dut_p_a", "Pa", "SHA chamber A pressure (0 for an EMA)",
                "pk.dhs[i, HS_PA] if dut_type == DUT_SHA else 0.0"),
        Channel("dut_p_b", "Pa", "SHA chamber B pressure (0 for an EMA)",
                "pk.dhs[i, HS_PB] if dut_type == DUT_SHA else 0.0"),
        Channel("v_est", "m/s", "DUT speed estimated by the feed-forward's DUT model",
                "pk.fs[i, FFS_V]"),
        Channel("valve_cmd_ff", "1", "feed-forward part of the valve command",
                "pk.fs[i, FFS_UFF]"),
        Channel("force_lc_meas", "N", "load-cell sensor output", "meas[M_FLC]"),
        Channel("p_a_meas", "Pa", "pressure sensor A output (at the container if there is one)",
                "meas[M_PA]"),
        Channel("p_b_meas", "Pa", "pressure sensor B output (at the container if there is one)",
                "meas[M_PB]"),
        Channel("dut_x_meas", "m", "DUT position sensor output", "meas[M_X]"),
        Channel("force_pressure", "N", "load pressure times area from the pressure sensors",
                "meas[M_FP]"),
        Channel("force_mix", "N", "mix-filter output", "meas[M_FMIX]"),
        Channel("force_feedback", "N", "force signal the controller fed back", "meas[M_FFB]"),
        Channel("ekf_nis", "1", "EKF normalised innovation squared", "pk.ks[i, EKFS_NIS]"),
        Channel("p_ca", "Pa", "container A pressure (= chamber A without containers)",
                "hs[HS_PCA] if cont else hs[HS_PA]"),
        Channel("p_cb", "Pa", "container B pressure (= chamber B without containers)",
                "hs[HS_PCB] if cont else hs[HS_PB]"),
        Channel("q_hose_a", "m^3/s", "flow from chamber A into its container", "diag[HD_QHA]"),
        Channel("q_hose_b", "m^3/s", "flow from chamber B into its container", "diag[HD_QHB]"),
        Channel("safety_cause", "1", "rig supervisor: 0 armed, else the latched trip cause",
                "pk.svs[i, VS_CAUSE]"),
        Channel("bypass_opening", "1", "by-pass valve opening: 0 closed (energised), 1 open",
                "hs[HS_BPO]"),
        Channel("q_leak_ext", "m^3/s", "external leakage of both chambers to atmosphere "
                "(injected faults)", "diag[HD_QEXTA] + diag[HD_QEXTB]"),
        Channel("q_cross_relief", "m^3/s", "cross-port relief (force limiter) flow A -> B",
                "diag[HD_QCP]"),
        Channel("q_leak_est", "m^3/s", "rig supervisor's oil-balance leak estimate "
                "(low-passed)", "pk.svs[i, VS_LEAK_Q]"),
    ),
    writer="write_station_row",
    args="pk, i, r, qpos, qvel, x_cmd",
    preamble=(
        "ids = pk.ids[i]",
        "hs = pk.hs[i]",
        "diag = pk.diag[i]",
        "meas = pk.meas[i]",
        "dut_type = int(pk.sp[i, SC_DUT_TYPE])",
        "f_lc = -pk.sp[i, SC_LC_K] * qpos[ids[ID_LC_QPOS]]",
        "sq = ids[ID_SURF_QPOS]",
        "dq = ids[ID_DUT_QPOS]",
        "dd = ids[ID_DUT_DOF]",
        "rd = ids[ID_ROTOR_DOF]",
        "cont = pk.hp[i, HP_XMODEL] > 0.5",
    ),
    offset="1 + i * N_CH",
)  # fmt: skip

# ---- control loader -------------------------------------------------------------------------
STICK_IDS = Layout("control-loader MuJoCo addresses", "SID", (
    slot("qpos", "1", "stick pitch qpos address", lambda c: c.qpos),
    slot("dof", "1", "stick pitch dof address", lambda c: c.dof),
    slot("motor", "1", "stick motor actuator", lambda c: c.motor),
    slot("pilot", "1", "pilot force actuator", lambda c: c.pilot),
), dtype="int64")  # fmt: skip

STICK_LOOP_STATE = Layout("control-loader loop state", "SLS", (
    slot("grip", "N", "grip force sensor filter state"),
    slot("lvdt", "rad", "LVDT filter state"),
    slot("i_act", "A", "the amplifier's current of the last tick"),
), after=LOADER_STATE)  # fmt: skip

STICK_SENSORS = Layout("control-loader sensors", "SSEN", (
    slot("f_alpha", "1", "grip force low-pass factor per step", lambda c: c.f_alpha),
    slot("f_std", "N", "grip force noise std", lambda c: c.s.force_noise_std_n),
    slot("x_alpha", "1", "LVDT low-pass factor per step", lambda c: c.x_alpha),
    slot("x_std", "rad", "LVDT noise std", lambda c: c.s.lvdt_noise_std_rad),
))  # fmt: skip

STICK_FLIGHT = Layout("light aircraft exchange (held over a frame)", "SFL", (
    slot("elevator", "rad", "elevator deflection G theta_d"),
    slot("qbar", "Pa", "dynamic pressure"),
    slot("alpha", "rad", "angle of attack"),
    slot("theta", "rad", "aircraft pitch angle"),
))  # fmt: skip

STICK_CHANNELS = Channels(
    "control-loader log", "SCH", "STICK_CHANNELS",
    (
        Channel("theta", "rad", "stick angle", "th"),
        Channel("theta_meas", "rad", "LVDT output", "th_m"),
        Channel("theta_rate", "rad/s", "stick rate", "w"),
        Channel("theta_rate_meas", "rad/s", "filtered derivative of the LVDT", "st[DIS_RATE]"),
        Channel("theta_model", "rad", "model stick angle theta_d", "st[DIS_TD]"),
        Channel("theta_model_rate", "rad/s", "model stick rate", "st[DIS_TDD]"),
        Channel("error", "rad", "theta_meas - theta_d", "st[DIS_E]"),
        Channel("pilot_force", "N", "pilot's force at the grip", "force"),
        Channel("pilot_force_meas", "N", "grip force sensor output", "f_m"),
        Channel("current", "A", "motor current", "i"),
        Channel("servo_torque", "N m", "K_t N i at the stick", "row[DI_KTN] * i"),
        Channel("friction_estimate", "N m", "friction compensation torque", "st[DIS_THAT]"),
        Channel("constraint_torque", "N m", "MuJoCo constraint torque on the axis (Coulomb "
                "friction, stops)", "qfrc_con[dof]"),
        Channel("stribeck_torque", "N m", "explicit Stribeck excess of the gearbox", "strib"),
        Channel("elevator", "rad", "elevator deflection G theta_d", "flight[SFL_ELEVATOR]"),
        Channel("qbar", "Pa", "dynamic pressure (JSBSim)", "flight[SFL_QBAR]"),
        Channel("alpha", "rad", "angle of attack (JSBSim)", "flight[SFL_ALPHA]"),
        Channel("theta_aircraft", "rad", "aircraft pitch angle (JSBSim)", "flight[SFL_THETA]"),
        Channel("safety_cause", "1", "loader supervisor: 0 armed, else the latched trip cause",
                "cause"),
        Channel("theta_encoder", "rad", "motor encoder angle through the gear ratio", "th_enc"),
    ),
    writer="write_stick_row",
    args="r, th, th_m, w, st, force, f_m, i, row, qfrc_con, dof, strib, flight, cause, th_enc",
    offset="1",
)  # fmt: skip

# ---- consistency residuals (twin.engine.consistency) ----------------------------------------
CONTROL_VOLUMES = Codes("control volume of the oil-mass balance", "CV",
                        ("a", "b", "container_a", "container_b"))  # fmt: skip

CIRCUIT_BALANCE = Layout("oil-mass and power balance accumulators of a circuit", "CB", (
    slot("started", "1", "1 once the first step has been booked"),
    slot("m_prev", "kg", "oil mass of each control volume after the last step (CV_*)", size=4),
    slot("p_prev", "Pa", "pressure of each control volume after the last step", size=4),
    slot("q_prev", "kg/s", "booked net mass inflow of each control volume, last step", size=4),
    slot("void_prev", "m^3", "void (gas/vapour) volume of chambers A and B after the last step",
         size=2),
    slot("qh_prev", "m^3/s", "hose flows A and B after the last step (their inertance stores "
         "energy)", size=2),
    slot("res", "kg", "stored mass change minus booked inflow, accumulated", size=4),
    slot("res_max", "kg", "largest |res| so far", size=4),
    slot("exch", "kg", "oil exchanged: sum of |booked inflow| dt", size=4),
    slot("bound", "kg", "first-order quadrature bound: sum of dt |change of booked inflow| "
         "plus round-off", size=4),
    slot("e_res", "J", "stored-energy change minus booked net power, accumulated"),
    slot("e_in", "J", "hydraulic energy delivered: sum of |power in| dt"),
    slot("e_bound", "J", "first-order quadrature bound of the power balance"),
    slot("net_prev", "W", "booked net power into storage (in - mechanical - losses), last step"),
    slot("loss_min", "W", "smallest loss rate booked (must be >= 0)"),
))  # fmt: skip

FORCE_PATH_IDS = Layout("force-path constraints of a station", "FI", (
    slot("lp_s1", "1", "load pin: rod-eye site (-1 none)", lambda c: c.lp_s1),
    slot("lp_s2", "1", "load pin: arm site", lambda c: c.lp_s2),
    slot("dp_s1", "1", "DUT pin: rod-eye site (-1 none)", lambda c: c.dp_s1),
    slot("dp_s2", "1", "DUT pin: arm site", lambda c: c.dp_s2),
    slot("lock_eq", "1", "DUT lock equality (-1 none)", lambda c: c.lock_eq),
    slot("lock_q", "1", "DUT slide qpos address of the lock", lambda c: c.lock_q),
    slot("screw_eq", "1", "EMA ball-screw equality (-1 none)", lambda c: c.screw_eq),
    slot("screw_y", "1", "ball screw: slide qpos address", lambda c: c.screw_y),
    slot("screw_x", "1", "ball screw: rotor qpos address", lambda c: c.screw_x),
), dtype="int64")  # fmt: skip

FORCE_PATH = Layout("largest constraint violations of the force path", "FV", (
    slot("load_pin", "m", "load pin: largest distance between its two sites"),
    slot("dut_pin", "m", "DUT pin: largest distance between its two sites"),
    slot("lock", "m", "DUT lock: largest slide displacement from its target (while active)"),
    slot("screw", "m", "ball screw: largest slide error against lead x rotor angle"),
    slot("f_lc", "N", "largest load-cell force magnitude (the force through the path)"),
    slot("weight", "N", "weight of the station's moving bodies (0 with gravity off; set at build)"),
))  # fmt: skip

STICK_BALANCE = Layout("control-loader energy balance accumulators", "SB", (
    slot("started", "1", "1 once the first step has been booked"),
    slot("w_prev", "rad/s", "stick rate before the last step"),
    slot("ke_prev", "J", "kinetic energy before the last step"),
    slot("res", "J", "kinetic-energy change minus the work of all torques, accumulated"),
    slot("res_max", "J", "largest |res| so far"),
    slot("work_in", "J", "sum of |work of the motor and the pilot|"),
    slot("bound", "J", "first-order bound of the kinetic-energy balance"),
    slot("p_prev", "W", "power of all torques of the last step"),
    slot("dissipated", "J", "energy taken by the passive feel's dissipative elements "
         "(Stribeck, damping, friction and stops)"),
    slot("d_bound", "J", "first-order bound of the dissipated energy"),
    slot("pd_prev", "W", "dissipative power of the last step"),
))  # fmt: skip
