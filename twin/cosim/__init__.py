"""Co-simulation and hardware-in-the-loop: the twin as an FMU (:mod:`twin.cosim.fmu_export`),
DUT models from FMUs (:mod:`twin.cosim.dut_fmu`), a real-time paced mode
(:mod:`twin.cosim.pacer`) and packet I/O over UDP (:mod:`twin.cosim.packet_io`,
:mod:`twin.cosim.packets`); :func:`attach` gives an experiment what its scenario asks for
(:mod:`twin.cosim.wiring`, imported on first use)."""

from __future__ import annotations

from typing import Any

__all__ = ["attach", "create_experiment"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from twin.cosim import wiring

        return getattr(wiring, name)
    raise AttributeError(f"module 'twin.cosim' has no attribute {name!r}")
