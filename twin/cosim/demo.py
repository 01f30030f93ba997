"""Helpers of the co-simulation scripts and tests: a twin run in a process of its own, a free
loopback port, a CPU-bound neighbour process, the cost of a DUT from an FMU."""

from __future__ import annotations

import contextlib
import os
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

__all__ = ["child_env", "cpu_hog", "fmu_dut_cost", "free_udp_port", "twin_process"]


def free_udp_port() -> int:
    """A UDP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def child_env() -> dict[str, str]:
    """This process's environment for a child that must import the same twin."""
    env = dict(os.environ)
    root = str(Path(__file__).resolve().parents[2])  # the same twin as this process's
    env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
    env.setdefault("MPLBACKEND", "Agg")
    return env


def twin_process(scenario: str, out: str | Path, args: list[str]) -> subprocess.Popen:
    """``twin run SCENARIO --out OUT ARGS...`` in a process of its own (stdout and stderr to
    ``OUT.log``)."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, "-m", "twin", "run", scenario, "--out", str(out), *args]
    with open(out.with_suffix(".log"), "w") as log:  # the child has its own copy
        return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=child_env())


@contextlib.contextmanager
def cpu_hog() -> Iterator[subprocess.Popen]:
    """A second, CPU-bound process (a Python busy loop) for as long as the block runs."""
    proc = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(0.2)  # running before the measurement starts
        yield proc
    finally:
        proc.kill()
        proc.wait()


def fmu_dut_cost(duration_s: float = 0.15) -> dict[str, Any]:
    """Wall time of ``ema-dut-step`` (``duration_s`` simulated) with the built-in EMA and with
    the twin's own EMA exported as an FMU and taken back as the DUT (a control tick at a time
    through Python): real-time factors and the cost per control tick [s]."""
    from twin.config import load_scenario
    from twin.cosim.fmu_export import export_fmu
    from twin.cosim.wiring import create_experiment

    def run(over: dict[str, Any], out: Path) -> dict[str, Any]:
        return create_experiment(load_scenario("ema-dut-step", over)).run(out).summary

    with tempfile.TemporaryDirectory(prefix="twin-fmu-bench-") as tmp:
        fmu = export_fmu("ema-dut-step", Path(tmp) / "ema.fmu", model="ema")
        over: dict[str, Any] = {"run.duration_s": duration_s}
        run(over, Path(tmp) / "warm")  # the compiled loop, loaded once
        a = run(over, Path(tmp) / "builtin")
        b = run({**over, "dut.fmu": str(fmu)}, Path(tmp) / "fmu")
    ticks = b["dut_fmu"]["control_ticks"]
    return {
        "builtin_real_time_factor": a["real_time_factor"],
        "fmu_real_time_factor": b["real_time_factor"],
        "slowdown": a["real_time_factor"] / b["real_time_factor"],
        "control_ticks": ticks,
        "wall_s_per_tick": b["wall_time_s"] / ticks,
        "wall_s_per_tick_in_fmu": b["dut_fmu"]["wall_s_per_tick"],
        "wall_s_per_tick_builtin": a["wall_time_s"] / ticks,
    }
