"""Ready-made studies that run several scenarios and tabulate them (used by scripts and tests)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = [
    "DUT_STEP_CASES",
    "dut_step_table",
    "format_table",
    "results_write_cost",
    "tree_wall_times",
]

#: [AL] 5.2 Figures 12b and 14: the DUT-step comparison, each with and without feed-forward.
DUT_STEP_CASES: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("SHA, 2e6 N/m", "sha-dut-step", {}),
    ("EMA basic volume, 1e5 N/m", "ema-dut-step", {}),
    ("EMA 2.5 L/chamber, 1e5 N/m", "ema-dut-step-volumes", {}),
    ("EMA 2.5 L/chamber, 5e5 N/m", "ema-dut-step-volumes",
     {"reference.force_per_dut_position_n_m": 5.0e5}),
)  # fmt: skip


def dut_step_table(out_dir: str | Path) -> list[dict[str, Any]]:
    """Run every DUT-step case with and without feed-forward; one row per run."""
    from twin.api import run as run_scenario

    rows = []
    for label, name, over in DUT_STEP_CASES:
        for ff in (False, True):
            gain = int(over.get("reference.force_per_dut_position_n_m", 0))
            tag = f"{name}{'-ff' if ff else ''}-{gain}"
            run = run_scenario(name, {**over, "feedforward.enabled": ff}, Path(out_dir) / tag)
            m = run.summary["metrics"]
            rows.append({
                "case": label, "feedforward": ff, "status": run.summary["status"],
                "force_ref_peak_n": m.get("force_ref_peak_n", float("nan")),
                "force_error_peak_n": m.get("force_error_peak_n", float("nan")),
                "force_error_rms_n": m.get("force_error_rms_n", float("nan")),
                "peak_dut_load_pct_stall": m.get("peak_dut_load_pct_stall", float("nan")),
                "dut_t63_s": m.get("dut_t63_s", float("nan")),
                "real_time_factor": run.summary["real_time_factor"],
                "dir": str(run.out_dir),
            })  # fmt: skip
    return rows


def format_table(rows: list[dict[str, Any]]) -> str:
    """Markdown table of :func:`dut_step_table` rows."""
    head = (
        "| case | feed-forward | ref peak [kN] | error peak [kN] | error RMS [kN] | "
        "peak/ref | peak DUT load [% stall] | DUT t63 [ms] | RTF |\n"
        "|---|---|---|---|---|---|---|---|---|\n"
    )
    lines = []
    for r in rows:
        lines.append(
            f"| {r['case']} | {'on' if r['feedforward'] else 'off'} | "
            f"{r['force_ref_peak_n'] / 1e3:.2f} | {r['force_error_peak_n'] / 1e3:.2f} | "
            f"{r['force_error_rms_n'] / 1e3:.3f} | "
            f"{r['force_error_peak_n'] / r['force_ref_peak_n']:.2f} | "
            f"{r['peak_dut_load_pct_stall']:.1f} | {r['dut_t63_s'] * 1e3:.1f} | "
            f"{r['real_time_factor']:.1f} |"
        )
    return head + "\n".join(lines)


#: (label, compression, dimension scales) of :func:`results_write_cost`
WRITE_VARIANTS = (
    ("plain (format 1.0 layout)", "none", False),
    ("dimension scales", "none", True),
    ("dimension scales + gzip", "gzip", True),
)


def results_write_cost(run_dir: str | Path, out_dir: str | Path, repeats: int = 5,
                       chunk_rows: int = 2000) -> list[dict[str, Any]]:  # fmt: skip
    """What ``results.h5``'s layout costs: the rows of a finished run written again by
    :class:`~twin.io.results.ResultsWriter` in chunks of ``chunk_rows`` (as the engine streams
    them), once per variant of :data:`WRITE_VARIANTS` per repeat, the variants alternated
    within each repeat (a shared machine's load hits them alike). Per variant: the median and
    minimum write time [s], the file size [bytes] and both as ratios to the first variant."""
    import time

    import h5py
    import numpy as np

    from twin.io.results import ResultsWriter, load_results

    res = load_results(run_dir)
    keys = list(res.channels)
    with h5py.File(Path(run_dir) / "results.h5", "r") as f:
        cols = [("", "time", "s", "simulation time")] + [
            (k.split(".", 1)[0], k.split(".", 1)[1], res.units[k], res.descriptions[k])
            for k in keys
        ]
        attrs = {k: v for k, v in f.attrs.items() if k not in ("status", "trips")}
    data = np.column_stack([res.time, *(res.channels[k] for k in keys)])
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    times: dict[str, list[float]] = {v[0]: [] for v in WRITE_VARIANTS}
    sizes: dict[str, int] = {}
    for rep in range(repeats):
        order = WRITE_VARIANTS if rep % 2 == 0 else WRITE_VARIANTS[::-1]
        for label, comp, scales in order:
            path = out / f"write-{comp}-{int(scales)}.h5"
            t0 = time.perf_counter()
            with ResultsWriter(path, cols, attrs, compression=comp,
                               dimension_scales=scales) as w:  # fmt: skip
                for i in range(0, len(data), chunk_rows):
                    w.append(data[i : i + chunk_rows])
            times[label].append(time.perf_counter() - t0)
            sizes[label] = path.stat().st_size
            path.unlink()
    base_t = float(np.median(times[WRITE_VARIANTS[0][0]]))
    base_b = sizes[WRITE_VARIANTS[0][0]]
    return [{
        "variant": label, "rows": len(data), "columns": len(cols),
        "write_median_s": float(np.median(times[label])), "write_min_s": float(min(times[label])),
        "size_bytes": sizes[label],
        "time_ratio": float(np.median(times[label])) / base_t, "size_ratio": sizes[label] / base_b,
    } for label, _, _ in WRITE_VARIANTS]  # fmt: skip


def tree_wall_times(trees: dict[str, str | Path], scenario: str, overrides: list[str],
                    repeats: int, out_dir: str | Path) -> dict[str, list[float]]:  # fmt: skip
    """The stepping wall time [s] (``summary.json``'s ``wall_time_s``: the chunks of the
    compiled loop and the logging, after the loop is loaded) of ``scenario`` run with each
    source tree of ``trees`` (label -> a checkout of the twin, put first on ``PYTHONPATH``),
    the trees alternated within each repeat and their order reversed every other repeat, so
    that the ratios hold on a shared machine. Each tree's compiled loop is loaded (or compiled)
    by a run before the timed ones."""
    import json
    import os
    import subprocess
    import sys

    out = Path(out_dir)
    walls: dict[str, list[float]] = {k: [] for k in trees}
    labels = list(trees)
    sets = [a for o in overrides for a in ("--set", o)]

    def one(label: str, tag: str) -> float:
        d = out / f"{label}-{tag}"
        env = dict(os.environ, PYTHONPATH=str(Path(trees[label]).resolve()))
        argv = [sys.executable, "-m", "twin", "-q", "run", scenario, "--out", str(d),
                "--overwrite", *sets]  # fmt: skip
        subprocess.run(argv, env=env, check=True, capture_output=True)
        return float(json.loads((d / "summary.json").read_text())["wall_time_s"])

    for label in labels:
        one(label, "warm")
    for rep in range(repeats):
        for label in labels if rep % 2 == 0 else labels[::-1]:
            walls[label].append(one(label, str(rep)))
    return walls
