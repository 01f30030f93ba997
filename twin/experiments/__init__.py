"""The kinds of experiment: air-load stations, the five-station mission, the control loader,
and the Hopsan peer case; :func:`create_experiment` builds the one of a scenario's kind
(:mod:`twin.experiments.registry`, imported on first use)."""

from __future__ import annotations

from typing import Any

__all__ = ["EXPERIMENTS", "create_experiment"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from twin.experiments import registry

        return getattr(registry, name)
    raise AttributeError(f"module 'twin.experiments' has no attribute {name!r}")
