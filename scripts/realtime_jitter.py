"""Real-time mode on this machine: frame jitter (p50, p99, max) and deadline misses of a paced
run, idle and with a second CPU-bound process running.

    python scripts/realtime_jitter.py [--seconds 60] [--frame-s 1e-3] [--priority 0]
                                      [--scenario ema-locked-step] [--out DIR]

Runs the scenario paced to the wall clock (``realtime.pace``, frames of ``--frame-s``) for
``--seconds`` twice, on its own and next to a Python busy loop, and prints one line each. The
numbers depend on the machine and on what else runs on it. ``--priority N`` schedules the run
SCHED_FIFO at priority N (Linux, needs CAP_SYS_NICE). The pacing is :mod:`twin.cosim.pacer`.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import tempfile
from pathlib import Path

from twin.config import load_scenario
from twin.core.errors import TwinError
from twin.cosim import create_experiment
from twin.cosim.demo import cpu_hog


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--frame-s", type=float, default=1e-3)
    ap.add_argument("--priority", type=int, default=0)
    ap.add_argument("--scenario", default="ema-locked-step")
    ap.add_argument("--out", help="results folder (default: a temporary one)")
    args = ap.parse_args()
    out = Path(args.out or tempfile.mkdtemp(prefix="twin-jitter-"))
    over = {"run.duration_s": args.seconds, "run.log_rate_hz": 1000.0, "realtime.pace": True,
            "realtime.frame_s": args.frame_s, "realtime.priority": args.priority}  # fmt: skip
    try:
        load = os.getloadavg()[0]
        print(f"{args.scenario}, {args.seconds:g} s paced at {args.frame_s * 1e3:g} ms frames, "
              f"{os.cpu_count()} cores, load average {load:.2f} at the start")  # fmt: skip
        for label, ctx in (("idle", contextlib.nullcontext), ("with a CPU-bound process", cpu_hog)):
            with ctx():
                exp = create_experiment(load_scenario(args.scenario, over))
                s = exp.run(out / label.split()[0]).summary
            rt = s["realtime"]
            j, c = rt["jitter_s"], rt["compute_s"]
            print(f"{label:<26} jitter p50 {j['p50'] * 1e6:7.1f} us  p99 {j['p99'] * 1e6:8.1f} us  "
                  f"max {j['max'] * 1e6:8.1f} us  deadline misses {rt['deadline_misses']:5d} of "
                  f"{rt['frames']}  (frame work p50 {c['p50'] * 1e6:.0f} us, p99 "
                  f"{c['p99'] * 1e6:.0f} us)")  # fmt: skip
        return 0
    except TwinError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
