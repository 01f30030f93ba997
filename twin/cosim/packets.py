"""The fixed-layout binary packets of the real-time mode and of lock-step co-simulation (UDP).

Every packet is little-endian with no padding (Python ``struct``, format ``<...``) and starts
with a 4-byte magic and a sequence number. A frame is a whole number of physics steps; at the
start of frame ``n`` (simulated time ``n T``) the twin sends its outputs (``frame = n``, the
state at ``n T``) and takes one input, held over the frame: in a paced run the latest that has
arrived (read before the outputs go out), in lock-step the one whose ``reply_to`` is
``n - d`` (``d = realtime.input_delay_frames``, sent after the outputs). A peer puts into
``reply_to`` the ``frame`` of the latest output it had when it computed the input (-1: none
yet), so the twin counts the loop's latency in frames. ``python -m twin.cosim.packets`` writes
the field tables into ``docs/packets.md``.

=========  ===============================================================================
packet     what it carries
=========  ===============================================================================
``IBSI``   peer -> twin, air-load station: force reference, DUT command, load gain, E-stop
``IBSO``   twin -> peer, air-load station: the rig's measurements (:data:`LIVE_OUTPUTS`)
``IBFI``   flight simulator -> twin, mission: surface commands, hinge moments, flight state
``IBFO``   twin -> flight simulator, mission: measured DUT positions and surface deflections
=========  ===============================================================================
"""

from __future__ import annotations

import struct
import sys
from dataclasses import dataclass
from pathlib import Path

from twin.experiments.mission import FLIGHT_CHANNELS, PEER_FLIGHT_VALUES
from twin.experiments.station import LIVE_OUTPUTS

__all__ = [
    "FLAG_ESTOP",
    "FLAG_FINAL",
    "FLAG_RESET",
    "Field",
    "Packet",
    "mission_input",
    "mission_output",
    "packets_markdown",
    "station_input",
    "station_output",
]

#: input flags: E-stop pressed (all stations; latches until a reset), reset (rising edge)
FLAG_ESTOP = 1
FLAG_RESET = 2
#: output flag: the run ends after this packet
FLAG_FINAL = 1

SURFACE_ORDER = ("elevator", "aileron", "rudder")


@dataclass(frozen=True)
class Field:
    """One field of a packet: name, ``struct`` code, SI unit, what it is."""

    name: str
    code: str
    unit: str
    doc: str


_CODES = {"4s": "4 bytes", "I": "uint32", "q": "int64", "d": "float64"}


class Packet:
    """A fixed packet layout: its magic, its fields in order, ``pack`` and ``unpack``.

    Parameters
    ----------
    magic : bytes
        The first four bytes.
    doc : str
        Who sends it to whom, and what for.
    fields : tuple of Field
        After the magic, in order.
    """

    def __init__(self, magic: bytes, doc: str, fields: tuple[Field, ...]) -> None:
        self.magic = magic
        self.doc = doc
        self.fields = (Field("magic", "4s", "", f"{magic.decode()}"), *fields)
        self.struct = struct.Struct("<" + "".join(f.code for f in self.fields))
        self.size = self.struct.size
        self.index = {f.name: i for i, f in enumerate(self.fields)}

    def pack(self, values: tuple | list) -> bytes:
        """The packet of ``values`` (every field after the magic, in order)."""
        return self.struct.pack(self.magic, *values)

    def unpack(self, data: bytes) -> tuple | None:
        """The fields after the magic, or None for a packet of another layout."""
        if len(data) != self.size or data[:4] != self.magic:
            return None
        return self.struct.unpack(data)[1:]

    def markdown(self) -> str:
        rows = [f"### `{self.magic.decode()}`: {self.doc}", "",
                f"{self.size} bytes, little-endian, no padding (`struct` format "
                f"`{self.struct.format}`).", "",
                "| offset | field | type | unit | what |", "|---:|---|---|---|---|"]  # fmt: skip
        off = 0
        for f in self.fields:
            size = struct.calcsize("<" + f.code)
            rows.append(f"| {off} | `{f.name}` | {_CODES[f.code]} | {f.unit or '-'} | {f.doc} |")
            off += size
        return "\n".join(rows)


_HEADER_IN = (
    Field("seq", "I", "1", "sender's sequence number, +1 per packet (the latest one counts)"),
    Field("reply_to", "q", "1", "frame of the latest twin output the sender had (-1: none)"),
    Field("flags", "I", "1", f"bit 0 ({FLAG_ESTOP}): E-stop, all stations (latches); bit 1 "
          f"({FLAG_RESET}): reset, re-arms the tripped stations (on its rising edge)"),
)  # fmt: skip
_HEADER_OUT = (
    Field("frame", "q", "1", "frame n: the state at its start, simulated time n T"),
    Field("input_seq", "q", "1", "seq of the latest input the twin applied (-1: none yet)"),
    Field("flags", "I", "1", f"bit 0 ({FLAG_FINAL}): the run ends after this packet"),
    Field("time_s", "d", "s", "simulated time of the state"),
)


def station_input(stations: tuple[str, ...]) -> Packet:
    """Peer -> twin of an air-load run (the station's own inputs added to the scenario's)."""
    per = []
    for st in stations:
        per += [
            Field(f"{st}.force_reference_n", "d", "N", "added to the force reference (open "
                  "loop: to the valve command, unit 1)"),
            Field(f"{st}.dut_position_command_m", "d", "m", "added to the DUT position command "
                  "(a moving DUT)"),
            Field(f"{st}.load_gain_n_m", "d", "N/m", "replaces reference."
                  "force_per_dut_position_n_m (reference.type = 'dut_position'); NaN keeps it"),
        ]  # fmt: skip
    return Packet(b"IBSI", "peer -> twin, air-load station inputs", (*_HEADER_IN, *per))


def station_output(stations: tuple[str, ...]) -> Packet:
    """Twin -> peer of an air-load run: each station's :data:`LIVE_OUTPUTS`."""
    per = []
    for st in stations:
        for name, unit, doc, channel in LIVE_OUTPUTS:
            code = "I" if name == "supervisor_state" else "d"
            per.append(Field(f"{st}.{name}", code, unit, f"{doc} (channel {channel})"))
    return Packet(b"IBSO", "twin -> peer, air-load station outputs at the frame's start",
                  (*_HEADER_OUT, *per))  # fmt: skip


def mission_input(stations: tuple[str, ...]) -> Packet:
    """Flight simulator -> twin of a mission."""
    units = {name: (unit, doc) for name, unit, doc in FLIGHT_CHANNELS}
    flight = tuple(Field(name, "d", units[name][0], units[name][1] + " (logged)")
                   for name in PEER_FLIGHT_VALUES)  # fmt: skip
    commands = tuple(Field(f"command_{s}_rad", "d", "rad", f"{s} position command of the "
                           "flight control system") for s in SURFACE_ORDER)  # fmt: skip
    moments = tuple(Field(f"{st}.hinge_moment_n_m", "d", "N m", "hinge moment on the "
                          "station's surface at its measured deflection")
                    for st in stations)  # fmt: skip
    return Packet(b"IBFI", "flight simulator -> twin, a mission frame",
                  (*_HEADER_IN, *flight, *commands, *moments))  # fmt: skip


def mission_output(stations: tuple[str, ...]) -> Packet:
    """Twin -> flight simulator of a mission."""
    head = (
        Field("flight_time_s", "d", "s", "flight time (negative while the rig settles)"),
        *(Field(f"measured_{s}_rad", "d", "rad", f"{s} deflection from the rig's measured DUT "
                "positions (elevator: mean of the inner horizontals; aileron: half their "
                "difference)") for s in SURFACE_ORDER),
    )  # fmt: skip
    per = []
    for st in stations:
        per += [
            Field(f"{st}.dut_position_m", "d", "m", "measured DUT position"),
            Field(f"{st}.deflection_rad", "d", "rad", "the station's surface deflection, DUT "
                  "position / DUT arm (the sign of its surface)"),
            Field(f"{st}.supervisor_state", "I", "1", "0 armed, else the latched trip cause"),
        ]  # fmt: skip
    return Packet(b"IBFO", "twin -> flight simulator, the rig at the frame's start",
                  (*_HEADER_OUT, *head, *per))  # fmt: skip


def packets_markdown() -> str:
    """The field tables of every packet (``docs/packets.md``), for one station ``ema`` and
    for the Iron Bird's five stations."""
    from twin.config.parts import RIGS

    rig = tuple(s.name for s in RIGS["iron_bird"].stations)
    parts = [
        "# Packets of the real-time mode and of lock-step co-simulation",
        "",
        "Generated by `python -m twin.cosim.packets` from `twin/cosim/packets.py`; do not edit.",
        "",
        (__doc__ or "").split("\n\n", 1)[1].split("=========", 1)[0].strip(),
        "",
        "Per-station fields repeat for every station in the rig's order, named "
        "`<station>.<field>`; below for the single station `ema` of an EMA-side scenario "
        "(`sha` and `load_cylinder` alike) and for the mission's stations "
        f"{', '.join(rig)}.",
        "",
        station_input(("ema",)).markdown(),
        "",
        station_output(("ema",)).markdown(),
        "",
        mission_input(rig).markdown(),
        "",
        mission_output(rig).markdown(),
        "",
    ]
    return "\n".join(parts)


def main() -> int:
    out = Path(__file__).resolve().parents[2] / "docs" / "packets.md"
    out.write_text(packets_markdown())
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
