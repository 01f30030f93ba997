# Tunes the feed-forward link's gain and bias on a slow sine until the feedback command is
# minimised ([AL] 6.1.3, Figure 20), on both sides (ema-ff-tuning, sha-ff-tuning), from the
# untuned link (gain 1, bias 0), and prints each run of the fixed-point iteration. The station
# parts (twin/config/parts.py, TUNED_FEEDFORWARD) carry the values this prints.
import argparse
import tempfile
from pathlib import Path

from twin.analysis.feedforward_study import format_tuning, tune_feedforward


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", help="where the runs go (default: a temporary folder)")
    ap.add_argument("--duration-s", type=float, help="shorter runs (default: the scenarios')")
    ap.add_argument("--iterations", type=int, default=4, help="regression steps at most")
    args = ap.parse_args()
    over = {} if args.duration_s is None else {"run.duration_s": args.duration_s}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.out or tmp)
        for side in ("ema", "sha"):
            t = tune_feedforward(
                f"{side}-ff-tuning",
                out / side,
                overrides=over,
                gain=1.0,
                bias=0.0,
                iterations=args.iterations,
            )
            print(format_tuning(t), "\n")


if __name__ == "__main__":
    main()
