"""Slot indices, codes and channel tables of ``twin.controllers``.

Generated from ``twin/controllers/layouts.py`` by ``python -m twin.core.layout``:
do not edit; change the declaration and generate again (a test fails when this file
is stale)."""

# fmt: off

# fed-back force signal codes (FB_*)
FB_LOAD_CELL = 0  # load_cell
FB_LOAD_PRESSURE = 1  # load_pressure
FB_MIX = 2  # mix
FB_MIX_EKF = 3  # mix_ekf
N_FB = 4  # number of fed-back force signal codes

# force controller mode codes (FCM_*)
FCM_FORCE = 0  # force
FCM_OPEN_LOOP = 1  # open_loop
N_FCM = 2  # number of force controller mode codes

# force controller parameters (FC_*)
FC_KP = 0  # 1/N: proportional gain
FC_ULIM = 1  # valve command limit
FC_MODE = 2  # mode code (FCM_*)
FC_FB = 3  # feedback code (FB_*)
FC_MIXA = 4  # mix-filter low-pass factor per control tick
FC_AP = 5  # m^2: piston area (force <-> load pressure)
N_FC = 6  # length of the force controller parameters row

# feed-forward DUT model codes (FFM_*)
FFM_NONE = 0  # none
FFM_EMA = 1  # ema
FFM_SHA = 2  # sha
N_FFM = 3  # number of feed-forward DUT model codes

# feed-forward parameters (FF_*)
FF_ON = 0  # 1: feed-forward enabled
FF_GAIN = 1  # gain of the link
FF_BIAS = 2  # bias of the link
FF_C0 = 3  # inverse flow curve coefficient c0
FF_C1 = 4  # 1/(m^3/(s Pa^0.5)): inverse flow curve coefficient c1
FF_C2 = 5  # 1/(m^3/(s Pa^0.5))^2: inverse flow curve coefficient c2
FF_C3 = 6  # 1/(m^3/(s Pa^0.5))^3: inverse flow curve coefficient c3
FF_AP = 7  # m^2: load piston area
FF_RATIO = 8  # load rod speed per DUT speed
FF_PSPT = 9  # Pa: valve pressure drop at no load (supply - return)
FF_MODEL = 10  # DUT model code (FFM_*)
FF_FBMEAS = 11  # 1: the measured DUT position closes the model's loop
FF_DELAY = 12  # DUT command delay in control ticks
FF_KT = 13  # N m/A: EMA model torque constant
FF_J = 14  # kg m^2: EMA model inertia
FF_B = 15  # N m s/rad: EMA model viscous friction
FF_LEAD = 16  # m: EMA model screw lead
FF_IMAX = 17  # A: EMA model current limit
FF_WMAX = 18  # rad/s: EMA model speed limit
FF_KX = 19  # 1/s: EMA model position gain
FF_KW = 20  # A s/rad: EMA model speed gain
FF_KWI = 21  # A/rad: EMA model speed integral gain
FF_SKP = 22  # 1/m: SHA model position gain
FF_SW = 23  # rad/s: SHA model natural frequency
FF_SD = 24  # SHA model damping ratio
FF_SXMAX = 25  # SHA model maximum valve position
FF_SXMIN = 26  # SHA model minimum valve position
FF_SCQW = 27  # m^2: SHA model Cq w x_v,max
FF_SA = 28  # m^2: SHA model piston area
FF_SRHO = 29  # kg/m^3: SHA model oil density
FF_SPS = 30  # Pa: SHA model supply pressure
N_FF = 31  # length of the feed-forward parameters row

# feed-forward state (FFS_*)
FFS_V = 0  # m/s: estimated DUT speed
FFS_X = 1  # m: model DUT position
FFS_A = 2  # model state 1 (EMA: motor speed [rad/s]; SHA: valve position [1])
FFS_B = 3  # model state 2 (SHA: valve velocity [1/s])
FFS_INT = 4  # A: EMA model speed-loop integral
FFS_UFF = 5  # feed-forward valve command
N_FFS = 6  # length of the feed-forward state row

# EKF parameters (EKF_*)
EKF_TS = 0  # s: sample time
EKF_TAU = 1  # s: valve time constant
EKF_CQ = 2  # discharge coefficient
EKF_A1 = 3  # m^2: opening curve A1 (x|x| term)
EKF_A2 = 4  # m^2: opening curve A2 (linear term)
EKF_RHO = 5  # kg/m^3: oil density
EKF_C4BV = 6  # Pa/m^3: 4 beta / V
EKF_DROP = 7  # Pa: supply - return
EKF_AP = 8  # m^2: mean piston area
EKF_KL = 9  # m^3/(s Pa): laminar leakage (null pressure gain)
EKF_Q1 = 10  # process noise variance of the spool
EKF_Q2 = 11  # Pa^2: process noise variance of the load pressure
EKF_R = 12  # Pa^2: measurement noise variance
N_EKF = 13  # length of the EKF parameters row

# EKF state (EKFS_*)
EKFS_X1 = 0  # spool position estimate
EKFS_X2 = 1  # Pa: load pressure estimate
EKFS_P11 = 2  # covariance P11
EKFS_P12 = 3  # Pa: covariance P12
EKFS_P21 = 4  # Pa: covariance P21
EKFS_P22 = 5  # Pa^2: covariance P22
EKFS_Y = 6  # Pa: innovation
EKFS_NIS = 7  # normalised innovation squared
N_EKFS = 8  # length of the EKF state row

# friction compensation codes (DIC_*)
DIC_NONE = 0  # none
DIC_TABLE = 1  # table
DIC_OBSERVER = 2  # observer
N_DIC = 3  # number of friction compensation codes

# dynamic-inversion controller parameters (DI_*)
DI_J = 0  # kg m^2: plant inertia at the stick (MuJoCo)
DI_K1 = 1  # N m/rad: plant K1 in the inversion (eq. 5: the loader knows its stick)
DI_K2 = 2  # N m/rad^3: plant K2 in the inversion
DI_C = 3  # N m s/rad: plant C in the inversion
DI_KTN = 4  # N m/A: K_t N at the stick
DI_IMAX = 5  # A: amplifier current limit
DI_ARM = 6  # m: grip arm
DI_JD = 7  # kg m^2: model stick inertia
DI_K1D = 8  # N m/rad: model stick K1
DI_K2D = 9  # N m/rad^3: model stick K2
DI_CD = 10  # N m s/rad: model stick C
DI_G = 11  # rad/rad: elevator gearing
DI_QSC = 12  # m^3: elevator area x chord (times qbar at run time)
DI_CH0 = 13  # hinge-moment coefficient Ch0
DI_KDD = 14  # s: Kh_delta_dot
DI_KD_ = 15  # 1/rad: Kh_delta
DI_KA = 16  # 1/rad: Kh_alpha
DI_DW = 17  # downwash gradient
DI_KP = 18  # 1/s^2: dynamic-inversion Kp
DI_KDG = 19  # 1/s: dynamic-inversion Kd
DI_COMP = 20  # friction compensation code (DIC_*)
DI_LOBS = 21  # rad/s: friction observer bandwidth
DI_RATEA = 22  # LVDT rate filter factor per tick
DI_MODE = 23  # 0 closed loop, 1 open loop
DI_TS = 24  # N m: static friction
DI_TC = 25  # N m: Coulomb friction
DI_WS = 26  # rad/s: Stribeck velocity
DI_VSM = 27  # rad/s: Stribeck smoothing velocity
DI_PK1 = 28  # N m/rad: plant's own K1 (its passive feel, applied to MuJoCo)
DI_PK2 = 29  # N m/rad^3: plant's own K2 (its passive feel, applied to MuJoCo)
DI_TDMAX = 30  # rad: model stick travel (the plant's hard stops, twin/mjcf/stick)
N_DI = 31  # length of the dynamic-inversion controller parameters row

# dynamic-inversion controller state (DIS_*)
DIS_TD = 0  # rad: model stick angle theta_d
DIS_TDD = 1  # rad/s: model stick rate
DIS_TDDD = 2  # rad/s^2: model stick acceleration
DIS_THPREV = 3  # rad: last LVDT reading (rate filter)
DIS_RATE = 4  # rad/s: filtered stick rate
DIS_XI = 5  # N m: friction observer state
DIS_THAT = 6  # N m: friction torque estimate
DIS_I = 7  # A: motor current command
DIS_E = 8  # rad: tracking error
N_DIS = 9  # length of the dynamic-inversion controller state row
