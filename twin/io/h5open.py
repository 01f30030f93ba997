"""Opening a run's HDF5 files for reading without ever waiting forever.

A file a run is writing (or a killed run left) carries HDF5's "open for write" flags: a plain
reader refuses it, a single-writer/multiple-reader (SWMR) reader can read it. A SWMR reader of a
*truncated* or corrupt file, though, retries its metadata reads without end (seen with HDF5 2.0:
the reader hangs). So :func:`open_h5` first opens plainly; only a file whose flags say "open for
write" is opened by SWMR, and then with a bounded number of metadata read attempts (set through
HDF5's C API on the library h5py bundles; where that is not possible, SWMR reads keep HDF5's
default). Anything else is a one-line :class:`~twin.core.errors.TwinError`.
"""

from __future__ import annotations

import ctypes
import functools
import os
from pathlib import Path

import h5py

from twin.core.errors import TwinError

__all__ = [
    "LIBVER",
    "clear_write_flags",
    "lookup3",
    "open_h5",
    "superblock_flags",
    "write_flags_set",
]

#: HDF5 format bounds of the files the twin writes: the 1.10 format, the oldest that has
#: single-writer/multiple-reader mode. HDF5 2.0's "latest" writes dimension-scale references in
#: a form that HDF5 1.10 tools (h5dump 1.10, MATLAB releases built on 1.10) cannot read
#: (h5dump 1.10.8 crashes on /time); the 1.10 format opens in every HDF5 since 1.10.
LIBVER = ("v110", "v110")
#: metadata read attempts of a SWMR reader (HDF5's default is 100, with back-off: minutes)
SWMR_READ_ATTEMPTS = 10


@functools.cache
def _set_read_attempts():
    """``H5Pset_metadata_read_attempts`` of the libhdf5 h5py loaded, or None."""
    try:
        with open("/proc/self/maps") as f:
            libs = {line.split()[-1] for line in f if "libhdf5" in line and ".so" in line}
    except OSError:
        return None
    for path in sorted(libs):
        if "hdf5_hl" in Path(path).name:
            continue
        try:
            fn = ctypes.CDLL(path).H5Pset_metadata_read_attempts
        except (OSError, AttributeError):
            continue
        fn.argtypes = [ctypes.c_int64, ctypes.c_uint]
        fn.restype = ctypes.c_int
        return fn
    return None


def write_flags_set(err: OSError) -> bool:
    """Whether h5py refused a file because its "open for write" flags are set."""
    msg = str(err)
    return "already open for write" in msg or "file is already open" in msg


def open_h5(path: str | Path) -> h5py.File:
    """``path`` opened for reading: plainly, or by SWMR if a run is writing it (or a killed run
    left it so), with bounded retries. Raises a one-line :class:`TwinError` for a missing,
    truncated or corrupt file."""
    p = Path(path)
    if not p.is_file():
        raise TwinError(f"no file at {p}")
    try:
        return h5py.File(p, "r")
    except OSError as e:
        if not write_flags_set(e):
            raise TwinError(f"{p}: not a readable HDF5 file (truncated or corrupt): "
                            f"{str(e).splitlines()[0]}") from None  # fmt: skip
    fapl = h5py.h5p.create(h5py.h5p.FILE_ACCESS)
    fapl.set_libver_bounds(h5py.h5f.LIBVER_LATEST, h5py.h5f.LIBVER_LATEST)
    setter = _set_read_attempts()
    if setter is not None:
        setter(fapl.id, SWMR_READ_ATTEMPTS)
    try:
        fid = h5py.h5f.open(str(p).encode(), h5py.h5f.ACC_RDONLY | h5py.h5f.ACC_SWMR_READ,
                            fapl=fapl)  # fmt: skip
    except OSError as e:
        raise TwinError(f"{p}: cannot be read (open for write, truncated or corrupt): "
                        f"{str(e).splitlines()[0]}") from None  # fmt: skip
    return h5py.File(fid)


_M32 = 0xFFFFFFFF
_SIGNATURE = b"\x89HDF\r\n\x1a\n"


def _rot(x: int, k: int) -> int:
    return ((x << k) | (x >> (32 - k))) & _M32


#: lookup3's mix and final rounds as (x, y, z, rotation) over the state [a, b, c]
_MIX = ((0, 2, 1, 4), (1, 0, 2, 6), (2, 1, 0, 8), (0, 2, 1, 16), (1, 0, 2, 19), (2, 1, 0, 4))
_FINAL = ((2, 1, 14), (0, 2, 11), (1, 0, 25), (2, 1, 16), (0, 2, 4), (1, 0, 14), (2, 1, 24))


def lookup3(data: bytes, initval: int = 0) -> int:
    """Bob Jenkins' lookup3 ``hashlittle`` (byte-wise form), the checksum HDF5 puts on its
    version 2 and 3 superblocks."""
    n = len(data)
    v = [(0xDEADBEEF + n + initval) & _M32] * 3
    i = 0
    while n > 12:
        for j in range(3):
            v[j] = (v[j] + int.from_bytes(data[i + 4 * j : i + 4 * j + 4], "little")) & _M32
        for x, y, z, k in _MIX:
            v[x] = ((v[x] - v[y]) & _M32) ^ _rot(v[y], k)
            v[y] = (v[y] + v[z]) & _M32
        n -= 12
        i += 12
    if n == 0:
        return v[2]
    tail = data[i : i + n].ljust(12, b"\0")
    for j in range(3):
        v[j] = (v[j] + int.from_bytes(tail[4 * j : 4 * j + 4], "little")) & _M32
    for x, y, k in _FINAL:
        v[x] = ((v[x] ^ v[y]) - _rot(v[y], k)) & _M32
    return v[2]


def superblock_flags(path: str | Path) -> int:
    """The consistency flags of an HDF5 file's version 2/3 superblock (0: closed cleanly;
    else a writer has it open, or was killed), -1 if not such a file."""
    try:
        with open(path, "rb") as f:
            head = f.read(12)
    except OSError:
        return -1
    if len(head) < 12 or head[:8] != _SIGNATURE or head[8] not in (2, 3):
        return -1
    return head[11]


def clear_write_flags(path: str | Path) -> bool:
    """Clear the "open for write" (and SWMR) consistency flags a killed writer left in an HDF5
    file's superblock, what HDF5's ``h5clear -s`` does: one byte and the superblock's checksum
    rewritten in place (no copy, so it works on a full disk). Only version 2/3 superblocks at
    offset 0 (what the twin writes) are touched, and only if their checksum is intact.
    Returns whether flags were cleared; raises :class:`TwinError` for any other file."""
    p = Path(path)
    try:
        with open(p, "r+b") as f:
            head = f.read(12 + 4 * 8 + 4)
            if len(head) < 12 or head[:8] != _SIGNATURE or head[8] not in (2, 3):
                raise TwinError(f"{p}: not an HDF5 file with a version 2/3 superblock at its "
                                "start; clear its flags with h5clear -s")  # fmt: skip
            size_of_offsets = head[9]
            end = 12 + 4 * size_of_offsets
            if size_of_offsets not in (4, 8) or len(head) < end + 4:
                raise TwinError(f"{p}: truncated superblock")
            stored = int.from_bytes(head[end : end + 4], "little")
            if lookup3(head[:end]) != stored:
                raise TwinError(f"{p}: superblock checksum does not match; not touched")
            if head[11] == 0:
                return False
            new = bytearray(head[:end])
            new[11] = 0
            f.seek(0)
            f.write(bytes(new) + lookup3(bytes(new)).to_bytes(4, "little"))
            f.flush()
            os.fsync(f.fileno())
    except OSError as e:
        raise TwinError(f"{p}: cannot clear its write flags: {e.strerror or e}") from None
    return True
