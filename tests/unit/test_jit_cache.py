"""The numba cache of the twin's compiled functions cannot go stale (twin.core.jit): every
function is stamped with one hash of the compiled layers' sources, so a change of any of them
(a layout's generated constants, a function another one inlines) recompiles all of them."""

from __future__ import annotations

import shutil
from pathlib import Path

from twin.core import jit
from twin.hydraulics.orifice import orifice_shape

TWIN = Path(jit.__file__).resolve().parents[1]


def test_the_stamp_follows_every_compiled_source_and_nothing_else(tmp_path):
    root = tmp_path / "twin"
    shutil.copytree(TWIN, root, ignore=shutil.ignore_patterns("__pycache__"))
    base = jit.fingerprint_of(root)
    assert base == jit.code_fingerprint()
    slots = root / "hydraulics" / "slots.py"
    slots.write_text(slots.read_text() + "\n# a regenerated constant\n")
    changed = jit.fingerprint_of(root)
    assert changed != base
    cli = root / "cli.py"  # not compiled, imports nothing the kernels read
    cli.write_text(cli.read_text() + "\n")
    assert jit.fingerprint_of(root) == changed


def test_twin_functions_are_cached_under_the_stamp():
    orifice_shape(1.0e5, 1.0e5)  # compiled (or loaded) once
    locator = orifice_shape._cache._impl._locator  # numba's cache locator of the function
    assert isinstance(locator, jit._Stamped)
    assert locator.get_source_stamp() == jit.code_fingerprint()
