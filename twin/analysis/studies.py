"""Ready-made studies that run several scenarios and tabulate them (used by scripts and tests)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["DUT_STEP_CASES", "dut_step_table", "format_table"]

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
