"""Pacing a run to the wall clock, frame by frame, with its jitter and deadline misses.

Frame ``n`` (a whole number of physics steps, ``realtime.frame_s``) is released at
``t0 + n T`` on ``time.perf_counter``'s clock. Before its chunk the pacer sleeps until shortly
before the release and spins the rest (the kernel's wake-up latency is tens of microseconds,
more on a loaded machine), then records the **jitter**, the frame's start after its release.
The frame **misses its deadline** when everything the run engine does for it (the compiled
loop, logging, checks, packets) ends after the next release; the next frame then starts late
and the run catches up: no frame is skipped, simulated time never jumps.

While pacing, Python's cyclic garbage collector is off (its pauses reach milliseconds) and on
Linux the thread's timer slack is 1 us (the default 50 us delays every sleep's wake-up). With
``realtime.priority`` > 0 the run's thread is scheduled SCHED_FIFO at that priority (Linux,
with CAP_SYS_NICE): other processes no longer preempt it. A run that cannot keep up then holds
a core (the kernel's real-time throttling leaves the others 5 %).
"""

from __future__ import annotations

import ctypes
import gc
import os
import sys
import time
from typing import Any

import numpy as np

from twin.core.errors import TwinError
from twin.engine.hooks import FrameHook

__all__ = ["HISTOGRAM_EDGES_S", "Pacer", "distribution"]

#: spin (instead of sleeping) the last 0.3 ms before a release
SPIN_S = 3.0e-4
#: jitter histogram bins [s] (the last bin is open)
HISTOGRAM_EDGES_S = (0.0, 5e-6, 1e-5, 2e-5, 5e-5, 1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2, 1e-1)
_PR_SET_TIMERSLACK = 29


def _timer_slack(ns: int) -> int:
    """Set this thread's timer slack [ns] (Linux); returns the previous one (-1: not set)."""
    if not sys.platform.startswith("linux"):
        return -1
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        old = libc.prctl(30, 0, 0, 0, 0)  # PR_GET_TIMERSLACK
        libc.prctl(_PR_SET_TIMERSLACK, ctypes.c_ulong(ns), 0, 0, 0)
        return int(old)
    except (OSError, AttributeError):
        return -1


def distribution(x: np.ndarray, edges: tuple[float, ...] = HISTOGRAM_EDGES_S) -> dict[str, Any]:
    """p50, p99, max, mean of samples ``x`` and their histogram over ``edges`` (the last bin
    open to the right)."""
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        return {"n": 0}
    counts = np.histogram(x, bins=[*edges, np.inf])[0]
    return {
        "n": int(x.size),
        "p50": float(np.percentile(x, 50)),
        "p99": float(np.percentile(x, 99)),
        "max": float(np.max(x)),
        "mean": float(np.mean(x)),
        "histogram": {"edges": list(edges), "counts": counts.tolist()},
    }


class Pacer(FrameHook):
    """Paces the run's chunks (frames of ``frame_steps`` physics steps of ``dt`` [s]) to the
    wall clock; ``summary.json`` gets ``realtime``: frames, deadline misses, jitter and the
    frames' compute time (p50, p99, max, histogram) [s]."""

    realtime = True

    def __init__(self, frame_steps: int, dt: float, priority: int = 0) -> None:
        self.priority = priority
        self._policy: tuple[int, int] | None = None
        self.frame_steps = frame_steps
        self.frame_s = frame_steps * dt
        self.jitter: list[float] = []
        self.compute: list[float] = []
        self.misses = 0
        self.t0 = 0.0
        self._start = self._release = 0.0
        self._frame = -1
        self._gc = True
        self._slack = -1

    def start(self, exp: Any) -> None:
        if self.priority:
            try:
                self._policy = (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority)
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.priority))
            except (OSError, AttributeError) as e:
                self._policy = None
                raise TwinError(f"realtime.priority = {self.priority}: SCHED_FIFO refused "
                                f"({getattr(e, 'strerror', None) or e})") from None  # fmt: skip
        self._gc = gc.isenabled()
        gc.collect()
        gc.disable()
        self._slack = _timer_slack(1000)
        self.t0 = time.perf_counter()
        self._frame = -1

    def _close_frame(self, now: float) -> None:
        if self._frame >= 0:
            self.compute.append(now - self._start)
            if now > self._release + self.frame_s:
                self.misses += 1

    def before_chunk(self, exp: Any, n: int) -> None:
        now = time.perf_counter()
        self._close_frame(now)
        self._frame = frame = exp.k // self.frame_steps
        release = self.t0 + frame * self.frame_s
        if now < release - SPIN_S:
            time.sleep(release - SPIN_S - now)
        while (now := time.perf_counter()) < release:
            pass
        self._release, self._start = release, now
        self.jitter.append(now - release)

    def finish(self, exp: Any, status: str) -> None:
        self._close_frame(time.perf_counter())
        self._frame = -1
        if self._gc:
            gc.enable()
        if self._slack > 0:
            _timer_slack(self._slack)
        if self._policy is not None:
            os.sched_setscheduler(0, self._policy[0], os.sched_param(self._policy[1]))
            self._policy = None

    def summary(self) -> dict[str, Any]:
        return {
            "realtime": {
                "frame_s": self.frame_s,
                "priority": self.priority,
                "frames": len(self.jitter),
                "deadline_misses": self.misses,
                "jitter_s": distribution(np.array(self.jitter)),
                "compute_s": distribution(np.array(self.compute)),
                "note": "jitter: a frame's start after its release; a deadline miss: the "
                "frame's work ended after the next release",
            }
        }
