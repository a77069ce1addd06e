"""Playing a recording at its recorded rate: each frame held until its stamp comes due."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Iterator

from ..sources.frames import CapturedFrame

__all__ = ["Pacer", "paced"]


class Pacer:
    """Holds frames back so that they come at the rate of their stamps.

    The first frame passes at once and sets the clock: a frame stamped ``t`` passes no earlier
    than ``t - t0`` seconds after the first (stamped ``t0``). A frame late already (the work
    slower than the recording) passes at once, and the frames after it keep the first frame's
    clock, so that a slow stretch is caught up when the work is quicker again. A stamp earlier
    than the last one (a recording that starts over, a camera's clock reset) starts the clock
    anew.

    Parameters
    ----------
    speed : float
        Recorded seconds played per second (1: the recorded rate), > 0.
    clock, sleep : callable
        The monotonic clock (seconds) and the sleep; :func:`time.perf_counter` and
        :func:`time.sleep`.
    """

    def __init__(
        self,
        speed: float = 1.0,
        *,
        clock: Callable[[], float] = time.perf_counter,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if isinstance(speed, bool) or not isinstance(speed, (int, float)) or not speed > 0:
            raise ValueError(f"The parameter `speed` must be a number > 0, got {speed!r}")
        self.speed = float(speed)
        self._clock, self._sleep = clock, sleep
        self._origin: tuple[float, float] | None = None
        self._last = float("-inf")

    def wait(self, stamp: float) -> float:
        """Sleep until the frame stamped ``stamp`` (seconds) is due; return the seconds slept."""
        now = self._clock()
        if self._origin is None or stamp < self._last:
            self._origin = (now, stamp)
        self._last = stamp
        start, first = self._origin
        due = start + (stamp - first) / self.speed
        if due <= now:
            return 0.0
        self._sleep(due - now)
        return due - now


def paced(frames: Iterable[CapturedFrame], pacer: Pacer | None = None) -> Iterator[CapturedFrame]:
    """The frames of ``frames``, each yielded when its stamp is due (:class:`Pacer`)."""
    pacer = Pacer() if pacer is None else pacer
    for frame in frames:
        pacer.wait(frame.timestamp)
        yield frame
