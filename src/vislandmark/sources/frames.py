"""What every frame source gives: frames, what was dropped and why, counters, errors.

A source is an iterator of :class:`CapturedFrame` and a context manager that releases the
device or file. Nothing read is lost silently: each frame is either yielded or listed in
:attr:`Source.dropped` (with its index and the reason) and counted in :attr:`Source.stats`.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

FRAME_SIZE = (512, 480)
"""The thesis's frame buffer, (width, height) pixels (§3.3.2)."""


class SourceError(OSError):
    """A source cannot be opened or read; the message names the source and the cause.

    Attributes
    ----------
    source : str
        The device, file or folder.
    cause : str
        The message without the source's name.
    """

    def __init__(self, source: str, cause: str) -> None:
        super().__init__(f"{source}: {cause}")
        self.source = source
        self.cause = cause


@dataclass(frozen=True)
class CapturedFrame:
    """One frame from a source.

    Attributes
    ----------
    index : int
        Position in the source, from 0: the frame number in a video, the file's place in a
        folder, the count of frames read from a camera. Dropped frames keep their index, so
        indices may skip.
    timestamp : float
        Seconds: the frame's presentation time in a video file; for cameras and folders the time
        since the source was opened, when the frame was read.
    image : ndarray, shape (H, W)
        Gray readings: uint8, or uint16 0..1023 for 10 bits.
    name : str
        The image file for folder frames; the source's name otherwise.
    """

    index: int
    timestamp: float
    image: np.ndarray
    name: str = ""


@dataclass(frozen=True)
class Dropped:
    """Frames that were not yielded, and why.

    Attributes
    ----------
    index : int
        The first frame's index.
    reason : str
        What went wrong (a file and its fault, a decoding failure, a cut file).
    count : int
        Consecutive frames covered, from ``index`` on (more than 1 for the unread end of a cut
        video).
    """

    index: int
    reason: str
    count: int = 1


@dataclass(frozen=True)
class SourceStats:
    """Counters of a source, frames unless said.

    Attributes
    ----------
    read : int
        Frames obtained from the source or found unreadable: ``yielded + corrupt``.
    yielded : int
        Frames handed on.
    corrupt : int
        Frames reported in :attr:`Source.dropped`.
    retries : int
        Failed camera reads that were retried.
    reconnects : int
        Times the camera was released and opened again.
    """

    read: int = 0
    yielded: int = 0
    corrupt: int = 0
    retries: int = 0
    reconnects: int = 0


CaptureFactory = Callable[[Any, int], Any]
"""``factory(target, api) -> capture``: what ``cv2.VideoCapture`` is to a source; ``capture``
needs ``isOpened()``, ``read()``, ``set()``, ``get()`` and ``release()``."""


class Source:
    """A stream of :class:`CapturedFrame`; iterate it, use it as a context manager.

    Attributes
    ----------
    name : str
        The device, file, folder or pattern.
    kind : str
        ``"device"``, ``"video"`` or ``"images"``.
    total : int or None
        Frames the source holds, when known (files, folders).
    fps : float or None
        Frames per second the source declares (cameras, videos).
    bits : int
        8 or 10.
    dropped : list of Dropped
        Frames not yielded, with the reason, in the order found.
    """

    kind = ""

    def __init__(self, name: str, *, bits: int, on_drop) -> None:
        self.name = name
        self.bits = bits
        self.total: int | None = None
        self.fps: float | None = None
        self.dropped: list[Dropped] = []
        self._on_drop = on_drop
        self._counts = dict(read=0, yielded=0, corrupt=0, retries=0, reconnects=0)
        self._started = time.monotonic()
        self._closed = False

    @property
    def stats(self) -> SourceStats:
        """The counters so far."""
        return SourceStats(**self._counts)

    def __iter__(self) -> Iterator[CapturedFrame]:
        if self._closed:
            raise SourceError(self.name, "the source is closed")
        try:
            for frame in self._frames():
                self._counts["read"] += 1
                self._counts["yielded"] += 1
                yield frame
        finally:
            self.close()

    def __enter__(self) -> Source:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Release the device or file; a closed source yields nothing more."""
        self._closed = True

    def _frames(self) -> Iterator[CapturedFrame]:
        raise NotImplementedError

    def _drop(self, index: int, reason: str, count: int = 1) -> None:
        item = Dropped(index, reason, count)
        self.dropped.append(item)
        self._counts["read"] += count
        self._counts["corrupt"] += count
        if self._on_drop is not None:
            self._on_drop(item)

    def _since_open(self) -> float:
        return time.monotonic() - self._started

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name!r} total={self.total} fps={self.fps}>"


def parse_size(text: str) -> tuple[int, int]:
    """A frame size written ``WIDTHxHEIGHT`` (``"512x480"``) as (width, height), pixels.

    Raises
    ------
    ValueError
        Not two integers joined by ``x``, or out of 16..8000.
    """
    match = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", str(text))
    if not match:
        raise ValueError(f"frame size must be WIDTHxHEIGHT in pixels (as 512x480), got {text!r}")
    return check_size((int(match[1]), int(match[2])))


def check_size(size) -> tuple[int, int]:
    """``size`` as (width, height), pixels, after checking it is two integers in 16..8000."""
    try:
        width, height = (int(v) for v in size)
        valid = all(int(v) == v for v in size) and 16 <= width <= 8000 and 16 <= height <= 8000
    except (TypeError, ValueError):
        valid = False
    if not valid:
        raise ValueError(
            f"The parameter `size` must be (width, height), 16 to 8000 pixels each, got {size!r}"
        )
    return width, height
