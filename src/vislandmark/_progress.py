"""A one-line text progress bar for long runs over files and frames (batch, watch)."""

from __future__ import annotations

import sys
import time


class ProgressBar:
    """A one-line text bar updated in place (carriage return); nothing when disabled.

    Parameters
    ----------
    total : int or None
        Steps to the end; None (unknown length) disables the bar.
    label : str
        Text before the bar.
    enabled : bool, optional
        True: draw; False: never; None: only when ``stream`` is a terminal.
    stream : file, optional
        ``sys.stderr`` by default.
    """

    WIDTH = 30

    def __init__(self, total: int | None, label: str = "", *, enabled=None, stream=None) -> None:
        self.stream = stream if stream is not None else sys.stderr
        if enabled is None:
            enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self.enabled = bool(enabled) and bool(total)
        self.total = total or 0
        self.label = label
        self._start = time.perf_counter()
        self._last = -1.0
        self._drawn = False

    def update(self, done: int) -> None:
        """Show ``done`` of ``total`` steps (redrawn at most every 0.1 s, and at the end)."""
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self._last < 0.1 and done < self.total:
            return
        self._last = now
        fraction = min(done / self.total, 1.0)
        filled = int(round(self.WIDTH * fraction))
        rate = done / (now - self._start) if now > self._start else 0.0
        self.stream.write(
            f"\r{self.label} [{'#' * filled}{'.' * (self.WIDTH - filled)}] "
            f"{done}/{self.total} {100 * fraction:3.0f}% {rate:.1f}/s\x1b[K"
        )
        self.stream.flush()
        self._drawn = True

    def close(self) -> None:
        """End the bar's line."""
        if self._drawn:
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = False
