"""Progress bars of long commands (tqdm): a run's simulated time with its real-time factor and
ETA, a replay's frames, a campaign's cases.

A bar is drawn only on a terminal and only once the job has taken ``delay_s`` of wall time (a
short run prints nothing extra); on a pipe or a log file there is no bar at all, unless
``every_s`` asks for a plain line at that interval (the campaign's log lines).
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

from tqdm import tqdm

__all__ = ["CaseProgress", "RunProgress", "is_terminal", "run_bar"]


def is_terminal(stream: TextIO | None) -> bool:
    """Whether ``stream`` is an interactive terminal."""
    try:
        return bool(stream is not None and stream.isatty())
    except (AttributeError, ValueError):
        return False


def run_bar(total: float, *, unit: str, desc: str, stream: TextIO | None = None,
            delay_s: float = 2.0, min_interval_s: float = 0.2) -> tqdm:  # fmt: skip
    """A tqdm bar over ``total`` (``unit``), on ``stream`` (default stderr), disabled off a
    terminal, shown after ``delay_s`` of wall time, redrawn at most every ``min_interval_s``."""
    stream = sys.stderr if stream is None else stream
    return tqdm(total=total, unit=unit, desc=desc, file=stream, delay=delay_s,
                mininterval=min_interval_s,
                disable=not is_terminal(stream), dynamic_ncols=True, leave=False,
                bar_format="{desc} {percentage:3.0f}%|{bar}| {n:.3g}/{total:.3g} {unit} "
                           "[{elapsed}<{remaining}{postfix}]")  # fmt: skip


class RunProgress:
    """The bar of one run: simulated time [s] against the run's duration, the real-time factor
    (simulated over wall time) and the ETA; called by the run engine after every chunk."""

    def __init__(self, duration_s: float, desc: str = "run", stream: TextIO | None = None,
                 delay_s: float = 2.0, min_interval_s: float = 0.2) -> None:  # fmt: skip
        self.bar = run_bar(duration_s, unit="s sim", desc=desc, stream=stream, delay_s=delay_s,
                           min_interval_s=min_interval_s)  # fmt: skip
        self.t0 = time.perf_counter()
        self.last = 0.0

    def __call__(self, t_sim_s: float) -> None:
        wall = time.perf_counter() - self.t0
        if wall > 0:
            self.bar.set_postfix_str(f"real-time factor {t_sim_s / wall:.3g}", refresh=False)
        self.bar.update(t_sim_s - self.last)
        self.last = t_sim_s

    def close(self) -> None:
        self.bar.close()


class CaseProgress:
    """The bar of a campaign: cases done and failed of all, rate and ETA.

    On a terminal a tqdm bar; otherwise (logs, CI) a plain line at most every ``every_s``
    seconds and at the end. ``done`` and ``failed`` count the cases finished before this run
    (skipped on resume), ``todo`` those to run now.
    """

    def __init__(self, total: int, done: int, failed: int, todo: int,
                 stream: TextIO | None = None, every_s: float = 5.0) -> None:  # fmt: skip
        self.total, self.done, self.failed, self.todo = total, done, failed, todo
        self.ran = 0
        self.stream = stream
        self.tty = is_terminal(stream)
        self.every_s = every_s
        self.t0 = time.perf_counter()
        self._last = -1e9
        self.bar = None
        if self.tty:
            self.bar = tqdm(total=total, initial=done + failed, unit="case", desc="campaign",
                            file=stream, dynamic_ncols=True, smoothing=0.0)  # fmt: skip
            self._postfix()

    def _postfix(self) -> None:
        self.bar.set_postfix_str(f"{self.done} done, {self.failed} failed", refresh=False)

    def line(self) -> str:
        """The plain progress line (logs): cases, rate, ETA."""
        n = self.done + self.failed
        elapsed = time.perf_counter() - self.t0
        left = self.todo - self.ran
        if not self.todo:
            eta, rate = "0:00:00", "nothing to run"
        elif self.ran:
            s = max(0, round(elapsed / self.ran * left))
            eta = f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"
            rate = f"{60.0 * self.ran / elapsed:.0f} cases/min"
        else:
            eta, rate = "?", "starting"
        return (f"{n}/{self.total} cases: {self.done} done, {self.failed} failed; {rate}, "
                f"ETA {eta}")  # fmt: skip

    def update(self, status: str | None = None, *, final: bool = False) -> None:
        """Count a finished case (``status``) and redraw; ``final`` ends the bar."""
        if status is not None:
            self.ran += 1
            if status == "completed":
                self.done += 1
            else:
                self.failed += 1
        if self.bar is not None:
            if status is not None:
                self._postfix()
                self.bar.update(1)
            if final:
                self.bar.close()
            return
        if self.stream is None:
            return
        now = time.perf_counter()
        if final or now - self._last >= self.every_s:
            self.stream.write(self.line() + "\n")
            self.stream.flush()
            self._last = now

    def restart_clock(self) -> None:
        """Rates and ETA from now on (after the cluster has started)."""
        self.t0 = time.perf_counter()
        if self.bar is not None:
            self.bar.reset(total=self.total)
            self.bar.update(self.done + self.failed)
