"""What results.h5's layout costs on a mission (issue 16): the time dimension scale and gzip
compression, as write time and file size, and the whole run's wall time with and without gzip.

Usage: python scripts/results_cost.py [--duration-s 10] [--repeats 5] [--out runs/results-cost]

The rows of one mission run are written again with each layout, the layouts alternated within
each repeat (ratios hold on a shared machine); then the mission runs twice with
run.compression = "none" and twice with "gzip", alternated.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import twin
from twin.analysis.studies import results_write_cost


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration-s", type=float, default=10.0, help="simulated time [s]")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default="runs/results-cost")
    a = ap.parse_args()
    out = Path(a.out)
    walls: dict[str, list[float]] = {"none": [], "gzip": []}
    sizes: dict[str, int] = {}
    for rep in range(2):
        for comp in ("none", "gzip") if rep == 0 else ("gzip", "none"):
            r = twin.run(
                "mission-roll-pitch",
                {"run.duration_s": a.duration_s, "run.compression": comp},
                out / f"run-{comp}",
                overwrite=True,
            )
            walls[comp].append(r.summary["wall_time_s"])
            sizes[comp] = (r.out_dir / "results.h5").stat().st_size
    rows = results_write_cost(out / "run-none", out / "write", repeats=a.repeats)
    print(f"mission-roll-pitch, {a.duration_s:g} s simulated: {rows[0]['rows']} rows x "
          f"{rows[0]['columns']} columns (float64)")  # fmt: skip
    print(f"\n{'layout':<28} {'write [s]':>10} {'min [s]':>9} {'ratio':>6} {'size [MB]':>10} "
          f"{'ratio':>6}")  # fmt: skip
    for r in rows:
        print(
            f"{r['variant']:<28} {r['write_median_s']:10.3f} {r['write_min_s']:9.3f} "
            f"{r['time_ratio']:6.2f} {r['size_bytes'] / 1e6:10.2f} {r['size_ratio']:6.2f}"
        )
    print(f"\n{'whole run':<28} {'wall [s] (2 runs)':>20} {'results.h5 [MB]':>16}")
    for comp, w in walls.items():
        print(f"run.compression = {comp!r:<10} {w[0]:9.2f} {w[1]:9.2f} "
              f"{sizes[comp] / 1e6:16.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
