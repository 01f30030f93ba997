"""The twin's compiled functions: ``njit`` (numba, cached) with a cache that cannot go stale.

numba caches a compiled function on disk keyed by the source of the one file that defines it.
A kernel also freezes the constants it reads from other modules (the generated slot indices of
:mod:`twin.core.layout`) and links in the code of the compiled functions it calls from other
files, so after an edit of ``hydraulics/circuit.py`` or of a layout declaration the cached
``engine`` kernels would still run the old code. Here every twin function is stamped with one
fingerprint of all compiled sources instead (the modules with ``@njit`` functions and the slots):
any change there recompiles every twin function once, and nothing else is ever stale. Where
the package folder is not writable (a read-only site-packages) numba's user-wide cache folder
is used, with the same stamp.
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

import numba
from numba.core import caching

__all__ = ["code_fingerprint", "compiled_sources", "fingerprint_of", "njit"]

_TWIN_DIR = Path(__file__).resolve().parents[1]


def compiled_sources(root: Path) -> list[Path]:
    """The modules compiled code is made of: those that define ``@njit`` functions and the
    generated ``slots.py`` modules they read their constants from (tests/unit/test_jit_cache.py
    checks that compiled functions read no other module's names)."""
    out = []
    for p in sorted(root.rglob("*.py")):
        if "__pycache__" in p.parts:
            continue
        if p.name == "slots.py" or "@njit" in p.read_text():
            out.append(p)
    return out


def fingerprint_of(root: Path) -> bytes:
    """SHA-256 over :func:`compiled_sources` under the package folder ``root`` (path and
    content of each file)."""
    h = hashlib.sha256()
    for p in compiled_sources(root):
        h.update(str(p.relative_to(root)).encode())
        h.update(p.read_bytes())
    return h.digest()


@functools.cache
def code_fingerprint() -> bytes:
    """:func:`fingerprint_of` the installed twin (computed once per process)."""
    return fingerprint_of(_TWIN_DIR)


def _is_twin(py_file: str) -> bool:
    try:
        Path(py_file).resolve().relative_to(_TWIN_DIR)
    except ValueError:
        return False
    return True


class _Stamped:
    """Locator mixin: twin files only, stamped with :func:`code_fingerprint`."""

    @classmethod
    def from_function(cls, py_func, py_file):
        if not _is_twin(py_file):
            return None
        return super().from_function(py_func, py_file)

    def get_source_stamp(self):
        return code_fingerprint()


class _UserProvided(_Stamped, caching.UserProvidedCacheLocator):
    pass


class _InTree(_Stamped, caching.InTreeCacheLocator):
    pass


class _UserWide(_Stamped, caching.UserWideCacheLocator):
    pass


def _install() -> None:
    classes = caching.CacheImpl._locator_classes
    if _InTree not in classes:
        classes[:0] = [_UserProvided, _InTree, _UserWide]


_install()


def njit(fn=None, **options):
    """``numba.njit(cache=True, **options)`` for twin code (use as ``@njit`` or
    ``@njit(inline="always")``)."""
    if fn is None:
        return functools.partial(njit, **options)
    return numba.njit(cache=True, **options)(fn)
