"""Ctrl-C between frames: a run over many frames stops after the frame in hand.

A KeyboardInterrupt raised inside a compiled kernel or a NumPy call can surface as another
error (Numba's ``SystemError: CPUDispatcher(...) returned a result with an exception set``,
NumPy's ``Cannot compare structured arrays``), and a run stopped mid-frame leaves its outputs
half written. While a :class:`FrameInterrupt` is active, the first Ctrl-C only sets
:attr:`FrameInterrupt.requested`; the loop looks at it between frames (or calls
:meth:`FrameInterrupt.check`, which raises KeyboardInterrupt there) and stops cleanly. A second
Ctrl-C raises KeyboardInterrupt at once, for a run that no longer reaches a frame's end.
"""

from __future__ import annotations

import signal
import threading

__all__ = ["FrameInterrupt"]


class FrameInterrupt:
    """A context manager deferring Ctrl-C (SIGINT) to the end of the frame in hand.

    It takes effect in the main thread only, and only where SIGINT has Python's default
    handler (raise KeyboardInterrupt); elsewhere :attr:`requested` stays False and Ctrl-C acts
    as it did.

    Attributes
    ----------
    requested : bool
        Ctrl-C was pressed while active.
    """

    def __init__(self) -> None:
        self.requested = False
        self._previous = None

    def __enter__(self) -> FrameInterrupt:
        if threading.current_thread() is threading.main_thread():
            if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
                self._previous = signal.signal(signal.SIGINT, self._on_interrupt)
        return self

    def __exit__(self, *exc) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None

    def _on_interrupt(self, signum, frame) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def check(self) -> None:
        """Raise KeyboardInterrupt here, between frames, when Ctrl-C was pressed."""
        if self.requested:
            raise KeyboardInterrupt
