# Prints the feed-forward studies of [AL] 6.1.3: the force error of DUT steps with the link's DUT
# model made wrong by +-10, 20, 30 % in inertia, friction and bandwidth (Figure 21; EMA and SHA
# side), and the SHA model's command delay against the force error of a DUT step and a 1 Hz
# sine ([AL]: 5 ms). The tuning of the link's gain and bias (Figure 20): feedforward_tuning.py.
import argparse
import tempfile
from pathlib import Path

from twin.analysis.feedforward_study import (
    delay_table,
    format_delay_table,
    format_mismatch_table,
    mismatch_table,
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", help="where the runs go (default: a temporary folder)")
    ap.add_argument("--quick", action="store_true", help="+-30 % and 0 / 5 ms only")
    args = ap.parse_args()
    errors = (-0.3, 0.3) if args.quick else (-0.3, -0.2, -0.1, 0.1, 0.2, 0.3)
    delays = (0.0, 0.005) if args.quick else (0.0, 0.0025, 0.005, 0.0075, 0.01)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.out or tmp)
        rows = mismatch_table("ema-dut-step-ff", out / "ema", model="ema", errors=errors)
        print(format_mismatch_table(rows, "[AL] Figure 21, EMA DUT step 10 mm at 1e5 N/m"), "\n")
        rows = mismatch_table("sha-dut-step-ff", out / "sha", model="sha", errors=errors)
        print(format_mismatch_table(rows, "SHA DUT step 10 mm at 2e6 N/m"), "\n")
        print(format_delay_table(delay_table(out / "delay", delays_s=delays)))


if __name__ == "__main__":
    main()
