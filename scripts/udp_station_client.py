"""A client that drives an air-load station over UDP and closes a loop through the twin:
force references in, load-cell force out, an integrating outer loop once per frame.

    python scripts/udp_station_client.py --io udp://127.0.0.1:PORT [--target-n 5000]
    python scripts/udp_station_client.py --demo SECONDS [--out DIR]

The first form drives a twin started with ``twin run ema-locked-step --realtime --io
udp://127.0.0.1:PORT --set "reference.force_n=[0.0,0.0,0.0,0.0]"`` until its last frame.
``--demo`` starts that twin itself for SECONDS, closes the loop, falls silent for the last
quarter (the twin must detect the communication loss and trip) and prints the loop's latency
in frames and the trip. The client's logic is :mod:`twin.cosim.client`.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

from twin.core.errors import TwinError
from twin.cosim.client import run_station_client
from twin.cosim.demo import free_udp_port, twin_process


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--io", help="the twin's address, udp://HOST:PORT")
    ap.add_argument("--target-n", type=float, default=5000.0, help="force to reach [N]")
    ap.add_argument("--gain", type=float, default=0.1, help="outer-loop gain per frame [1]")
    ap.add_argument("--demo", type=float, metavar="SECONDS", help="start a twin and drive it")
    ap.add_argument("--out", help="--demo: where the twin's run goes (default: a temporary folder)")
    args = ap.parse_args()
    try:
        if args.demo is None:
            if not args.io:
                raise TwinError("give --io udp://HOST:PORT (the twin's address) or --demo")
            r = run_station_client(args.io, args.target_n, args.gain)
            print(f"client: {r.received} outputs, {r.sent} inputs; last load-cell force "
                  f"{r.last_force_n:.1f} N (target {args.target_n:g} N)")  # fmt: skip
            return 0
        out = Path(args.out or tempfile.mkdtemp(prefix="twin-client-")) / "run"
        io = f"udp://127.0.0.1:{free_udp_port()}"
        sets = [f"run.duration_s={args.demo}", "run.log_rate_hz=1000.0",
                "reference.force_n=[0.0,0.0,0.0,0.0]"]  # fmt: skip
        proc = twin_process("ema-locked-step", out,
                            ["--realtime", "--io", io, *(f"--set={s}" for s in sets)])  # fmt: skip
        try:
            r = run_station_client(io, args.target_n, args.gain, stop_after_s=0.75 * args.demo)
        except BaseException:
            proc.kill()
            raise
        rc = proc.wait(timeout=600)
        s = json.loads((out / "summary.json").read_text())
        lat = s["packet_io"]["latency_frames"]
        rt = s["realtime"]
        f = r.forces_n[int(0.7 * len(r.forces_n))]
        print(f"client: {r.received} outputs, {r.sent} inputs; load-cell force {f:.1f} N at "
              f"70 % of the run (target {args.target_n:g} N)")  # fmt: skip
        print(f"twin:   {rt['frames']} frames of {rt['frame_s'] * 1e3:g} ms, "
              f"{rt['deadline_misses']} deadline misses; loop latency {lat['min']}..{lat['max']} "
              f"frames (p50 {lat['p50']:g}), histogram {lat['histogram']}")  # fmt: skip
        for t in s["trips"]:
            print(f"trip:   t = {t['time_s']:.4f} s {t['cause']} after {t['value'] * 1e3:.1f} ms "
                  f"without input (timeout {t['limit'] * 1e3:g} ms)")  # fmt: skip
        return 0 if rc in (0, 4) else rc  # 4: tripped, as the demo means it to
    except TwinError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
