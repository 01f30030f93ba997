"""Slot indices, codes and channel tables of ``twin.actuators``.

Generated from ``twin/actuators/layouts.py`` by ``python -m twin.core.layout``:
do not edit; change the declaration and generate again (a test fails when this file
is stale)."""

# fmt: off

# EMA parameters (EMA_*)
EMA_KT = 0  # N m/A: motor torque constant
EMA_J = 1  # kg m^2: rotor + screw inertia
EMA_B = 2  # N m s/rad: viscous friction
EMA_LEAD = 3  # m: ball-screw lead
EMA_IMAX = 4  # A: current limit
EMA_WMAX = 5  # rad/s: motor speed limit
EMA_KX = 6  # 1/s: position-loop gain
EMA_KW = 7  # A s/rad: speed-loop proportional gain
EMA_KWI = 8  # A/rad: speed-loop integral gain
N_EMA = 9  # length of the EMA parameters row

# EMA controller state (EMAS_*)
EMAS_I = 0  # A: motor current
EMAS_INT = 1  # A: speed-loop integral
EMAS_WCMD = 2  # rad/s: motor speed command
N_EMAS = 3  # length of the EMA controller state row

# SHA position-loop parameters (SHA_*)
SHA_KP = 0  # 1/m: position gain
SHA_ULIM = 1  # valve command limit
N_SHA = 2  # length of the SHA position-loop parameters row
