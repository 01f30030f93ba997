"""MuJoCo's ``mj_step`` as a C function pointer, for the compiled loops (one per process)."""

from __future__ import annotations

import ctypes
import functools
import os

import mujoco

__all__ = ["mj_step_pointer"]


@functools.cache
def mj_step_pointer():
    """ctypes function pointer to ``mj_step`` of the very library the Python bindings loaded
    (the compiled loops call it with ``model._address`` and ``data._address``)."""
    libdir = os.path.dirname(mujoco.__file__)
    names = [n for n in os.listdir(libdir) if n.startswith("libmujoco.so")]
    lib = ctypes.CDLL(os.path.join(libdir, sorted(names)[-1]))
    proto = ctypes.CFUNCTYPE(None, ctypes.c_uint64, ctypes.c_uint64)
    return proto(ctypes.cast(lib.mj_step, ctypes.c_void_p).value)
