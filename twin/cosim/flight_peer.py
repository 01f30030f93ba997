"""An external flight simulator for the mission: JSBSim in a process of its own, through the
packet interface (``IBFO`` in, ``IBFI`` out; ``scripts/flight_peer.py``).

It does what the mission's built-in exchange does (:mod:`twin.experiments.mission`), from the
packets only: while the rig settles (negative flight time) it answers with the trim commands
and the hinge moments of the frozen trim state at zero deflection; from flight time 0 it engages
the rig's measured surface positions, gives the pilot's manoeuvre inputs at the frame's flight
time, steps one frame, and answers with the FCS commands, each station's hinge moment at its
measured deflection and the flight state. The scenario (the same the twin runs) gives the
aircraft, the manoeuvre, the surfaces' hinge-moment models and the rig's stations.
"""

from __future__ import annotations

import socket
from dataclasses import dataclass

import numpy as np

from twin.config import load_scenario, parse_overrides
from twin.config.inputs import parse_udp_address
from twin.core.errors import ScenarioError
from twin.cosim.packets import FLAG_FINAL, SURFACE_ORDER, mission_input, mission_output
from twin.cosim.udp import receive_from_twin
from twin.flight.aircraft import JSBSimAircraft
from twin.flight.hinge_moments import hinge_moment

__all__ = ["PeerResult", "run_flight_peer"]


@dataclass
class PeerResult:
    """Frames answered, and whether the twin's final packet arrived."""

    frames: int = 0
    final: bool = False


def run_flight_peer(scenario: str, address: str, overrides: list[str] | None = None,
                    timeout_s: float = 30.0) -> PeerResult:  # fmt: skip
    """Serve the mission ``scenario`` (with ``overrides``) of a twin listening on ``address``
    (``udp://HOST:PORT``) until its final packet, or ``timeout_s`` [s] of silence.

    ``realtime.*`` overrides are the twin's settings of the exchange: the peer leaves them out.
    """
    own = [o for o in parse_overrides(overrides) if not o.startswith("realtime.")]
    sc = load_scenario(scenario, {k: v for k, v in parse_overrides(overrides).items()
                                  if k in own})  # fmt: skip
    if sc.kind != "mission":
        raise ScenarioError(f"kind = {sc.kind!r}: the flight peer serves a mission")
    host, port = parse_udp_address(address)
    fl, man = sc.flight, sc.manoeuvre
    ac = JSBSimAircraft(fl.altitude_m, fl.mach, fl.rate_hz)
    frozen = ac.step_frozen_state()
    names = sc.station_names
    surfaces = [sc.surfaces[st.surface] for st in sc.stations]
    inp, out = mission_input(names), mission_output(names)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.1)
    res = PeerResult()
    seq = 0
    engaged = False
    ns = len(names)

    def answer(reply_to: int, tf: float, defl: dict[str, float], station_defl: list[float]):
        nonlocal engaged
        if tf >= 0.0:
            if not engaged:
                ac.engage_rig(defl)
                engaged = True
            ac.set_measured(defl)
            pe = float(np.interp(tf, man.times_s, man.elevator))
            pa = float(np.interp(tf, man.times_s, man.aileron))
            pr = float(np.interp(tf, man.times_s, man.rudder))
            ac.pilot(pe, pa, pr)
            state = ac.step()
            commands = state.commands_rad
            moments = [hinge_moment(s, state.qbar_pa, state.alpha_rad, state.beta_rad, d)
                       for s, d in zip(surfaces, station_defl, strict=True)]  # fmt: skip
        else:  # the rig settles on the trim, the aircraft frozen (as the built-in exchange)
            state, pe, pa = frozen, 0.0, 0.0
            commands = ac.trim
            moments = [hinge_moment(s, frozen.qbar_pa, frozen.alpha_rad, frozen.beta_rad, 0.0)
                       for s in surfaces]  # fmt: skip
        values = [tf, state.qbar_pa, state.alpha_rad, state.beta_rad, state.mach,
                  state.altitude_m, state.phi_rad, state.theta_rad, state.p_rad_s,
                  state.q_rad_s, state.r_rad_s, pe, pa]  # fmt: skip
        return [reply_to, 0, *values, *(commands[s] for s in SURFACE_ORDER), *moments]

    settle = -float(fl.settle_s)
    hello = answer(-1, settle, dict.fromkeys(SURFACE_ORDER, 0.0), [0.0] * ns)

    def send_hello() -> None:  # until the twin answers
        nonlocal seq
        sock.sendto(inp.pack([seq, *hello]), (host, port))
        seq += 1

    try:
        for values in receive_from_twin(sock, out, address, timeout_s, send_hello):
            frame, _, flags, _, tf, *rest = values
            if flags & FLAG_FINAL:
                res.final = True
                return res
            defl = dict(zip(SURFACE_ORDER, rest[:3], strict=True))
            station_defl = [rest[3 + 3 * i + 1] for i in range(ns)]
            sock.sendto(inp.pack([seq, *answer(frame, tf, defl, station_defl)]), (host, port))
            seq += 1
            res.frames += 1
    finally:
        sock.close()
