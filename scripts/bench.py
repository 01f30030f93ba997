"""Benchmark: real-time factor of a scenario and the twin's step cost over bare mj_step.

Usage: python scripts/bench.py [scenario ...] [--seconds S]   (--all: every shipped scenario)

Prints, for the same MJCF with the same run-time parameters set on it (seal friction, load-cell
stiffness, DUT lock):
  bare     : mujoco.mj_step(m, d, n) with the hydraulic force held (MuJoCo's floor)
  kernel   : the twin's compiled loop (controller + hydraulics + mj_step), no logging
  logging  : the same with the logged rows streamed to results.h5 at the scenario's log rate
  whole run: Simulation.run including the metrics and summary computed at the end
and their ratios to bare per physics step. One core (numba, MuJoCo single-thread).
"""

from __future__ import annotations

import argparse
import tempfile
import time

import mujoco
import numpy as np

from twin.config import load_scenario
from twin.engine.slots import N_CH
from twin.experiments import create_experiment


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="*", default=["ema-locked-step"])
    ap.add_argument("--seconds", type=float, default=2.0, help="simulated time per measurement")
    ap.add_argument("--all", action="store_true", help="every shipped scenario")
    args = ap.parse_args()
    from twin.config import list_scenarios

    names = sorted(list_scenarios()) if args.all else args.scenario
    for name in names:
        bench_one(name, args.seconds)


def bench_one(name: str, seconds: float) -> None:
    sc = load_scenario(name, {"run.duration_s": seconds})

    # bare mj_step on the twin's model (parameters applied), force held at the initial value
    sim = create_experiment(sc)
    m, d = sim.model, sim.data
    n = sim.n_total
    mujoco.mj_step(m, d, 100)
    t0 = time.perf_counter()
    mujoco.mj_step(m, d, n)
    bare = (time.perf_counter() - t0) / n

    # the compiled loop without logging (warm up first: JIT compile / cache load)
    def kernel_once(nticks: int) -> float:
        s = create_experiment(sc)
        ref = s.references(np.arange(nticks) * s.dt)
        ref[:, :, 0] = 5000.0
        buf = np.zeros((2, 1 + N_CH * len(s.station_names)))
        t = time.perf_counter()
        s.advance(ref, nticks, buf, log_every=10**12)
        return (time.perf_counter() - t) / nticks

    if sc.kind == "stick":  # its own compiled loop: no separate kernel figure
        kern = float("nan")
    else:
        kernel_once(100)
        kern = kernel_once(n)

    # full run with logging
    with tempfile.TemporaryDirectory() as tmp:
        create_experiment(load_scenario(name, {"run.duration_s": 0.01, "events": []})).run(tmp)
        s = create_experiment(sc)
        t = time.perf_counter()
        summary = s.run(tmp, overwrite=True).summary
        full = (time.perf_counter() - t) / n
        loop = summary["wall_time_s"] / n  # the stepping with logging, without post-processing

    dt = sc.run.physics_dt_s
    print(
        f"scenario {sc.name}: {seconds:g} s simulated at dt = {dt:g} s ({n} steps), "
        f"logging at {sc.run.log_rate_hz:g} Hz"
    )
    print(f"  bare mj_step : {bare * 1e6:7.2f} us/step   real-time factor {dt / bare:7.1f}")
    print(
        f"  twin kernel  : {kern * 1e6:7.2f} us/step   real-time factor {dt / kern:7.1f}"
        f"   ratio to bare {kern / bare:5.2f}"
    )
    print(
        f"  twin + logging: {loop * 1e6:6.2f} us/step   real-time factor {dt / loop:7.1f}"
        f"   ratio to bare {loop / bare:5.2f}"
    )
    print(
        f"  whole run     : {full * 1e6:6.2f} us/step   real-time factor {dt / full:7.1f}"
        "   (incl. metrics and summary at the end)"
    )


if __name__ == "__main__":
    main()
