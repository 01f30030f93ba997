"""Benchmark: the twin's cost per physics step against bare mj_step, its real-time factors, and
a change measured against a reference checkout, interleaved so that a noisy machine still gives
ratios that mean something.

Usage: python scripts/bench.py [CASE ...] [--seconds S] [--repeats N] [--compare REF]
       [--ways bare,kernel,...] [--json FILE]

A CASE is a scenario name with optional overrides, ``NAME[:KEY=VALUE...]``; without cases the
issue table's: ema-locked-step (10 kHz logging), the same at 1 kHz, mission-roll-pitch. Each
repetition measures every case in every way (bare mj_step, the compiled loop, the loop with its
logging, the whole run, the whole run serial) in turn, and with ``--compare REF`` each
measurement is repeated in a process running the checkout REF right after; the table gives
medians [min-max] over the repetitions of each time and of each ratio (twin.analysis.bench).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict
from pathlib import Path

from twin.analysis.bench import WAYS, format_table, parse_case, run_benchmark

DEFAULT_CASES = ("ema-locked-step", "ema-locked-step:run.log_rate_hz=1000.0", "mission-roll-pitch")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cases", nargs="*", default=list(DEFAULT_CASES))
    ap.add_argument("--seconds", type=float, default=2.0, help="simulated time per measurement")
    ap.add_argument("--repeats", type=int, default=5, help="repetitions (interleaved)")
    ap.add_argument(
        "--compare",
        type=Path,
        default=None,
        metavar="REF",
        help="a second checkout (folder holding twin/), measured alternately",
    )
    ap.add_argument("--ways", default=",".join(WAYS), help=f"subset of {','.join(WAYS)}")
    ap.add_argument("--json", type=Path, default=None, help="write every measurement here")
    ap.add_argument("--quiet", action="store_true", help="no progress lines")
    args = ap.parse_args()
    ways = tuple(w for w in args.ways.split(",") if w)
    bad = [w for w in ways if w not in WAYS]
    if bad or args.repeats < 1 or args.seconds <= 0:
        print(f"bench: --ways {bad} not in {WAYS}, or --repeats < 1, or --seconds <= 0")
        return 2
    try:
        cases = [parse_case(c) for c in args.cases]
    except ValueError as e:
        print(f"bench: {e}")
        return 2

    def progress(rep, case, way, tree, r):
        if not args.quiet:
            what = f"{r['us']:.2f} us/step" if "us" in r else f"n/a ({r['na']})"
            print(f"  rep {rep + 1}/{args.repeats} {tree:3s} {case.label} {way}: {what}",
                  file=sys.stderr, flush=True)  # fmt: skip

    m = run_benchmark(cases, args.seconds, args.repeats, ways, args.compare, progress)
    print(format_table(m))
    if args.json is not None:
        doc = asdict(m)
        doc["cases"] = [c.label for c in m.cases]
        args.json.write_text(json.dumps(doc, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
