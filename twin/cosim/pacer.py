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

__all__ = ["HISTOGRAM_EDGES_S", "Distribution", "Pacer"]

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


class Distribution:
    """Samples [s] kept as counts in fixed bins, so that a run of any length holds a bounded
    memory: 1 us wide up to 10 ms, then 1 % wide up to 1000 s (beyond: the last bin). Mean and
    max are exact; a percentile is the upper edge of the bin it falls in (within 1 us below
    10 ms, 1 % above)."""

    _FINE_S = 1e-6
    _N_FINE = 10_000

    def __init__(self) -> None:
        n_log = int(np.ceil(np.log(1e5) / np.log(1.01)))  # 10 ms * 1.01^n_log >= 1000 s
        self.edges = np.concatenate([np.arange(1, self._N_FINE + 1) * self._FINE_S,
                                     1e-2 * 1.01 ** np.arange(1, n_log + 1)])  # fmt: skip
        self.counts = np.zeros(len(self.edges), dtype=np.int64)
        self.coarse = np.zeros(len(HISTOGRAM_EDGES_S), dtype=np.int64)
        self.n = 0
        self.total = 0.0
        self.max = 0.0

    def add(self, x: float) -> None:
        x = max(x, 0.0)
        if x < self._N_FINE * self._FINE_S:
            i = int(x / self._FINE_S)
        else:
            i = min(int(np.searchsorted(self.edges, x)), len(self.edges) - 1)
        self.counts[i] += 1
        self.coarse[int(np.searchsorted(HISTOGRAM_EDGES_S, x, side="right")) - 1] += 1
        self.n += 1
        self.total += x
        self.max = max(self.max, x)

    def percentile(self, q: float) -> float:
        k = int(np.searchsorted(np.cumsum(self.counts), q / 100.0 * self.n))
        return float(min(self.edges[min(k, len(self.edges) - 1)], self.max))

    def summary(self) -> dict[str, Any]:
        """n, p50, p99, max, mean [s] and the histogram over :data:`HISTOGRAM_EDGES_S`."""
        if self.n == 0:
            return {"n": 0}
        return {
            "n": self.n,
            "p50": self.percentile(50.0),
            "p99": self.percentile(99.0),
            "max": self.max,
            "mean": self.total / self.n,
            "histogram": {"edges": list(HISTOGRAM_EDGES_S), "counts": self.coarse.tolist()},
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
        self.jitter = Distribution()
        self.compute = Distribution()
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
            self.compute.add(now - self._start)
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
        self.jitter.add(now - release)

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
                "frames": self.jitter.n,
                "deadline_misses": self.misses,
                "jitter_s": self.jitter.summary(),
                "compute_s": self.compute.summary(),
                "note": "jitter: a frame's start after its release; a deadline miss: the "
                "frame's work ended after the next release",
            }
        }
