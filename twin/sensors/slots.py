"""Slot indices, codes and channel tables of ``twin.sensors``.

Generated from ``twin/sensors/layouts.py`` by ``python -m twin.core.layout``:
do not edit; change the declaration and generate again (a test fails when this file
is stale)."""

# fmt: off

# station sensor codes (SEN_*)
SEN_LC = 0  # lc
SEN_PA = 1  # pa
SEN_PB = 2  # pb
SEN_X = 3  # x
N_SEN = 4  # number of station sensor codes

# sensor parameters (SENF_*)
SENF_ALPHA = 0  # first-order low-pass factor per control tick 1 - exp(-2 pi f_b dt)
SENF_STD = 1  # noise standard deviation (the sensor's unit)
SENF_RES = 2  # quantisation step (0 = none)
SENF_OFF = 3  # offset
N_SENF = 4  # length of the sensor parameters row

# latest sensor outputs and fed-back signals (M_*)
M_FLC = 0  # N: load-cell sensor output
M_PA = 1  # Pa: pressure sensor A output
M_PB = 2  # Pa: pressure sensor B output
M_X = 3  # m: DUT position sensor output
M_FP = 4  # N: pressure force from the sensors
M_FMIX = 5  # N: mix-filter output
M_FFB = 6  # N: fed-back force
M_VEST = 7  # m/s: estimated DUT speed
N_M = 8  # length of the latest sensor outputs and fed-back signals row
