"""What a scenario asks of the co-simulation layer, attached to its experiment: DUT models from
FMUs (``[dut] fmu``), pacing to the wall clock (``realtime.pace``) and packet I/O
(``realtime.io``). ``twin run``, :func:`twin.run` and campaigns call :func:`attach`; an
experiment whose scenario asks for any of these refuses to run without it."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from twin.cosim.dut_fmu import FMUDut
from twin.cosim.pacer import Pacer
from twin.cosim.packet_io import MissionCodec, PacketIO, StationCodec
from twin.cosim.udp import UdpEndpoint

__all__ = ["attach", "create_experiment"]


def attach(exp: Any, notify: Callable[[str], None] | None = None) -> Any:
    """Give experiment ``exp`` the DUT models and run hooks its scenario asks for; returns it.

    ``notify`` gets a line of progress (the address the packet I/O waits on).
    """
    sc = exp.scenario
    hooks: list = []
    for i, st in enumerate(sc.stations):
        if getattr(st, "dut_fmu", None) is not None and st.dut_fmu.fmu:
            model = FMUDut(exp, i)
            exp.dut_models[i] = model
            hooks.append(model)
    rt = getattr(exp, "realtime", None)  # the air-load kinds and the mission have one
    if rt is not None and (rt.pace or rt.io):
        frame = exp.realtime_frame_steps
        if rt.pace:
            hooks.insert(0, Pacer(frame, exp.dt, rt.priority))
        if rt.io:
            codec = (MissionCodec if sc.kind == "mission" else StationCodec)(exp.station_names)
            io = PacketIO(codec, UdpEndpoint(rt.io), frame, exp.dt, rt.pace, rt.input_timeout_s,
                          rt.connect_timeout_s, rt.input_delay_frames, notify)  # fmt: skip
            if sc.kind == "mission":
                exp.flight_source = codec
            hooks.insert(1 if rt.pace else 0, io)
    exp.hooks = (*exp.hooks, *hooks)
    return exp


def create_experiment(scenario: Any, notify: Callable[[str], None] | None = None) -> Any:
    """:func:`twin.experiments.create_experiment` with :func:`attach`."""
    from twin.experiments import create_experiment as create

    return attach(create(scenario), notify)
