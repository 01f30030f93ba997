"""Slot indices, codes and channel tables of ``twin.safety``.

Generated from ``twin/safety/layouts.py`` by ``python -m twin.core.layout``:
do not edit; change the declaration and generate again (a test fails when this file
is stale)."""

# fmt: off

# injected sensor fault mode codes (FM_*)
FM_OK = 0  # ok
FM_DROPOUT = 1  # dropout
FM_BIAS = 2  # bias
FM_STUCK = 3  # stuck
FM_FIXED = 4  # fixed
FM_NAN = 5  # nan
N_FM = 6  # number of injected sensor fault mode codes

# trip-log entry codes (LOG_*)
LOG_TRIP = 1  # trip
LOG_RESET = 2  # reset
N_LOG = 2  # number of trip-log entry codes

# event schedule and trip-log counters (EVC_*)
EVC_NEXT = 0  # next event row to apply
EVC_NLOG = 1  # trip-log entries written
N_EVC = 2  # length of the event schedule and trip-log counters row

# air-load supervisor trip cause codes (TRIP_*)
TRIP_ARMED = 0  # armed
TRIP_ESTOP = 1  # estop
TRIP_SENSOR_NAN = 2  # sensor_nan
TRIP_SENSOR_RANGE = 3  # sensor_range
TRIP_SENSOR_STUCK = 4  # sensor_stuck
TRIP_SENSOR_DISAGREEMENT = 5  # sensor_disagreement
TRIP_FORCE_LIMIT = 6  # force_limit
TRIP_FORCE_ERROR = 7  # force_error
TRIP_DUT_POSITION = 8  # dut_position
TRIP_SUPPLY_PRESSURE_LOW = 9  # supply_pressure_low
TRIP_WATCHDOG = 10  # watchdog
TRIP_VALVE_MONITOR = 11  # valve_monitor
TRIP_LEAK_FLOW = 12  # leak_flow
TRIP_COMM_LOSS = 13  # comm_loss
N_TRIP = 14  # number of air-load supervisor trip cause codes

# air-load supervisor limits (VP_*)
VP_ON = 0  # 1: armed
VP_DUT_TRIP = 1  # N: DUT-side force trip level
VP_ERR = 2  # N: force-error trip level
VP_ERR_T = 3  # s: force-error debounce
VP_XMIN = 4  # m: DUT position lower limit
VP_XMAX = 5  # m: DUT position upper limit
VP_LC_RANGE = 6  # N: load-cell range
VP_PMIN = 7  # Pa: pressure transducer range minimum
VP_PMAX = 8  # Pa: pressure transducer range maximum
VP_MARGIN = 9  # out-of-range margin (fraction of span)
VP_STUCK_T = 10  # s: stuck-sensor time
VP_DIS = 11  # N: load cell vs pressure force disagreement level
VP_DIS_T = 12  # s: disagreement debounce
VP_SUP_MIN = 13  # Pa: supply pressure switch level
VP_SUP_T = 14  # s: supply pressure switch debounce
VP_WD_T = 15  # s: watchdog timeout
VP_PS_SET = 16  # Pa: supply pressure set point
VP_ERR_ON = 17  # 1: the force-error check applies (force mode)
VP_X_ON = 18  # 1: the DUT position checks apply (a moving DUT)
VP_VM = 19  # valve monitor trip level
VP_VM_T = 20  # s: valve monitor debounce
VP_LEAK = 21  # m^3/s: oil-balance leak trip level
VP_LEAK_TAU = 22  # s: leak estimate low-pass time
VP_LEAK_T = 23  # s: leak trip debounce
VP_STUCK_ON = 24  # 1: stuck test armed, per sensor (noise above resolution) [4]
N_VP = 28  # length of the air-load supervisor limits row

# air-load supervisor state (VS_*)
VS_CAUSE = 0  # latched trip cause (TRIP_*), 0 armed
VS_TRIP_T = 1  # physics step of the trip
VS_ERR_T = 2  # s: force-error timer
VS_DIS_T = 3  # s: disagreement timer
VS_SUP_T = 4  # s: supply pressure timer
VS_LAST_CTRL = 5  # physics step of the last controller tick
VS_ESTOP = 6  # E-stop input
VS_VM_T = 7  # s: valve monitor timer
VS_LEAK_Q = 8  # m^3/s: low-passed oil-balance leak estimate
VS_LEAK_T = 9  # s: leak timer
VS_LEAK_PA = 10  # Pa: last pressure A reading (oil balance)
VS_LEAK_PB = 11  # Pa: last pressure B reading (oil balance)
VS_LEAK_ON = 12  # 1: the oil balance has its first readings
VS_STUCK_T = 13  # s: stuck timers, per sensor [4]
VS_LAST = 17  # last outputs, per sensor [4]
VS_COMM = 21  # communication-loss input (1: the external inputs stopped)
VS_COMM_SILENCE = 22  # s: how long no input had arrived when it was raised
VS_COMM_LIMIT = 23  # s: the input timeout it was judged against
N_VS = 24  # length of the air-load supervisor state row

# injected faults of a station (FL_*)
FL_MODE = 0  # fault mode per sensor (FM_*) [4]
FL_VAL = 4  # fault value per sensor (bias, stuck or fixed reading) [4]
FL_OVERRUN_UNTIL = 8  # physics step at which the controller resumes
N_FL = 9  # length of the injected faults of a station row

# air-load event kind codes (EVK_*)
EVK_LOAD_CELL_DROPOUT = 1  # load_cell_dropout
EVK_LOAD_CELL_BIAS = 2  # load_cell_bias
EVK_LOAD_CELL_STUCK = 3  # load_cell_stuck
EVK_PRESSURE_SENSOR_FAILURE = 4  # pressure_sensor_failure
EVK_SENSOR_NAN = 5  # sensor_nan
EVK_SPOOL_STUCK = 6  # spool_stuck
EVK_SPOOL_HARDOVER = 7  # spool_hardover
EVK_HOSE_BURST = 8  # hose_burst
EVK_EXTERNAL_LEAK = 9  # external_leak
EVK_SUPPLY_LOSS = 10  # supply_loss
EVK_CONTROLLER_OVERRUN = 11  # controller_overrun
EVK_ESTOP = 12  # estop
EVK_RESET = 13  # reset
EVK_COMM_LOSS = 14  # comm_loss
N_EVK = 14  # number of air-load event kind codes

# air-load event schedule row (EV_*)
EV_TICK = 0  # physics step at which it applies
EV_STATION = 1  # station index, -1 all
EV_CODE = 2  # kind (EVK_*)
EV_A = 3  # first argument (event_kinds)
EV_B = 4  # second argument
N_EV = 5  # length of the air-load event schedule row row

# air-load trip-log row (TL_*)
TL_TICK = 0  # physics step
TL_STATION = 1  # station index
TL_CAUSE = 2  # trip cause (TRIP_*)
TL_DUT_FORCE = 3  # N: true force on the DUT
TL_VALUE = 4  # value that tripped
TL_LIMIT = 5  # its limit
TL_KIND = 6  # LOG_TRIP or LOG_RESET
TL_SENSOR = 7  # sensor code (SEN_*) or -1
N_TL = 8  # length of the air-load trip-log row row

# loader supervisor trip cause codes (LTRIP_*)
LTRIP_ARMED = 0  # armed
LTRIP_ESTOP = 1  # estop
LTRIP_SENSOR_NAN = 2  # sensor_nan
LTRIP_SENSOR_RANGE = 3  # sensor_range
LTRIP_WATCHDOG = 4  # watchdog
LTRIP_SENSOR_DISAGREEMENT = 5  # sensor_disagreement
LTRIP_STICK_ANGLE = 6  # stick_angle
LTRIP_STICK_RATE = 7  # stick_rate
LTRIP_CURRENT_LIMIT = 8  # current_limit
N_LTRIP = 9  # number of loader supervisor trip cause codes

# loader sensor codes (LSEN_*)
LSEN_F = 0  # f
LSEN_X = 1  # x
LSEN_ENC = 2  # enc
N_LSEN = 3  # number of loader sensor codes

# loader supervisor limits (LP_*)
LP_ON = 0  # 1: armed
LP_F_RANGE = 1  # N: grip force sensor range
LP_X_RANGE = 2  # rad: LVDT range
LP_MARGIN = 3  # out-of-range margin
LP_WD_T = 4  # s: watchdog timeout
LP_DIS = 5  # rad: LVDT vs encoder disagreement level
LP_DIS_T = 6  # s: disagreement debounce
LP_ANGLE = 7  # rad: stick angle limit
LP_ANGLE_T = 8  # N m: outward motor torque above which the angle trips
LP_RATE = 9  # rad/s: stick rate limit
LP_IMAX = 10  # A: amplifier current limit
LP_I_T = 11  # s: time at the current limit that trips
LP_ENC_Q = 12  # rad: encoder quantum at the motor
LP_GEAR = 13  # gear ratio
LP_RATE_A = 14  # rate filter factor per tick
LP_KTN = 15  # N m/A: K_t N at the stick
N_LP = 16  # length of the loader supervisor limits row

# loader supervisor state (LV_*)
LV_CAUSE = 0  # latched trip cause (LTRIP_*)
LV_ESTOP = 1  # E-stop input
LV_LAST_CTRL = 2  # physics step of the last controller tick
LV_DIS_T = 3  # s: disagreement timer
LV_I_T = 4  # s: current-limit timer
LV_ENC_PREV = 5  # rad: last encoder angle
LV_RATE = 6  # rad/s: filtered encoder rate
LV_I_SIGN = 7  # sign of the current at its limit
LV_PRIMED = 8  # 1: the rate filter has a previous sample
N_LV = 9  # length of the loader supervisor state row

# injected faults of the loader (LF_*)
LF_MODE = 0  # fault mode of the grip force and LVDT (FM_*) [2]
LF_VAL = 2  # fault value of the grip force and LVDT [2]
LF_RUNAWAY = 4  # A: runaway current (0 none)
LF_OVERRUN_UNTIL = 5  # physics step at which the controller resumes
N_LF = 6  # length of the injected faults of the loader row

# loader event kind codes (LEVK_*)
LEVK_LVDT_FAILURE = 1  # lvdt_failure
LEVK_LVDT_STUCK = 2  # lvdt_stuck
LEVK_GRIP_FORCE_DROPOUT = 3  # grip_force_dropout
LEVK_GRIP_FORCE_BIAS = 4  # grip_force_bias
LEVK_GRIP_FORCE_FAILURE = 5  # grip_force_failure
LEVK_SENSOR_NAN = 6  # sensor_nan
LEVK_MOTOR_RUNAWAY = 7  # motor_runaway
LEVK_CONTROLLER_OVERRUN = 8  # controller_overrun
LEVK_ESTOP = 9  # estop
LEVK_RESET = 10  # reset
N_LEVK = 10  # number of loader event kind codes

# loader event schedule row (LEV_*)
LEV_TICK = 0  # physics step at which it applies
LEV_CODE = 1  # kind (LEVK_*)
LEV_A = 2  # argument (event_kinds)
N_LEV = 3  # length of the loader event schedule row row

# loader trip-log row (LTL_*)
LTL_TICK = 0  # physics step
LTL_CAUSE = 1  # trip cause (LTRIP_*)
LTL_VALUE = 2  # value that tripped
LTL_LIMIT = 3  # its limit
LTL_KIND = 4  # LOG_TRIP or LOG_RESET
LTL_SENSOR = 5  # sensor code (LSEN_*) or -1
LTL_FORCE = 6  # N: pilot's force
LTL_ANGLE = 7  # rad: stick angle
N_LTL = 8  # length of the loader trip-log row row
