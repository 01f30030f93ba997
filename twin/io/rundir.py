"""A run directory as a transaction: one run at a time, never a finished run overwritten unless
asked, and at every instant files that agree.

A run takes an exclusive lock on ``DIR/.twin.lock`` (``flock``; released by the kernel when the
process ends, however it ends) and writes its pid there: a second run into the same directory is
refused with one line naming that pid. A directory that holds a run (a ``summary.json`` or a
``results.h5``) is refused unless the run was asked to overwrite it; then the earlier run's files
go first. The run then writes ``summary.json`` with ``"status": "running"`` before anything else,
and its final summary last (atomically, by rename), so a reader always knows what the directory
holds: a summary that says "running" while no process holds the lock is a killed run
(:func:`run_state`), whose ``results.h5`` still opens up to its last flushed chunk and which
:func:`repair_run` makes readable by every HDF5 tool.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import re
import shutil
import time
from pathlib import Path
from typing import Any

import h5py

from twin.core.errors import ScenarioError, TwinError, shown
from twin.io.h5open import clear_write_flags, open_h5, write_flags_set
from twin.io.summary import clean_json

__all__ = [
    "RUN_FILES",
    "RunDirError",
    "RunDirectory",
    "check_plain_name",
    "disk_full",
    "lock_dir",
    "release_space",
    "repair_if_killed",
    "repair_run",
    "reserve_space",
    "run_state",
    "unlock_dir",
    "write_json_atomic",
    "write_json_in_place",
]

LOCK = ".twin.lock"
RESERVE = ".twin.reserve"
#: Space a run holds in its directory from its start and gives back before it writes its last
#: files, so that a run that fills the disk can still close them and say how it ended [bytes]
#: (assumed: the closes and a summary need well under 2 MiB).
RESERVE_BYTES = 2 << 20
#: The files a run writes (the figures it or the CLI adds are listed in its summary's "files").
RUN_FILES = ("results.h5", "replay.h5", "summary.json", "trips.jsonl", "traceback.txt")
#: Bytes the "running" summary takes on disk, so that a run ending on a full disk can still
#: say how it ended (:func:`write_json_in_place`).
SUMMARY_RESERVE = 4096
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]{0,99}$")


class RunDirError(TwinError):
    """A run directory cannot be used: in use, holds a run, not a directory, not writable."""


def check_plain_name(what: str, name: str) -> str:
    """``name`` if it is a plain file name (letters, digits, ``_ . + -``, at most 100
    characters, not starting with a dot): scenario and campaign names become paths."""
    if not isinstance(name, str) or not _NAME.match(name) or name in (".", ".."):
        raise ScenarioError(
            f"{what} = {shown(name)}: must be a plain name (letters, digits, '_', '.', '+', '-'; "
            "at most 100 characters; no path): it names the results directory"
        )
    return name


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def write_json_atomic(path: Path, obj: Any, reserve: int = 0) -> None:
    """``obj`` as JSON into ``path``: written to a temporary file, then renamed over it;
    padded with blanks to ``reserve`` bytes (room that :func:`write_json_in_place` can use
    when the disk is full)."""
    text = json.dumps(obj, indent=2, allow_nan=True, default=str) + "\n"
    _atomic_write(Path(path), text.ljust(reserve))


def write_json_in_place(path: Path, obj: Any) -> bool:
    """Overwrite ``path`` with ``obj`` as compact JSON inside the bytes the file already has
    (padded with blanks; no new blocks are needed, so it works on a full disk). Returns
    whether it fitted."""
    text = json.dumps(obj, separators=(",", ":"), allow_nan=True, default=str).encode()
    try:
        size = os.path.getsize(path)
        if len(text) > size:
            return False
        with open(path, "r+b") as f:
            f.write(text.ljust(size))
            f.flush()
            os.fsync(f.fileno())
    except OSError:
        return False
    return True


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _lock_holder(path: Path) -> int | None:
    """The pid of the live process that holds the directory's lock, else None."""
    lock = path / LOCK
    if not lock.exists():
        return None
    try:
        fd = os.open(lock, os.O_RDONLY)
    except OSError:
        return None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            try:
                return int(os.pread(fd, 32, 0).decode().strip() or 0) or -1
            except ValueError:
                return -1
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)


def run_state(path: str | Path) -> dict[str, Any]:
    """What a run directory holds: ``{"status": ..., "pid": ..., "summary": ...}`` with status
    ``"empty"`` (no run), ``"running"`` (a live process holds it), ``"killed"`` (its summary
    says running but no process holds it), or the finished run's own status."""
    path = Path(path)
    holder = _lock_holder(path)
    summ = None
    p = path / "summary.json"
    if p.is_file():
        try:
            summ = json.loads(p.read_text())
        except (OSError, ValueError, RecursionError):
            summ = None
        if not isinstance(summ, dict):
            summ = {"status": "unreadable summary"}
    if holder is not None:
        return {"status": "running", "pid": holder, "summary": summ}
    if summ is None:
        status = "empty" if not (path / "results.h5").exists() else "unknown"
        return {"status": status, "pid": None, "summary": None}
    status = str(summ.get("status", "unknown"))
    if status == "running":
        status = "killed"
    return {"status": status, "pid": None, "summary": summ}


def lock_dir(path: Path, what: str) -> int:
    """Take the exclusive lock of directory ``path`` (created with its parents) and write our
    pid into it; returns the lock's file descriptor. A directory another live process holds is
    refused with one line naming its pid (the kernel drops the lock when a process ends, however
    it ends)."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise RunDirError(f"{p}: exists and is not a directory; choose another --out")
    try:
        p.mkdir(parents=True, exist_ok=True)
        fd = os.open(p / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as e:
        raise RunDirError(f"{p}: cannot be used as a {what} directory: "
                          f"{e.strerror or e}") from None  # fmt: skip
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        try:
            pid = os.pread(fd, 32, 0).decode(errors="replace").strip()
        finally:
            os.close(fd)
        raise RunDirError(
            f"{p}: in use by another {what} (pid {pid or 'unknown'}); wait for it to end or "
            "choose another --out"
        ) from None
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, str(os.getpid()).encode(), 0)
    except OSError as e:
        unlock_dir(fd)
        raise RunDirError(f"{p}: cannot write its lock: {e.strerror or e}") from None
    return fd


def unlock_dir(fd: int) -> None:
    with contextlib.suppress(OSError):
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)


def reserve_space(path: Path, nbytes: int, what: str) -> None:
    """Hold ``nbytes`` of disk in ``path/.twin.reserve`` (given back by
    :func:`release_space` before the last files are written)."""
    f = Path(path) / RESERVE
    try:
        fd = os.open(f, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        try:
            os.posix_fallocate(fd, 0, nbytes)
        finally:
            os.close(fd)
    except OSError as e:
        with contextlib.suppress(OSError):
            f.unlink()
        if e.errno == errno.ENOSPC:
            raise RunDirError(
                f"{path}: no space left on device to start {what} (it holds "
                f"{nbytes / 2**20:.1f} MiB back for its last files)"
            ) from None
        raise RunDirError(f"{path}: cannot write: {e.strerror or e}") from None


def release_space(path: Path) -> None:
    with contextlib.suppress(OSError):
        (Path(path) / RESERVE).unlink()


class RunDirectory:
    """The lock and the bookkeeping of one run's directory (use as a context manager).

    Parameters
    ----------
    path : path
        The run directory (created with its parents).
    overwrite : bool
        Replace a run the directory already holds (its files are removed first).
    scenario : str
        Scenario name, for the "running" summary.
    """

    def __init__(self, path: str | Path, *, overwrite: bool = False, scenario: str = "",
                 about: dict[str, Any] | None = None) -> None:  # fmt: skip
        self.path = Path(path)
        self.overwrite = overwrite
        self.scenario = scenario
        self.about = about or {}
        self._fd: int | None = None

    def __enter__(self) -> RunDirectory:
        self.acquire()
        return self

    def __exit__(self, *exc) -> None:
        self.release()

    def acquire(self) -> None:
        p = self.path
        self._fd = lock_dir(p, "run")
        try:
            state = run_state_locked(p)
            if state != "empty":
                if not self.overwrite:
                    raise RunDirError(
                        f"{p}: holds a run ({state}); --overwrite replaces it, or choose "
                        "another --out"
                    )
                self._remove_run()
            self._reserve()
            write_json_atomic(p / "summary.json", clean_json({
                "scenario": self.scenario, "status": "running", "pid": os.getpid(),
                "started_utc": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()),
                "message": "the run is in progress (or was killed: no process holds it)",
                **self.about,
            }), reserve=SUMMARY_RESERVE)  # fmt: skip
        except OSError as e:
            self.release()
            raise RunDirError(f"{p}: cannot write: {e.strerror or e}") from None
        except BaseException:
            self.release()
            raise

    def _reserve(self) -> None:
        reserve_space(self.path, RESERVE_BYTES, "a run")

    def release_reserve(self) -> None:
        """Give back the space held for the last files."""
        release_space(self.path)

    def _remove_run(self) -> None:
        p = self.path
        names = set(RUN_FILES)
        try:
            listed = json.loads((p / "summary.json").read_text()).get("files", [])
            if isinstance(listed, list):  # figures a run listed: plain names in the directory
                names.update(f for f in listed if isinstance(f, str) and _NAME.match(f))
        except (OSError, ValueError, AttributeError, RecursionError):
            pass
        for name in names:
            with contextlib.suppress(FileNotFoundError):
                (p / name).unlink()

    def release(self) -> None:
        self.release_reserve()
        if self._fd is not None:
            unlock_dir(self._fd)
            self._fd = None


def run_state_locked(path: Path) -> str:
    """Status of the run a directory holds, for its lock holder ("empty" if none)."""
    p = path / "summary.json"
    if p.is_file():
        try:
            status = str(json.loads(p.read_text()).get("status", "unknown"))
        except (OSError, ValueError, AttributeError, RecursionError):
            return "unreadable summary"
        return "killed" if status == "running" else status  # we hold the lock: no one runs
    if (path / "results.h5").exists():
        return "results without a summary"
    return "empty"


def _needs_repair(path: Path) -> bool:
    try:
        with h5py.File(path, "r"):
            return False
    except OSError as e:
        return write_flags_set(e)


def _check_readable(path: Path) -> None:
    """Every dataset of ``path`` read up to its last element through a (bounded) SWMR
    reader: what the file holds is whole before its flags are cleared."""
    with open_h5(path) as f:
        bad = []

        def visit(name, obj):
            if isinstance(obj, h5py.Dataset) and obj.shape and obj.shape[0] > 0:
                try:
                    obj[-1]
                except (OSError, RuntimeError):
                    bad.append(name)

        f.visititems(visit)
    if bad:
        raise RunDirError(f"{path}: datasets {', '.join(bad[:5])} cannot be read; not repaired")


def repair_run(path: str | Path) -> list[str]:
    """Make a killed run's HDF5 files open in every tool (h5py, h5dump, MATLAB): in each file
    a killed writer left flagged "open for write", after checking that every dataset reads, the
    flags are cleared in place (:func:`~twin.io.h5open.clear_write_flags`); the summary then
    says the run was killed and repaired, and the space the run held back is freed. Returns
    the repaired files."""
    path = Path(path)
    if not path.is_dir():
        raise RunDirError(f"{path}: not a run directory")
    holder = _lock_holder(path)
    if holder is not None:
        raise RunDirError(f"{path}: a run (pid {holder}) is writing it; repair it after it ends")
    done = []
    for name in ("results.h5", "replay.h5"):
        f = path / name
        if not f.exists() or not _needs_repair(f):
            continue
        _check_readable(f)
        if clear_write_flags(f):
            done.append(name)
    with contextlib.suppress(OSError):
        (path / RESERVE).unlink()
    sp = path / "summary.json"
    try:
        summ = json.loads(sp.read_text())
    except (OSError, ValueError, RecursionError):
        summ = None
    if done or (isinstance(summ, dict) and summ.get("status") == "running"):
        if not isinstance(summ, dict):
            summ = {"status": "killed"}
        if summ.get("status") == "running":
            summ["status"] = "killed"
            summ["message"] = ("killed while running (no summary of its end); its files hold "
                               "the rows up to the last flush")  # fmt: skip
        summ["repaired_utc"] = time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())
        summ["repaired_files"] = done
        try:
            write_json_atomic(sp, summ)
        except OSError:
            write_json_in_place(sp, summ)
    return done


def repair_if_killed(path: Path) -> bool:
    """The twin's readers call this on a run directory whose file is flagged "open for
    write": a killed run (no process holds the directory) is repaired at this access; a run in
    progress is left alone. Returns whether it was repaired."""
    if not (path / LOCK).exists() or _lock_holder(path) is not None:
        return False
    try:
        return bool(repair_run(path))
    except TwinError:
        return False


def disk_full(e: BaseException, where: Path) -> bool:
    """Whether an error writing under ``where`` came from a full disk."""
    if isinstance(e, OSError) and e.errno == errno.ENOSPC:
        return True
    try:
        return shutil.disk_usage(where).free < 64 * 1024
    except OSError:
        return False
