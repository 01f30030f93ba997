"""What a run ran on: the twin's version and git commit, the versions of the libraries that
shape its numbers; written into ``results.h5`` and ``summary.json``."""

from __future__ import annotations

import functools
import platform
import subprocess
from importlib import metadata
from pathlib import Path

__all__ = ["git_commit", "versions"]

#: distributions whose versions are recorded (those that shape a run's numbers or files)
_DISTRIBUTIONS = ("twin", "mujoco", "jsbsim", "numba", "numpy", "scipy", "h5py")


def _version(dist: str) -> str:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "unknown"


@functools.cache
def git_commit() -> str:
    """The commit of the source tree the twin is imported from, with ``-dirty`` when tracked
    files differ from it; ``""`` when it is not a git work tree (an installed wheel)."""
    root = Path(__file__).resolve().parents[2]
    if not (root / ".git").exists():
        return ""
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                              text=True, timeout=10, check=True).stdout.strip()  # fmt: skip
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain",
                                "--untracked-files=no"], capture_output=True, text=True,
                               timeout=10, check=True).stdout.strip()  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return ""
    return head + ("-dirty" if dirty else "")


@functools.cache
def versions() -> dict[str, str]:
    """``{"twin": ..., "git_commit": ..., "mujoco": ..., "jsbsim": ..., "numba": ...,
    "numpy": ..., "scipy": ..., "h5py": ..., "python": ...}`` (``git_commit`` only when
    known)."""
    out = {d: _version(d) for d in _DISTRIBUTIONS}
    commit = git_commit()
    if commit:
        out = {"twin": out["twin"], "git_commit": commit, **out}
    out["python"] = platform.python_version()
    return out
