"""``twin campaign report DIR``: the metrics table, sensitivity plots and the worst cases."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy.stats import spearmanr

from twin.campaign.table import (
    TABLE,
    build_table,
    is_failed,
    is_number,
    read_manifest,
    write_table,
)

__all__ = ["CampaignReport", "quantity_label", "rank_correlation", "report_campaign"]

FULL_TABLE_MAX_ROWS = 40  # above this the printed report summarises; the CSV has every row


@dataclass
class CampaignReport:
    """What :func:`report_campaign` wrote: the text (also in ``report/report.txt``), the
    table and the sensitivity plots (one PNG per metric)."""

    text: str
    table_path: Path
    report_path: Path
    plots: list[Path] = field(default_factory=list)
    rows: list[dict[str, Any]] = field(default_factory=list)


def rank_correlation(x: np.ndarray, y: np.ndarray) -> float:
    """Spearman rank correlation of two samples (:func:`scipy.stats.spearmanr`: ties get their
    mean rank); NaN when either is constant or there are fewer than three points."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.size < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return float("nan")
    return float(spearmanr(x, y).statistic)


#: unit suffixes of the twin's names (SI unit in every name) -> unit text, longest first
_SUFFIXES = (
    ("_n_m_s_rad", "N m s/rad"), ("_m3_s_pa", "m^3/(s Pa)"), ("_n_m_rad", "N m/rad"),
    ("_kg_m2", "kg m^2"), ("_n_m", "N m"), ("_n_s_m", "N s/m"), ("_m3_s", "m^3/s"),
    ("_m_s", "m/s"), ("_rad_s", "rad/s"), ("_n_m2", "N/m^2"), ("_m3", "m^3"), ("_m2", "m^2"),
    ("_pct_stall", "% of stall"), ("_pct", "%"), ("_deg", "deg"), ("_rad", "rad"),
    ("_hz", "Hz"), ("_pa", "Pa"), ("_kg", "kg"), ("_n", "N"), ("_m", "m"), ("_s", "s"),
    ("_a", "A"), ("_v", "V"), ("_1_n", "1/N"),
)  # fmt: skip


def quantity_label(key: str, unit: str | None = None) -> str:
    """An axis label of a dotted key: the quantity in words and its unit,
    ``hydraulics.oil.bulk_modulus_pa`` -> ``oil bulk modulus [Pa]``,
    ``metrics.steps.0.rise_time_s`` -> ``step 1 rise time [s]``,
    ``stations.ohl.hydraulics.cylinder.extra_volume_a_m3`` -> ``ohl cylinder extra volume a
    [m^3]``. ``unit`` (a campaign key's SI unit) wins over the one read from the name."""
    parts = key.split(".")
    name = parts[-1]
    found = ""
    for suf, text in sorted(_SUFFIXES, key=lambda x: -len(x[0])):
        if name.endswith(suf) and len(name) > len(suf):
            name, found = name[: -len(suf)], text
            break
    unit = found if unit is None else unit
    context = []
    if parts[0] == "stations" and len(parts) > 2:
        context.append(parts[1])
        parts = parts[2:]
    for p in parts[:-1]:
        if p.isdigit():
            context[-1:] = [f"{context[-1].rstrip('s') if context else 'item'} {int(p) + 1}"]
        elif p not in ("metrics", "hydraulics", "controller", "scenario_parameters"):
            context.append(p)
    if context and context[0] == "stations" and len(context) > 1:
        context = context[1:]
    words = " ".join([*context[-2:], name.replace("_", " ")])
    return words + (f" [{unit}]" if unit not in ("", None) else "")


def _labels(keys: list[str]) -> dict[str, str]:
    """Short column labels: the last part of a dotted key, more parts where two would clash."""
    out = {}
    for k in keys:
        parts = k.split(".")
        # a bare name ("mach", "ohl") says little alone: then one more part
        first = 1 if "_" in parts[-1] or len(parts) == 1 else 2
        for n in range(first, len(parts) + 1):
            lab = ".".join(parts[-n:])
            if sum(1 for j in keys if j.split(".")[-n:] == parts[-n:]) == 1:
                break
        out[k] = lab
    return out


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _unit(units: dict[str, str], key: str) -> str:
    u = units.get(key, "")
    return f" [{u}]" if u not in ("", "1") else ""


def _numbers(rows: list[dict[str, Any]], key: str) -> np.ndarray:
    return np.array([r[key] for r in rows if is_number(r[key])], dtype=float)


def _table(rows: list[dict[str, Any]], cols: list[str], labels: dict[str, str]) -> list[str]:
    heads = ["case", "status", *[labels[c] for c in cols]]
    cells = [[r["case_id"][:4], r["status"], *[_fmt(r[c]) for c in cols]] for r in rows]
    widths = [max(len(h), *(len(c[i]) for c in cells)) for i, h in enumerate(heads)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(heads, widths, strict=True))]
    lines += ["  ".join(c.rjust(w) for c, w in zip(cell, widths, strict=True)) for cell in cells]
    return lines


def _plot(
    metric: str,
    grid: dict[str, Any],
    rows: list[dict[str, Any]],
    swept: list[str],
    units: dict[str, str],
    path: Path,
    title: str,
    footer: str = "",
) -> Path:
    ok = [r for r in rows if r["status"] == "completed" and is_number(r[metric])]
    bad = [r for r in rows if is_failed(r["status"])]
    n = len(swept)
    ncol = min(n, 3)
    nrow = -(-n // ncol)
    fig, axes = plt.subplots(
        nrow, ncol, figsize=(4.2 * ncol, 3.4 * nrow), squeeze=False, constrained_layout=True
    )
    for ax, key in zip(axes.flat, swept, strict=False):
        xs = [(r[key], r[metric]) for r in ok if is_number(r[key])]
        x = np.array([a for a, _ in xs], dtype=float)
        y = np.array([b for _, b in xs], dtype=float)
        ax.plot(x, y, "o", ms=4, alpha=0.7, label="completed")
        levels = np.unique(x) if key in grid else np.zeros(0)
        if levels.size > 1:
            means = [y[x == lv].mean() for lv in levels]
            ax.plot(levels, means, "k-", lw=1, label="mean per level")
        xb = [r[key] for r in bad if is_number(r[key])]
        if xb:
            ax.plot(
                xb, [0.03] * len(xb), "rx", ms=7, transform=ax.get_xaxis_transform(), label="failed"
            )
        ax.set_xlabel(quantity_label(key, units.get(key)), fontsize=8)
        ax.set_ylabel(quantity_label(metric), fontsize=8)
        ax.set_title(f"rank correlation {rank_correlation(x, y):+.2f}", fontsize=9)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
        if xb or levels.size > 1:
            ax.legend(fontsize=7, loc="best")
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    fig.suptitle(title, fontsize=10)
    if footer:
        fig.text(0.005, 0.003, footer, fontsize=6.5, color="0.35", ha="left", va="bottom")
        fig.get_layout_engine().set(rect=(0, 0.04, 1, 0.96))
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _footer(man: dict[str, Any]) -> str:
    """Campaign, base scenario, date of the report and the twin's version (and commit)."""
    import datetime as dt

    from twin.io.provenance import versions

    v = versions()
    commit = v.get("git_commit", "")
    short = commit[:12] + ("-dirty" if commit.endswith("-dirty") else "")
    return "   |   ".join([
        f"campaign {man['name']} on scenario {man['scenario']}",
        dt.datetime.now(dt.UTC).strftime("report %Y-%m-%d %H:%M UTC"),
        f"twin {v['twin']}" + (f" (commit {short})" if commit else ""),
    ])  # fmt: skip


def report_campaign(out_dir: str | Path, *, top: int = 5) -> CampaignReport:
    """Rebuild the table of a campaign directory and write its report.

    Writes ``campaign.csv``, ``report/report.txt`` and ``report/sensitivity-<metric>.png``
    (the metric against each swept parameter, failed cases marked along the bottom, the rank
    correlation in each panel's title). The worst cases are the failed ones, then the ``top``
    cases of each metric (largest first, smallest first for ``smaller_is_worse`` metrics).
    """
    out = Path(out_dir)
    man = read_manifest(out)
    rows = build_table(man, out)
    table_path = write_table(rows, out / TABLE)
    rdir = out / "report"
    rdir.mkdir(exist_ok=True)
    swept, params, metrics = man["swept"], man["parameters"], man["metrics"]
    units = man.get("units", {})
    smaller = set(man.get("smaller_is_worse", []))
    statuses = ["completed", "diverged", "error", "pending"]
    statuses += sorted({r["status"] for r in rows} - set(statuses))  # e.g. a run's own ending
    counts = {s: sum(r["status"] == s for r in rows) for s in statuses}
    ok = [r for r in rows if r["status"] == "completed"]
    lines = [
        f"campaign {man['name']}: {man.get('description', '')}".rstrip(": "),
        f"base scenario {man['scenario']}, seed {man['seed']}, "
        f"{man.get('sampling', 'random')} sampling; {len(rows)} cases: "
        + ", ".join(f"{n} {s}" for s, n in counts.items()),
        "",
        "swept parameters:",
    ]
    for key in swept:
        if key in man["grid"]:
            vals = ", ".join(_fmt(v) for v in man["grid"][key])
            what = f"grid [{vals}]{_unit(units, key)}"
        else:
            what = man["montecarlo"][key]
        src = man.get("sources", {}).get(key)
        what += f" ({src})" if src else ""
        lines.append(f"  {key}: {what}")
    for dst, src in man.get("links", {}).items():
        lines.append(f"  {dst}: = {src}")
    lines += ["", f"metrics over the {len(ok)} completed cases:"]
    lab = _labels(metrics)
    w = max(len("metric"), *(len(m) for m in metrics))
    lines.append(f"  {'metric':<{w}} {'min':>10} {'median':>10} {'p95':>10} {'max':>10}")
    for m in metrics:
        v = _numbers(ok, m)
        if v.size:
            q = np.percentile(v, [0, 50, 95, 100])
            lines.append(f"  {m:<{w}} " + " ".join(f"{x:10.4g}" for x in q))
        else:
            lines.append(f"  {m:<{w}} {'(no numeric value in any completed case)':>43}")
    if len(ok) >= 3 and swept:
        plab = _labels(swept)
        lines += ["", "sensitivity: rank correlation of each metric with each swept parameter"]
        pw = [max(8, len(plab[k])) for k in swept]
        heads = [f"{plab[k]:>{n}}" for k, n in zip(swept, pw, strict=True)]
        lines.append(f"  {'':<{w}} " + " ".join(heads))
        for m in metrics:
            cors = []
            for k in swept:
                pairs = [(r[k], r[m]) for r in ok if is_number(r[k]) and is_number(r[m])]
                c = rank_correlation(*np.array(pairs).T) if len(pairs) >= 3 else float("nan")
                cors.append(c)
            vals = [
                f"{c:>+{n}.2f}" if np.isfinite(c) else f"{'-':>{n}}"
                for c, n in zip(cors, pw, strict=True)
            ]
            lines.append(f"  {m:<{w}} " + " ".join(vals))
    cols = [*params, *metrics]
    labels = _labels(cols)
    if len(rows) <= FULL_TABLE_MAX_ROWS:
        lines += ["", "cases:"] + ["  " + s for s in _table(rows, cols, labels)]
    lines += ["", "worst cases:"]
    failed = [r for r in rows if is_failed(r["status"])]
    for r in failed[:20]:
        lines.append(f"  {r['case_id']} {r['status']}: {r['error']}")
    if len(failed) > 20:
        lines.append(f"  ... and {len(failed) - 20} more failed cases (see {TABLE})")
    for m in metrics:
        ranked = sorted(
            (r for r in ok if is_number(r[m])), key=lambda r: r[m], reverse=m not in smaller
        )[:top]
        if not ranked:
            continue
        order = "smallest" if m in smaller else "largest"
        lines.append(f"  by {lab[m]} ({order} first):")
        lines += ["    " + s for s in _table(ranked, [*params, m], labels)]
    lines += ["", f"table      {table_path}"]
    plots = []
    if swept:
        for m in metrics:
            if _numbers(ok, m).size:
                name = re.sub(r"[^A-Za-z0-9_.-]+", "_", m)
                title = f"{man['name']}: {m} against the swept parameters"
                plots.append(
                    _plot(m, man["grid"], rows, swept, units, rdir / f"sensitivity-{name}.png",
                          title, _footer(man))
                )  # fmt: skip
    for p in plots:
        lines.append(f"plot       {p}")
    text = "\n".join(lines)
    rpath = rdir / "report.txt"
    rpath.write_text(text + "\n")
    lines.append(f"report     {rpath}")
    return CampaignReport(
        text="\n".join(lines), table_path=table_path, report_path=rpath, plots=plots, rows=rows
    )
