"""The ``twin`` command line: list and run scenarios, plot results.

Errors a user can cause (bad scenario, bad override) print one line and exit with status 2;
a run that diverges prints what went unstable and when, keeps its results and exits with 3.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from twin.core.errors import TwinError

__all__ = ["main"]


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def format_summary(summary: dict) -> str:
    """Human-readable summary table of a run."""
    lines = [
        f"scenario   {summary['scenario']}: {summary.get('description', '')}",
        f"status     {summary['status']}"
        + (f" ({summary['message']})" if summary["message"] else ""),
        f"simulated  {summary['sim_time_s']:.4g} s in {summary['wall_time_s']:.3g} s wall "
        f"(real-time factor {summary['real_time_factor']:.3g})",
    ]
    met = summary.get("metrics", {})
    steps = met.get("steps")
    if steps:
        lines.append("")
        lines.append(
            f"{'step at':>9} {'from':>9} {'to':>9} {'rise':>8} {'t63':>8} {'oversh.':>8} "
            f"{'ss err':>8} {'P-loop':>8}"
        )
        lines.append(
            f"{'[s]':>9} {'[N]':>9} {'[N]':>9} {'[ms]':>8} {'[ms]':>8} {'[%]':>8} "
            f"{'[N]':>8} {'pred [N]':>8}"
        )
        for s in steps:
            lines.append(
                f"{s['t_start_s']:9.4f} {s['from_n']:9.1f} {s['target_n']:9.1f} "
                f"{s['rise_time_s'] * 1e3:8.3f} {s['t63_s'] * 1e3:8.3f} {s['overshoot_pct']:8.2f} "
                f"{s['steady_state_error_n']:8.2f} {s['predicted_steady_state_error_n']:8.2f}"
            )
    if "stations" in met:
        lines.append("")
        lines.append(f"{'station':<8} {'DUT':<4} {'surface':<9} {'F_ref pk':>9} {'err RMS':>8} "
                     f"{'err pk':>8} {'load':>7} {'pos RMS':>8} {'pos pk':>8}")  # fmt: skip
        lines.append(f"{'':<8} {'':<4} {'':<9} {'[kN]':>9} {'[kN]':>8} {'[kN]':>8} "
                     f"{'[%stall]':>7} {'[mm]':>8} {'[mm]':>8}")  # fmt: skip
        for name, s in met["stations"].items():
            lines.append(
                f"{name:<8} {s['actuator']:<4} {s['surface']:<9} "
                f"{s['force_ref_peak_n'] / 1e3:9.2f} "
                f"{s['force_error_rms_n'] / 1e3:8.3f} {s['force_error_peak_n'] / 1e3:8.3f} "
                f"{s['peak_dut_load_pct_stall']:7.1f} {s['position_error_rms_m'] * 1e3:8.3f} "
                f"{s['position_error_peak_m'] * 1e3:8.3f}"
            )
        f = met["flight"]
        lines.append(
            f"\nflight: trim Mach {f['trim_mach']:.3f} at {f['trim_altitude_m']:.0f} m; roll "
            f"{f['roll_angle_range_deg'][0]:.1f}..{f['roll_angle_range_deg'][1]:.1f} deg, pitch "
            f"{f['pitch_angle_range_deg'][0]:.1f}..{f['pitch_angle_range_deg'][1]:.1f} deg over "
            f"{f['flight_time_s']:.1f} s"
        )
        clipped = {st: n for st, n in met.get("clipped_command_frames", {}).items() if n}
        lines.append(
            "surface commands clipped at flight.deflection_limit_rad: "
            + (", ".join(f"{st} {n} frames" for st, n in clipped.items()) if clipped else "none")
        )
    for k, v in met.items():
        if k not in ("steps", "stations", "flight", "clipped_command_frames"):
            lines.append(f"{k:<22} {_fmt(v)}")
    safety = summary.get("safety")
    if safety:
        peaks = ", ".join(f"{st} {f / 1e3:.3g} kN" for st, f in safety["peak_dut_force_n"].items())
        lim = safety["dut_force_limit_n"]
        flag = "EXCEEDED" if safety["limit_exceeded"] else "below"
        lines.append(f"\npeak DUT force: {peaks} ({flag} the {lim / 1e3:.3g} kN limit)")
    ls = summary.get("loader_safety")
    if ls:
        lines.append(
            f"\npeak stick angle: {ls['peak_stick_angle_rad']:.3g} rad (stops at "
            f"+-{ls['stick_stop_rad']:.3g} rad)"
        )
    for e in summary.get("trips", []):
        if e["event"] == "trip":
            sensor = f" ({e['sensor']})" if e["sensor"] else ""
            value = (
                "" if e["cause"] == "estop"
                else f", value {_fmt(e['value'])} vs limit {_fmt(e['limit'])}"
            )  # fmt: skip
            at = (
                f"pilot force {e['pilot_force_n']:.3g} N, "
                f"stick angle {e['stick_angle_rad']:.3g} rad"
                if "pilot_force_n" in e
                else f"DUT force {e['dut_force_n'] / 1e3:.3g} kN"
            )  # fmt: skip
            lines.append(
                f"trip       t = {e['time_s']:.6g} s  {e['station']}: {e['cause']}{sensor}{value}, "
                + at
            )
        elif e["event"] == "reset":
            lines.append(f"reset      t = {e['time_s']:.6g} s  {e['station']}: re-armed")
        else:
            lines.append(f"trip log   {e['cause']}")
    return "\n".join(lines)


def _cmd_list(args: argparse.Namespace) -> int:
    from twin.config import list_scenarios, load_scenario

    for name, path in list_scenarios().items():
        try:
            desc = load_scenario(path).description
        except TwinError as e:
            desc = f"(invalid: {e})"
        print(f"{name:<24} {desc}")
    return 0


def _cmd_show(args: argparse.Namespace) -> int:
    from twin.config import load_scenario
    from twin.config.show import show_scenario

    sc = load_scenario(args.scenario, args.set)
    sys.stdout.write(show_scenario(sc, args.station))
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from twin.config import load_scenario
    from twin.experiments import create_experiment
    from twin.viz.plots import plot_run

    sc = load_scenario(args.scenario, args.set)
    out = Path(args.out) if args.out else Path("runs") / sc.name
    sim = create_experiment(sc)
    view = None
    if args.view:
        from twin.viz.meshcat_view import LiveView

        view = LiveView(sim.model, rate_hz=args.view_rate)
        print(f"live view: {view.web_url}  (loopback only)", flush=True)
    try:
        outcome = sim.run(out, view=view)
    finally:
        if view is not None:
            print(f"live view: {view.updates} updates")
            view.close()
    png = plot_run(out)
    print(format_summary(outcome.summary))
    print(f"\nresults    {out / 'results.h5'}\nsummary    {out / 'summary.json'}\nplot       {png}")
    if outcome.summary["status"] == "diverged":
        print(f"error: {outcome.summary['message']}", file=sys.stderr)
        return 3
    if outcome.summary["status"] == "tripped":
        print(f"tripped: {outcome.summary['message']}", file=sys.stderr)
        return 4
    return 0 if outcome.summary["status"] == "completed" else 130


def _cmd_replay(args: argparse.Namespace) -> int:
    from twin.viz.replay import export_html, render_mp4

    if not args.mp4 and not args.html:
        raise TwinError("replay: give --mp4 FILE and/or --html FILE")
    if args.mp4:
        r = render_mp4(args.dir, args.mp4, width=args.width, height=args.height, fps=args.fps,
                       camera=args.camera, slowdown=args.slowdown)  # fmt: skip
        print(
            f"mp4        {r['path']}: {r['frames']} frames, rendered at {r['render_fps']:.1f} fps"
        )
    if args.html:
        print(f"html       {export_html(args.dir, args.html, fps=args.fps)}")
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from twin.viz.plots import plot_run

    print(plot_run(args.dir, args.out))
    return 0


def _cmd_calibrate(args: argparse.Namespace) -> int:
    import json

    import numpy as np

    from twin.analysis.calibration import CalibrationData
    from twin.analysis.dut_calibration import (
        DEFAULT_SPECS,
        calibrate_dut,
        calibration_toml,
        data_from_results,
    )
    from twin.config import parse_overrides

    src = Path(args.source)
    record = str(src)
    if src.is_dir():
        data = data_from_results(src, args.station)
        from twin.io.results import load_results

        record = f"the run of {load_results(src).attrs.get('scenario', '?')} in {src}"
    elif src.suffix.lower() == ".csv":
        data = CalibrationData.from_csv(src)
    else:
        raise TwinError(f"source {str(src)!r}: must be a results directory or a .csv file")
    start = {k: float(v) for k, v in parse_overrides(args.start).items()}
    res = calibrate_dut(args.model, data, start=start, method=args.method,
                        rng=np.random.default_rng(args.seed), max_evals=args.max_evals)  # fmt: skip
    out = Path(args.out) if args.out else (src if src.is_dir() else src.parent)
    out.mkdir(parents=True, exist_ok=True)
    (out / "calibration.json").write_text(json.dumps(res.to_dict(), indent=2, default=float))
    how = (f"twin calibrate --model {args.model} --method {args.method} --seed {args.seed} on "
           f"{record}")  # fmt: skip
    (out / "calibrated.toml").write_text(calibration_toml(res, args.model, how))
    png = res.plot(out / "calibration.png")
    print(f"calibration of the {args.model.upper()} model by {res.method}: {res.nfev} simulations")
    print(f"{'parameter':<26} {'initial':>12} {'fitted':>12}  unit")
    units = {s.name: s.unit for s in DEFAULT_SPECS[args.model]}
    for k, v in res.params.items():
        print(f"{k:<26} {res.initial_params[k]:12.5g} {v:12.5g}  {units.get(k, '')}")
    print(
        f"RMS position error: initial {res.initial_rms_error_m:.4g} m -> fitted "
        f"{res.rms_error_m:.4g} m (peak residual {np.max(np.abs(res.residual_m)):.4g} m)"
    )
    print(
        f"\nresult     {out / 'calibration.json'}\nscenario   {out / 'calibrated.toml'} "
        f"(the fitted [{'feedforward.' + args.model + '_model'}] keys)\nplot       {png}"
    )
    return 0


def _cmd_analyze_linear(args: argparse.Namespace) -> int:
    from twin.analysis.design import F_HZ, bode_figure, design_gain
    from twin.analysis.linear import (
        loop_margins,
        operating_point,
        plant_response,
        station_mechanics,
    )
    from twin.config import list_scenarios, load_scenario

    name = args.target
    if name not in list_scenarios() and not name.endswith(".toml"):
        # a station part: take the first shipped scenario on it, e.g. ema_station
        match = [n for n, path in list_scenarios().items()
                 if load_scenario(path).station == name]  # fmt: skip
        if not match:
            raise TwinError(f"{name!r} is neither a scenario nor a station with a scenario")
        name = sorted(match)[0]
    sc = load_scenario(name, args.set)
    p = sc.hydraulics
    op = operating_point(p, args.load_pressure, args.speed)
    mech = station_mechanics(sc)
    kp = sc.controller.proportional_gain_1_n
    print(
        f"station {sc.station} (scenario {sc.name}), operating point P_L = "
        f"{args.load_pressure:g} Pa, v = {args.speed:g} m/s"
    )
    print(
        f"  spool {op.spool:.4g}, K_q {op.kq_m3_s:.4g} m^3/s, K_c {op.kc_m3_s_pa:.4g} "
        f"m^3/(s Pa), K_v {op.kv_n:.4g} N, w_s {op.ws_rad_s:.4g} rad/s, V {op.volume_m3:.4g} m^3"
    )
    print(
        f"\n{'model':<8} {'gain [1/N]':>11} {'GM [dB]':>8} {'f_pc [Hz]':>9} {'PM [deg]':>9} "
        f"{'f_gc [Hz]':>9} {'BW [Hz]':>8}"
    )
    curves = []
    for model in ("al", "twin"):
        plant = plant_response(p, F_HZ, model=model, load_pressure_pa=args.load_pressure,
                               piston_speed_m_s=args.speed, mech=mech)  # fmt: skip
        for label, m in (("scenario", loop_margins(kp, F_HZ, plant)),
                         ("design", design_gain(sc, load_pressure_pa=args.load_pressure,
                                                piston_speed_m_s=args.speed, model=model,
                                                phase_margin_deg=args.phase_margin))):  # fmt: skip
            print(
                f"{model + ' ' + label:<8} {m.gain_1_n:11.4g} {m.gain_margin_db:8.2f} "
                f"{m.phase_crossover_hz:9.1f} {m.phase_margin_deg:9.2f} "
                f"{m.gain_crossover_hz:9.1f} {m.bandwidth_hz:8.1f}"
            )
        curves.append((f"{model} model, K_p = {kp:.3g} 1/N", F_HZ, kp * plant))
    out = Path(args.out) if args.out else Path("runs") / f"linear-{sc.name}.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    bode_figure(curves, out, title=f"open loop L = K_p F/u, {sc.station}")
    print(f"\nBode plot  {out}")
    return 0


def _cmd_analyze_sweep(args: argparse.Namespace) -> int:
    import numpy as np

    from twin.analysis.design import F_HZ, bode_figure
    from twin.analysis.linear import disturbance_response, plant_response, station_mechanics
    from twin.analysis.sweep import stepped_sine
    from twin.config import load_scenario, parse_overrides

    over = parse_overrides(args.set)
    sc = load_scenario(args.scenario, over)
    freqs = np.array(args.frequencies or [5, 10, 20, 50, 100, 150, 200, 300], dtype=float)
    r = stepped_sine(args.scenario, freqs, path=args.path, overrides=over)
    mech = station_mechanics(sc)
    kp = sc.controller.proportional_gain_1_n
    if args.path == "command":
        lin = {m: plant_response(sc.hydraulics, F_HZ, model=m, mech=mech) for m in ("al", "twin")}
        at = plant_response(sc.hydraulics, freqs, mech=mech)
        what = "plant F/u [N per unit command]"
    else:
        lin = {m: disturbance_response(sc.hydraulics, F_HZ, kp, model=m, mech=mech)
               for m in ("al", "twin")}  # fmt: skip
        at = disturbance_response(sc.hydraulics, freqs, kp, mech=mech)
        what = "closed-loop disturbance F/v [N s/m]"
    print(f"{args.scenario}: {what}, nonlinear twin (stepped sine) against the twin's linear model")
    print(f"{'f [Hz]':>8} {'|G| [dB]':>9} {'phase':>8} {'d|G| [dB]':>9} {'dphase':>8}")
    for f, g, lv in zip(freqs, r.response, at, strict=True):
        print(
            f"{f:8.1f} {20 * np.log10(abs(g)):9.2f} {np.degrees(np.angle(g)):8.2f} "
            f"{20 * np.log10(abs(g) / abs(lv)):9.2f} {np.degrees(np.angle(g / lv)):8.2f}"
        )
    out = Path(args.out) if args.out else Path("runs") / f"sweep-{sc.name}-{args.path}.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    bode_figure([(f"linear, {m} model", F_HZ, v) for m, v in lin.items()], out,
                title=f"{sc.name}: {what}",
                points=[("nonlinear twin (stepped sine)", freqs, r.response)])  # fmt: skip
    print(f"\nBode plot  {out}")
    return 0


def _cmd_campaign_run(args: argparse.Namespace) -> int:
    from twin.campaign import load_campaign, run_campaign

    camp = load_campaign(args.file)
    out = Path(args.out) if args.out else Path("runs") / f"campaign-{camp.name}"
    n_failed = sum(bool(c.error) for c in camp.cases)
    print(f"campaign   {camp.name}: {len(camp.cases)} cases of {camp.scenario} over "
          f"{', '.join(camp.swept)}" + (f" ({n_failed} rejected by the scenario)" if n_failed
                                          else ""))  # fmt: skip
    if args.dry_run:
        for c in camp.cases:
            vals = ", ".join(f"{k}={v!r}" for k, v in c.params.items())
            print(f"{c.case_id}  {vals}" + (f"  [error: {c.error}]" if c.error else ""))
        return 0
    r = run_campaign(camp, out, workers=args.workers, scheduler=args.scheduler,
                     retry_failed=args.retry_failed, progress=sys.stderr)  # fmt: skip
    print(
        f"ran        {len(r.executed)} cases ({len(r.failed)} failed) on {r.workers} workers; "
        f"skipped {len(r.skipped_completed)} completed and {len(r.skipped_failed)} failed"
        + ("" if args.retry_failed or not r.skipped_failed else " (--retry-failed runs them)")
    )
    if r.executed and r.cases_s > 0:
        print(f"time       {r.cases_s:.3g} s for the cases ({r.cases_per_minute:.0f} cases/min), "
              f"{r.startup_s:.3g} s cluster start, {r.wall_s:.3g} s in all")  # fmt: skip
    if r.stale_dirs:
        print(
            f"note       {len(r.stale_dirs)} case directories in {out / 'cases'} belong to no "
            "case of this campaign file (other parameters): left there, not in the table"
        )
    for m in r.missing_metrics:
        print(f"warning: metric {m!r} is in no completed case's summary.json", file=sys.stderr)
    print(f"table      {r.table_path}\nreport     twin campaign report {out}")
    if r.interrupted:
        print("interrupted: run the same command again to resume", file=sys.stderr)
        return 130
    return 0


def _cmd_campaign_report(args: argparse.Namespace) -> int:
    from twin.campaign import report_campaign

    print(report_campaign(args.dir, top=args.top).text)
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="twin", description="Iron Bird digital twin")
    sub = ap.add_subparsers(dest="command", required=True)
    p = sub.add_parser("list", help="list the scenarios")
    p.set_defaults(func=_cmd_list)
    p = sub.add_parser(
        "show", help="the resolved scenario as TOML: every key with unit, origin and default"
    )
    p.add_argument("scenario", help="scenario name (see 'twin list') or path to a .toml file")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a value, as twin run --set (repeatable)")  # fmt: skip
    p.add_argument("--station", help="only this station's sections (e.g. ohl)")
    p.set_defaults(func=_cmd_show)
    p = sub.add_parser("run", help="run a scenario: results.h5, summary.json and a plot")
    p.add_argument("scenario", help="scenario name (see 'twin list') or path to a .toml file")
    p.add_argument("--out", help="results directory (default runs/<scenario>)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario value, e.g. --set run.duration_s=0.2 (repeatable)",
    )
    p.add_argument("--view", action="store_true", help="live meshcat view (127.0.0.1 only)")
    p.add_argument("--view-rate", type=float, default=2.0, help="live view updates per second")
    p.set_defaults(func=_cmd_run)
    p = sub.add_parser("replay", help="render a recorded run: MP4 (offscreen) or meshcat HTML")
    p.add_argument("dir")
    p.add_argument("--mp4", help="MP4 file to write")
    p.add_argument("--html", help="self-contained meshcat HTML animation to write")
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=360)
    p.add_argument("--fps", type=float, default=30.0)
    p.add_argument("--camera", help="MJCF camera name (e.g. overview, side_view)")
    p.add_argument("--slowdown", type=float, default=1.0, help="2 = half speed")
    p.set_defaults(func=_cmd_replay)
    p = sub.add_parser(
        "calibrate", help="fit a DUT model (EMA: J_m, B, K_t; SHA: K_p, w, delta, valve limits)"
    )
    p.add_argument("source", help="results directory of a run, or a CSV file with columns "
                   "time_s, position_command_m, position_m, force_n")  # fmt: skip
    p.add_argument("--model", required=True, choices=("ema", "sha"))
    p.add_argument("--station", help="station of a results file (default: its first)")
    p.add_argument(
        "--method",
        default="complex-rf",
        help="complex-rf (default), differential-evolution, nelder-mead, ...",
    )
    p.add_argument(
        "--max-evals",
        type=int,
        default=8000,
        help="simulations at most (Complex-RF stops when it converges)",
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--start", action="append", default=[], metavar="PARAM=VALUE")
    p.add_argument("--out", help="where calibration.json and calibration.png go")
    p.set_defaults(func=_cmd_calibrate)
    an = sub.add_parser("analyze", help="linear analysis and frequency response")
    asub = an.add_subparsers(dest="analysis", required=True)
    p = asub.add_parser("linear", help="linearised station: gains, margins, design, Bode PNG")
    p.add_argument("target", help="scenario name/path or station (e.g. ema_station)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--load-pressure", type=float, default=0.0, help="operating P_L [Pa]")
    p.add_argument("--speed", type=float, default=0.0, help="operating piston speed [m/s]")
    p.add_argument("--phase-margin", type=float, default=60.0, help="design target [deg]")
    p.add_argument("--out", help="Bode PNG path")
    p.set_defaults(func=_cmd_analyze_linear)
    p = asub.add_parser("sweep", help="stepped-sine identification of the nonlinear twin")
    p.add_argument("scenario")
    p.add_argument("--path", choices=("command", "disturbance"), default="command")
    p.add_argument("--frequencies", type=float, nargs="+", metavar="HZ")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--out", help="Bode PNG path")
    p.set_defaults(func=_cmd_analyze_sweep)
    cp = sub.add_parser("campaign", help="parameter sweeps and Monte Carlo runs (Dask)")
    csub = cp.add_subparsers(dest="campaign_command", required=True)
    p = csub.add_parser("run", help="run (or resume) the cases of a campaign file")
    p.add_argument("file", help="campaign TOML file (see campaigns/)")
    p.add_argument("--workers", type=int, help="local worker processes (default: one per core)")
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="existing dask.distributed scheduler, e.g. tcp://127.0.0.1:8786",
    )
    p.add_argument("--out", help="campaign directory (default runs/campaign-<name>)")
    p.add_argument("--retry-failed", action="store_true", help="run the failed cases again")
    p.add_argument("--dry-run", action="store_true", help="list the cases, run nothing")
    p.set_defaults(func=_cmd_campaign_run)
    p = csub.add_parser("report", help="metrics table, sensitivity plots, worst cases")
    p.add_argument("dir", help="campaign directory")
    p.add_argument("--top", type=int, default=5, help="worst cases listed per metric")
    p.set_defaults(func=_cmd_campaign_report)
    p = sub.add_parser("plot", help="plot a results directory")
    p.add_argument("dir")
    p.add_argument("--out")
    p.set_defaults(func=_cmd_plot)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except TwinError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # the output went to a pipe that closed early (twin ... | head): not an error of ours
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
