"""What the run engine (:class:`twin.engine.run.Run`) calls around each chunk besides the
experiment: pacing to the wall clock, packet exchange with an external peer (:mod:`twin.cosim`).

A hook sees the experiment before the clock starts, before and after every chunk, and at the
end whatever the ending; it may ask for chunks of a given number of physics steps (a real-time
frame) and adds its own entries to ``summary.json``. The run engine stays the one loop: a hook
never steps the physics itself.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["FrameHook", "frame_chunk"]


class FrameHook:
    """Base of the hooks; subclasses override what they need.

    Attributes
    ----------
    frame_steps : int
        Physics steps per frame the hook needs the chunks cut to (0: any chunk).
    realtime : bool
        The hook serves ``[realtime]`` (pacing or packet I/O): an experiment whose scenario
        asks for either refuses to run without one.
    """

    frame_steps: int = 0
    realtime: bool = False

    def start(self, exp: Any) -> None:
        """Before the clock starts (the compiled loop is loaded)."""

    def before_chunk(self, exp: Any, n: int) -> None:
        """Before the chunk of ``n`` physics steps from step ``exp.k``."""

    def after_chunk(self, exp: Any, rows: np.ndarray) -> None:
        """After the chunk (``exp.k`` already advanced), with its logged rows."""

    def finish(self, exp: Any, status: str) -> None:
        """At the end of the run, whatever the ending (close sockets, restore settings)."""

    def summary(self) -> dict[str, Any]:
        """Entries of ``summary.json``."""
        return {}


def frame_chunk(chunk: int, hooks: tuple[FrameHook, ...]) -> int:
    """The chunk length [physics steps] with the hooks' frames: the smallest frame asked for
    (every frame a multiple of it), else the experiment's ``chunk``."""
    frames = [h.frame_steps for h in hooks if h.frame_steps > 0]
    if not frames:
        return chunk
    n = min(frames)
    for f in frames:
        if f % n:
            raise ValueError(f"hook frames of {frames} physics steps: not multiples of {n}")
    return n
