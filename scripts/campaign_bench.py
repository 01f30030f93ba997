"""Benchmark: wall time of one campaign on 1 and on 2 local Dask workers, and the speed-up.

Usage: python scripts/campaign_bench.py [--cases N] [--duration-s S] [--workers 1 2 ...]

Runs the same campaign (N cases of the locked EMA step, S seconds of simulated time each, a
grid over the oil's bulk modulus) once per worker count, each time into a fresh directory with
a fresh local cluster, and prints for each: the cluster start, the time for the cases (from
the first submission to the last result; it includes each new worker loading the compiled
kernel from numba's cache), the whole call, cases per minute, and the speed-up of the cases
and of the whole call over the first worker count. It also checks that every run gave the same
metrics, bit for bit.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
from pathlib import Path

from twin.campaign import load_campaign, read_table, run_campaign

CAMPAIGN = """
[campaign]
name = "bench"
scenario = "ema-locked-step"
metrics = ["metrics.rms_force_error_n", "metrics.steps.0.rise_time_s"]

[set]
"run.duration_s" = {duration}

[grid]
"hydraulics.oil.bulk_modulus_pa" = [{values}]
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=40)
    ap.add_argument("--duration-s", type=float, default=2.0, help="simulated time per case")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="twin-campaign-bench-") as tmp:
        tmp = Path(tmp)
        values = ", ".join(
            repr(1.2e9 + 4e8 * i / max(1, args.cases - 1)) for i in range(args.cases)
        )
        f = tmp / "bench.toml"
        f.write_text(CAMPAIGN.format(duration=args.duration_s, values=values))
        camp = load_campaign(f)
        print(
            f"{len(camp.cases)} cases of ema-locked-step, {args.duration_s:g} s simulated each; "
            f"{os.cpu_count()} cores"
        )
        print(
            f"{'workers':>7} {'start [s]':>10} {'cases [s]':>10} {'total [s]':>10} "
            f"{'cases/min':>10} {'case median [s]':>16} {'speed-up':>9} {'(total)':>8}"
        )
        first = None
        tables = []
        for n in args.workers:
            r = run_campaign(camp, tmp / f"w{n}", workers=n)
            assert len(r.executed) == len(camp.cases) and not r.failed, r.failed
            rows = read_table(r.table_path)
            tables.append([[row[m] for m in camp.metrics] for row in rows])
            med = statistics.median(row["wall_time_s"] for row in rows)
            if first is None:
                first = r
            print(
                f"{r.workers:7d} {r.startup_s:10.2f} {r.cases_s:10.2f} {r.wall_s:10.2f} "
                f"{r.cases_per_minute:10.0f} {med:16.3f} {first.cases_s / r.cases_s:9.2f} "
                f"{first.wall_s / r.wall_s:8.2f}"
            )
        same = all(t == tables[0] for t in tables)
        print(f"metrics identical across the runs: {'yes' if same else 'NO'}")
        if not same:
            raise SystemExit(1)


if __name__ == "__main__":
    main()
