"""The twin's shipped data (scenarios, campaigns, reference data of the peers), found through
:mod:`importlib.resources`, so that an installed wheel finds them as well as a source tree.

The data are package data of ``twin`` (``twin/scenarios/``, ``twin/campaigns/``,
``twin/data/``), declared in ``pyproject.toml``.
"""

from __future__ import annotations

import atexit
import contextlib
from importlib import resources
from pathlib import Path

__all__ = ["shipped_path"]

_KEEP = contextlib.ExitStack()
atexit.register(_KEEP.close)


def shipped_path(*parts: str) -> Path:
    """The file system path of a shipped file or folder of the package ``twin``
    (``shipped_path("scenarios")``, ``shipped_path("data", "peers")``).

    An installed package is a folder on disk, whose path is returned as it is; a package
    imported from an archive is extracted once per process (and removed at its exit).
    """
    ref = resources.files("twin").joinpath(*parts)
    if isinstance(ref, Path):
        return ref
    return _KEEP.enter_context(resources.as_file(ref))
