"""What the in-loop consistency residuals cost (issue 21): the stepping wall time of scenarios
run with a checkout of the twin without them (--before) and this one (--after), alternated.

Usage: python scripts/consistency_cost.py --before ../main [--after .] [--repeats 5]
       [--scenario ema-sine-1hz --scenario stick-strong-long] [--out runs/consistency-cost]

Prints per scenario the median wall time of each tree, the median of the per-repeat ratios
after / before (each repeat runs both, in alternating order, so the ratio holds on a shared
machine) and the ratio of the fastest runs (the least disturbed by other load). Without
--before both sides are this checkout (a smoke run: ratio about 1).
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from twin.analysis.studies import tree_wall_times

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", default=str(ROOT), help="checkout without the residuals")
    ap.add_argument("--after", default=str(ROOT), help="checkout with them (default: this one)")
    ap.add_argument("--scenario", action="append", help="scenario (repeatable)")
    ap.add_argument("--set", action="append", default=[], help="KEY=VALUE for every run")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default="runs/consistency-cost")
    a = ap.parse_args()
    for name in a.scenario or ["ema-sine-1hz", "stick-strong-long"]:
        w = tree_wall_times({"before": a.before, "after": a.after}, name, a.set, a.repeats,
                            Path(a.out) / name)  # fmt: skip
        ratios = [x / y for x, y in zip(w["after"], w["before"], strict=True)]
        print(f"{name:<22} before {statistics.median(w['before']):.3f} s  after "
              f"{statistics.median(w['after']):.3f} s  ratio after/before "
              f"{statistics.median(ratios):.3f}, fastest {min(w['after']) / min(w['before']):.3f} "
              f"(per repeat: {', '.join(f'{r:.3f}' for r in ratios)})")  # fmt: skip


if __name__ == "__main__":
    main()
