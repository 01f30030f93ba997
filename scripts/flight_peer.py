"""An external flight simulator for the mission: JSBSim in a process of its own, through the
packet interface (surface commands and hinge moments out, the rig's measured positions in).

    python scripts/flight_peer.py SCENARIO --io udp://127.0.0.1:PORT [--set KEY=VALUE ...]
    python scripts/flight_peer.py --demo SECONDS [--out DIR]

The first form serves a twin started with ``twin run SCENARIO --io udp://127.0.0.1:PORT``
(lock-step; add ``--realtime`` there for a paced run) until the twin's last frame. ``--demo``
starts that twin itself (mission-roll-pitch, SECONDS of flight, lock-step), serves it and
prints how the twin's run went. The peer's logic is :mod:`twin.cosim.flight_peer`.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

from twin.core.errors import TwinError
from twin.cosim.demo import free_udp_port, twin_process
from twin.cosim.flight_peer import run_flight_peer


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", nargs="?", default="mission-roll-pitch")
    ap.add_argument("--out", help="--demo: where the twin's run goes (default: a temporary folder)")
    ap.add_argument("--io", help="the twin's address, udp://HOST:PORT")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--demo", type=float, metavar="SECONDS", help="start a twin and serve it")
    args = ap.parse_args()
    try:
        if args.demo is None:
            if not args.io:
                raise TwinError("give --io udp://HOST:PORT (the twin's address) or --demo")
            r = run_flight_peer(args.scenario, args.io, args.set)
            print(f"flight peer: {r.frames} frames answered, twin finished: {r.final}")
            return 0
        out = Path(args.out or tempfile.mkdtemp(prefix="twin-peer-")) / "run"
        io = f"udp://127.0.0.1:{free_udp_port()}"
        over = [f"run.duration_s={args.demo}", *args.set]
        proc = twin_process(args.scenario, out, ["--io", io, *(f"--set={s}" for s in over)])
        try:
            r = run_flight_peer(args.scenario, io, over)
        except BaseException:
            proc.kill()
            raise
        rc = proc.wait(timeout=600)
        s = json.loads((out / "summary.json").read_text())
        io_s = s["packet_io"]
        print(
            f"flight peer: {r.frames} frames answered; twin: {s['status']}, "
            f"{io_s['packets_in']} packets in, latency {io_s['latency_frames']['min']}.."
            f"{io_s['latency_frames']['max']} frames ({io_s['mode']}); results {out}"
        )
        return rc
    except TwinError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
