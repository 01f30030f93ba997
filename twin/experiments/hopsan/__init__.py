"""The Hopsan *Position Servo* peer case: the case's parameters (:mod:`.case`), the twin's run of
it (:mod:`.runner`) and the comparison with Hopsan's own run (:mod:`.comparison`)."""

from twin.experiments.hopsan.case import (
    PART,
    PositionServoCase,
    circuit_params,
    hopsan_relief_flow,
    pack_position_servo,
    relief_fit,
    valve_params,
)
from twin.experiments.hopsan.comparison import (
    HOPSAN_CSV,
    compare_with_hopsan,
    hopsan_state_at,
    limit_cycle,
    load_hopsan_run,
    peak,
)
from twin.experiments.hopsan.runner import (
    CHANNELS,
    HOPSAN_STEP_COST_US,
    run_position_servo,
    step_cost_us,
)

__all__ = [
    "CHANNELS",
    "HOPSAN_CSV",
    "HOPSAN_STEP_COST_US",
    "PART",
    "PositionServoCase",
    "circuit_params",
    "compare_with_hopsan",
    "hopsan_relief_flow",
    "hopsan_state_at",
    "limit_cycle",
    "load_hopsan_run",
    "pack_position_servo",
    "peak",
    "relief_fit",
    "run_position_servo",
    "step_cost_us",
    "valve_params",
]
