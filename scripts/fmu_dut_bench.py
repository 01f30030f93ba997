"""What a DUT from an FMU costs: ema-dut-step with the built-in EMA and with the twin's own EMA
exported as an FMU and taken back as the DUT (``[dut] fmu``), stepped a control tick at a time
through Python (the compiled loop cannot call an FMU per tick).

    python scripts/fmu_dut_bench.py [--duration-s 0.15]

Prints both real-time factors, the slow-down, and the wall time per control tick (in all, and
in the FMU's own doStep and exchange). The measurement is :func:`twin.cosim.demo.fmu_dut_cost`.
"""

from __future__ import annotations

import argparse
import sys

from twin.core.errors import TwinError
from twin.cosim.demo import fmu_dut_cost


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration-s", type=float, default=0.15)
    args = ap.parse_args()
    try:
        r = fmu_dut_cost(args.duration_s)
    except TwinError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"ema-dut-step, {args.duration_s:g} s, {r['control_ticks']} control ticks")
    print(f"built-in EMA   real-time factor {r['builtin_real_time_factor']:6.2f}   "
          f"{r['wall_s_per_tick_builtin'] * 1e6:6.1f} us per tick")  # fmt: skip
    print(f"EMA as an FMU  real-time factor {r['fmu_real_time_factor']:6.2f}   "
          f"{r['wall_s_per_tick'] * 1e6:6.1f} us per tick ({r['wall_s_per_tick_in_fmu'] * 1e6:.1f} "
          "us in the FMU)")  # fmt: skip
    print(f"slow-down      {r['slowdown']:.1f} x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
