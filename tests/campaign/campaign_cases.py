"""The campaign file of the campaign tests: short EMA runs, 24 cases."""

from __future__ import annotations

# 50 ms of the locked EMA step (the 5 kN step at 10 ms is inside): about 50 ms of wall time
# per case once a worker has loaded the compiled kernel
SHORT = '"run.duration_s" = 0.05'

BASE = f"""
[campaign]
name = "t"
scenario = "ema-locked-step"
seed = 7
samples = 12
metrics = ["metrics.rms_force_error_n", "metrics.steps.0.rise_time_s",
           "metrics.steps.0.overshoot_pct"]

[set]
{SHORT}

[grid]
"hydraulics.oil.bulk_modulus_pa" = [1.2e9, 1.6e9]

[montecarlo."hydraulics.valve.spool_natural_frequency_hz"]
distribution = "normal"
mean = 500.0
std = 50.0
low = 350.0
high = 650.0
source = "assumed: valve bandwidth tolerance"
"""
