"""Frame sources: a V4L2 camera through OpenCV, video files, folders of images; live watching.

The thesis grabbed 512 x 480 8-bit frames from a Pulnix TM-450 through a Matrox board (§3.3.2).
:func:`open_source` gives the same kind of frame from what a vehicle or a bench has today:

* a camera: a device index (``0``, ``"0"``) or a path ``/dev/videoN``, read through
  ``cv2.VideoCapture`` with the V4L2 backend;
* a video file, read through OpenCV's FFmpeg backend;
* a folder of images, or a glob pattern (``"run/*.png"``), in natural order (``f2`` before
  ``f10``); a single image file is a source of one frame.

Every source is an iterator of :class:`CapturedFrame` and a context manager that releases the
device or file. Nothing read is lost silently: each frame is either yielded or listed in
:attr:`Source.dropped` (with its index and the reason) and counted in :attr:`Source.stats`.

Cameras (real hardware)
-----------------------
List what the camera offers before choosing::

    v4l2-ctl --list-devices
    v4l2-ctl -d /dev/video0 --list-formats-ext

The user needs read and write access to the device node: ``ls -l /dev/video0`` shows the group
(usually ``video``); ``sudo usermod -aG video $USER`` and a new login grant it. A device in use
by another program opens but gives no frames (``fuser /dev/video0`` names the program).

On opening, the source asks the driver for the mode nearest the frame-buffer size (default
512 x 480, the thesis's) in a gray format, through these properties, and reads back what the
driver accepted (:attr:`Source.mode`):

* ``CAP_PROP_FOURCC``: ``GREY`` then ``YUYV`` for 8 bits; ``Y10`` then ``Y16`` for 10 bits;
* ``CAP_PROP_FRAME_WIDTH`` / ``CAP_PROP_FRAME_HEIGHT``: the size; V4L2 drivers answer with
  their nearest supported mode;
* ``CAP_PROP_CONVERT_RGB`` = 0: raw frames, so gray and 16-bit data reach us unconverted
  (the FFmpeg and GStreamer backends call this ``CAP_PROP_FORMAT`` = -1).

Each frame is then converted to gray (the Y plane of YUYV; ``Y16`` readings shifted right by 6
to 0..1023; BGR through ``cv2.cvtColor``) and fitted to the frame-buffer size keeping the aspect
ratio: the largest centred window of the target aspect is cropped, then resized with
``cv2.INTER_AREA``. A 640 x 480 camera thus loses 64 columns each side and is not scaled; a
1280 x 720 one is cropped to 768 x 720 and scaled by 2/3. Files and folders are read as stored.

A failed read on a camera is retried ``retries`` times with exponential backoff; then, with
``reconnect``, the device is released and opened again (counted in :attr:`SourceStats`).
"""

from __future__ import annotations

import glob as _glob
import math
import os
import queue
import re
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from .._validate import check_image
from ..extraction.logtable import to_gray
from ..recognition.recognizer import Recognition, Recognizer
from .files import ImageFileError, read_image

FRAME_SIZE = (512, 480)
"""The thesis's frame buffer, (width, height) pixels (§3.3.2)."""
MAX_DEVICE_INDEX = 4095
"""Largest V4L2 device index accepted (/dev/video4095)."""

IMAGE_SUFFIXES = frozenset(
    {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm", ".pnm", ".webp"}
)
"""File name endings a folder source reads as images (case-insensitive)."""

_GRAY8 = ("GREY", "YUYV")
_GRAY10 = ("Y10 ", "Y16 ")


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


def open_source(
    spec: int | str | os.PathLike,
    size: tuple[int, int] = FRAME_SIZE,
    bits: int = 8,
    *,
    retries: int = 5,
    backoff: float = 0.05,
    reconnect: bool = True,
    on_drop: Callable[[Dropped], None] | None = None,
    capture_factory: CaptureFactory | None = None,
    sleep: Callable[[float], None] = time.sleep,
) -> Source:
    """Open a camera, a video file, a folder or glob of images as a source of gray frames.

    Parameters
    ----------
    spec : int, str or path
        A device index (``0`` or ``"0"``) or ``/dev/videoN``; a video file; a folder of images;
        a glob pattern of images; an image file.
    size : (int, int)
        Frame-buffer (width, height), pixels, of camera frames (thesis 512 x 480). Camera frames
        are centre-cropped to this aspect, then resized; files and folders are read as stored.
    bits : int
        8 (uint8 frames) or 10 (uint16 frames 0..1023, for a 10-bit log table).
    retries : int
        Camera reads, and reopenings, tried again after a failure before giving up, >= 0.
    backoff : float
        Seconds before the first retry; doubled on each further retry, at most 2 s.
    reconnect : bool
        After ``retries`` failed reads, release the camera and open it again (else raise).
    on_drop : callable, optional
        Called with each :class:`Dropped` as it is found.
    capture_factory : callable, optional
        Builds the capture object, ``factory(target, api)``; ``cv2.VideoCapture`` by default.
        A stand-in lets tests play a camera.
    sleep : callable
        Waits the backoff, seconds (``time.sleep``).

    Returns
    -------
    Source

    Raises
    ------
    SourceError
        Missing, busy or inaccessible device; missing file or folder; a file that is not a
        video; a folder without images; a camera whose modes do not give ``bits``.
    ValueError
        ``size``, ``bits``, ``retries`` or ``backoff`` out of range.

    Examples
    --------
    >>> with open_source("run/*.png") as frames:               # doctest: +SKIP
    ...     for frame in frames:
    ...         result = recognizer.recognize(frame.image)
    """
    size = _check_size(size)
    if bits not in (8, 10):
        raise ValueError(f"The parameter `bits` must be 8 or 10, got {bits!r}")
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise ValueError(f"The parameter `retries` must be an integer >= 0, got {retries!r}")
    if not (isinstance(backoff, (int, float)) and math.isfinite(backoff) and backoff >= 0):
        raise ValueError(f"The parameter `backoff` must be seconds >= 0, got {backoff!r}")
    factory = capture_factory if capture_factory is not None else cv2.VideoCapture
    options = dict(on_drop=on_drop, bits=bits)
    device = _device_path(spec)
    if device is not None:
        return DeviceSource(
            device,
            size,
            factory=factory,
            retries=retries,
            backoff=backoff,
            reconnect=reconnect,
            sleep=sleep,
            **options,
        )
    text = os.fspath(spec)
    path = Path(text)
    if path.is_dir():
        files = [p for p in path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file()]
        if not files:
            raise SourceError(
                text, "folder holds no images (" + ", ".join(sorted(IMAGE_SUFFIXES)) + ")"
            )
        return ImageSource(text, sorted(files, key=natural_key), **options)
    if _glob.has_magic(text):
        files = [Path(p) for p in _glob.glob(text) if Path(p).is_file()]
        if not files:
            raise SourceError(text, "the pattern matches no files")
        return ImageSource(text, sorted(files, key=natural_key), **options)
    if not path.exists():
        raise SourceError(text, "no such file, folder or device")
    if path.suffix.lower() in IMAGE_SUFFIXES:
        return ImageSource(text, [path], **options)
    return VideoSource(text, factory=factory, **options)


def list_images(spec: str | os.PathLike | Sequence[str | os.PathLike]) -> list[str]:
    """The image files of a folder, a glob pattern or a list of paths, in natural order.

    A folder gives its files ending in :data:`IMAGE_SUFFIXES`; a pattern gives every file it
    matches; a list is returned as given (as strings).

    Raises
    ------
    SourceError
        A missing folder or file, or a folder or pattern without images.
    """
    if not isinstance(spec, (str, os.PathLike)):
        return [os.fspath(p) for p in spec]
    source = open_source(spec)
    if not isinstance(source, ImageSource):
        source.close()
        raise SourceError(os.fspath(spec), "not a folder, a glob pattern or an image file")
    return [str(p) for p in source.files]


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
    return _check_size((int(match[1]), int(match[2])))


def natural_key(path: str | os.PathLike) -> tuple:
    """Sort key of a file name in natural order: digit runs compare as numbers (``f2 < f10``)."""
    parts = re.split(r"(\d+)", os.fspath(path))
    return tuple((0, int(p), p) if p.isdigit() else (1, 0, p.casefold()) for p in parts)


def read_image_file(path: str | os.PathLike, bits: int = 8) -> np.ndarray:
    """Read an image file as a gray frame: uint8, or uint16 0..1023 for ``bits=10``.

    Colour images are converted to gray (:func:`~vislandmark.logtable.to_gray`).

    Raises
    ------
    SourceError
        The file is missing, empty, corrupt or of an unknown format, or its depth does not
        suit ``bits``.
    """
    name = os.fspath(path)
    try:
        image = read_image(name)
    except ImageFileError as exc:
        raise SourceError(name, exc.reason) from None
    return _check_depth(name, image, bits)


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


class ImageSource(Source):
    """Image files in a fixed order; an unreadable file is dropped with its index."""

    kind = "images"

    def __init__(self, name: str, files: Sequence[Path], *, bits: int, on_drop) -> None:
        super().__init__(name, bits=bits, on_drop=on_drop)
        self.files = list(files)
        self.total = len(self.files)

    def _frames(self) -> Iterator[CapturedFrame]:
        for index, path in enumerate(self.files):
            if self._closed:
                return
            try:
                image = read_image_file(path, self.bits)
            except SourceError as exc:
                self._drop(index, str(exc))
                continue
            yield CapturedFrame(index, self._since_open(), image, str(path))


class VideoSource(Source):
    """A video file through OpenCV's FFmpeg backend.

    A frame that fails to decode is dropped with its index; when decoding stops before the
    frame count the container declares, the unread end is dropped as one entry.
    """

    kind = "video"

    def __init__(self, name: str, *, factory: CaptureFactory, bits: int, on_drop) -> None:
        super().__init__(name, bits=bits, on_drop=on_drop)
        self._cap = factory(name, cv2.CAP_FFMPEG)
        if not self._cap.isOpened():
            self._cap.release()
            raise SourceError(name, "not a readable video (unknown format, or corrupt)")
        count = int(self._cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
        fps = float(self._cap.get(cv2.CAP_PROP_FPS) or 0.0)
        self.total = count if count > 0 else None
        self.fps = fps if fps > 0 and math.isfinite(fps) else None
        if bits == 10:
            self._cap.set(cv2.CAP_PROP_CONVERT_RGB, 0)

    def close(self) -> None:
        if not self._closed:
            self._cap.release()
        super().close()

    def _frames(self) -> Iterator[CapturedFrame]:
        index = 0
        while not self._closed:
            ok, image = self._cap.read()
            if not ok or image is None:
                # FFmpeg skips a damaged packet on the next read; a file that is cut stays put.
                ok, image = self._cap.read()
                if ok and image is not None:
                    after = int(self._cap.get(cv2.CAP_PROP_POS_FRAMES))
                    skipped = max(after - 1 - index, 1)
                    self._drop(index, "frame failed to decode", skipped)
                    index += skipped
                else:
                    if self.total is not None and index < self.total:
                        self._drop(
                            index,
                            f"frames {index}..{self.total - 1} could not be decoded: the file "
                            f"ends or is damaged after frame {index - 1} of the {self.total} "
                            "it declares",
                            self.total - index,
                        )
                    return
            if image.ndim == 3:
                image = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
            image = _check_depth(self.name, image, self.bits)
            seconds = float(self._cap.get(cv2.CAP_PROP_POS_MSEC)) / 1000.0
            if not math.isfinite(seconds) or (seconds <= 0 and index and self.fps):
                seconds = index / self.fps if self.fps else self._since_open()
            yield CapturedFrame(index, seconds, image, self.name)
            index += 1


class DeviceSource(Source):
    """A V4L2 camera through ``cv2.VideoCapture`` (see the module notes).

    Attributes
    ----------
    mode : (int, int, str)
        Width, height (pixels) and fourcc the driver accepted.
    """

    kind = "device"

    def __init__(
        self,
        device: str | int,
        size: tuple[int, int],
        *,
        factory: CaptureFactory,
        bits: int,
        on_drop,
        retries: int,
        backoff: float,
        reconnect: bool,
        sleep,
    ) -> None:
        self._target = device
        name = device if isinstance(device, str) else f"/dev/video{device}"
        super().__init__(name, bits=bits, on_drop=on_drop)
        self.size = size
        self.mode: tuple[int, int, str] = (0, 0, "")
        self._factory = factory
        self._retries = retries
        self._backoff = backoff
        self._reconnect = reconnect
        self._sleep = sleep
        self._cap = None
        self._open()
        self._first = self._read_with_retries(opening=True)

    def close(self) -> None:
        if self._cap is not None:
            self._cap.release()
            self._cap = None
        super().close()

    def _open(self) -> None:
        cap = self._factory(self._target, cv2.CAP_V4L2)
        if not cap.isOpened():
            cap.release()
            raise SourceError(self.name, _device_trouble(self.name))
        wanted = _GRAY10 if self.bits == 10 else _GRAY8
        for fourcc in wanted:
            cap.set(cv2.CAP_PROP_FOURCC, cv2.VideoWriter_fourcc(*fourcc))
            if _fourcc_text(cap.get(cv2.CAP_PROP_FOURCC)) == fourcc:
                break
        cap.set(cv2.CAP_PROP_FRAME_WIDTH, self.size[0])
        cap.set(cv2.CAP_PROP_FRAME_HEIGHT, self.size[1])
        fourcc = _fourcc_text(cap.get(cv2.CAP_PROP_FOURCC))
        if self.bits == 10 and fourcc not in _GRAY10:
            cap.release()
            raise SourceError(
                self.name,
                f"10-bit frames need a Y10 or Y16 mode, the device gives {fourcc.strip() or '?'} "
                "(v4l2-ctl --list-formats-ext lists its modes)",
            )
        if fourcc in _GRAY8 + _GRAY10:
            cap.set(cv2.CAP_PROP_CONVERT_RGB, 0)
        width = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        height = int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
        self.mode = (width, height, fourcc.strip())
        self.fps = fps if fps > 0 and math.isfinite(fps) else None
        self._cap = cap

    def _read_with_retries(self, *, opening: bool = False) -> np.ndarray:
        failures = 0
        while True:
            ok, image = self._cap.read()
            if ok and image is not None and image.size:
                return image
            if failures < self._retries:
                self._counts["retries"] += 1
                self._sleep(min(self._backoff * 2**failures, 2.0))
                failures += 1
                continue
            if opening:
                self.close()
                raise SourceError(
                    self.name,
                    f"opened but gave no frame in {failures + 1} reads (busy: in use by another "
                    f"program? 'fuser {self.name}' names it; or no signal)",
                )
            if not self._reconnect:
                self.close()
                raise SourceError(self.name, f"read failed {failures + 1} times in a row")
            self._reopen()
            failures = 0

    def _reopen(self) -> None:
        self._cap.release()
        self._cap = None
        self._counts["reconnects"] += 1
        for attempt in range(self._retries + 1):
            self._sleep(min(self._backoff * 2**attempt, 2.0))
            try:
                self._open()
                return
            except SourceError as exc:
                cause = exc.cause
        self._closed = True
        raise SourceError(
            self.name, f"lost, and {self._retries + 1} attempts to open it again failed ({cause})"
        )

    def _frames(self) -> Iterator[CapturedFrame]:
        index = 0
        raw = self._first
        self._first = None
        while not self._closed:
            if raw is None:
                raw = self._read_with_retries()
            stamp = self._since_open()
            try:
                image = device_frame(raw, self.mode[2], self.bits, self.size, self.mode[:2])
            except ValueError as exc:
                self._drop(index, str(exc))
            else:
                yield CapturedFrame(index, stamp, image, self.name)
            index += 1
            raw = None


def device_frame(
    raw: np.ndarray,
    fourcc: str,
    bits: int,
    size: tuple[int, int],
    mode: tuple[int, int] | None = None,
) -> np.ndarray:
    """Convert a camera frame to a gray frame of the frame-buffer ``size``.

    Parameters
    ----------
    raw : ndarray
        What ``VideoCapture.read`` gave: gray (H, W) uint8 or uint16; YUYV as (H, W, 2), as
        (H, 2W) or as one raw row of 2HW bytes; MJPG as one raw row; or BGR (H, W, 3).
    fourcc : str
        The mode's pixel format (``GREY``, ``YUYV``, ``Y10``, ``Y16``, ``MJPG``...).
    bits : int
        8 or 10: the depth of the frame returned.
    size : (int, int)
        (width, height) of the frame returned, pixels.
    mode : (int, int), optional
        (width, height) of the camera mode, pixels: the layout of a raw row.

    Returns
    -------
    ndarray, shape (height, width)
        uint8 for 8 bits, uint16 0..1023 for 10 bits; centre-cropped to the aspect of ``size``,
        then resized with ``cv2.INTER_AREA``.

    Raises
    ------
    ValueError
        A frame whose layout does not fit the format (a partial or damaged frame), or an 8-bit
        frame where 10 bits were asked for.

    Examples
    --------
    >>> yuyv = np.zeros((480, 640, 2), np.uint8); yuyv[..., 0] = 7
    >>> f = device_frame(yuyv, "YUYV", 8, (512, 480)); f.shape, int(f.max())
    ((480, 512), 7)
    """
    fourcc = fourcc.strip()
    gray = _to_gray(raw, fourcc, mode)
    if gray.dtype == np.uint16:
        readings = gray >> 6 if fourcc == "Y16" else np.minimum(gray, 1023)
        gray = readings.astype(np.uint16) if bits == 10 else (readings >> 2).astype(np.uint8)
    elif bits == 10:
        raise ValueError(f"8-bit {fourcc or '?'} frame where 10-bit readings were asked for")
    return fit_frame(gray, size)


def fit_frame(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Centre-crop ``image`` to the aspect of ``size`` (width, height), then resize to it.

    The largest centred window of the target aspect is kept (no distortion, no padding); it is
    resized with ``cv2.INTER_AREA`` only when its size differs.

    Raises
    ------
    TypeError, ValueError
        ``image`` is not a non-empty gray or colour uint8/uint16 array, or ``size`` is not two
        integers in 16..8000.
    """
    if isinstance(image, np.ndarray) and image.ndim == 3 and image.shape[2] in (3, 4):
        check_image(image[:, :, 0], "image")
    else:
        check_image(image, "image")
    width, height = _check_size(size)
    h, w = image.shape[:2]
    if (w, h) == (width, height):
        return image
    if w * height > h * width:
        crop_w, crop_h = max(1, round(h * width / height)), h
    else:
        crop_w, crop_h = w, max(1, round(w * height / width))
    x0, y0 = (w - crop_w) // 2, (h - crop_h) // 2
    window = image[y0 : y0 + crop_h, x0 : x0 + crop_w]
    if (crop_w, crop_h) == (width, height):
        return np.ascontiguousarray(window)
    return cv2.resize(window, (width, height), interpolation=cv2.INTER_AREA)


# ---------------------------------------------------------------------------------------------
# Watching


@dataclass(frozen=True)
class WatchSummary:
    """What :func:`watch` did.

    Attributes
    ----------
    source : str
        The source's name.
    frames : int
        Frames yielded by the source.
    processed : int
        Frames recognised (every ``every``-th).
    detections : dict
        Detections per target name, over the processed frames.
    elapsed_s : float
        Seconds from the first read to the end.
    fps : float
        ``frames / elapsed_s``, frames per second.
    dropped : tuple of Dropped
        Frames the source could not give, with the reason.
    stats : SourceStats
        The source's counters at the end.
    interrupted : bool
        Ended by Ctrl-C (KeyboardInterrupt).
    error : str or None
        Why the source stopped early (a camera lost for good), else None.
    """

    source: str
    frames: int
    processed: int
    detections: dict[str, int]
    elapsed_s: float
    fps: float
    dropped: tuple[Dropped, ...] = ()
    stats: SourceStats = field(default_factory=SourceStats)
    interrupted: bool = False
    error: str | None = None

    @property
    def corrupt(self) -> int:
        """Frames dropped."""
        return sum(d.count for d in self.dropped)

    def to_json(self) -> dict:
        """The summary as a JSON object."""
        return {
            "source": self.source,
            "frames": self.frames,
            "processed": self.processed,
            "detections": dict(self.detections),
            "elapsed_s": round(self.elapsed_s, 3),
            "fps": round(self.fps, 2),
            "dropped": [
                {"index": d.index, "count": d.count, "reason": d.reason} for d in self.dropped
            ],
            "retries": self.stats.retries,
            "reconnects": self.stats.reconnects,
            "interrupted": self.interrupted,
            "error": self.error,
        }

    def format(self) -> str:
        """A few readable lines."""
        found = ", ".join(f"{k} {v}" for k, v in sorted(self.detections.items())) or "none"
        lines = [
            f"{self.source}: {self.frames} frames, {self.processed} recognised in "
            f"{self.elapsed_s:.2f} s ({self.fps:.1f} frames/s); detections: {found}"
        ]
        if self.stats.retries or self.stats.reconnects:
            lines.append(
                f"  {self.stats.retries} reads retried, {self.stats.reconnects} reconnects"
            )
        for d in self.dropped:
            lines.append(
                f"  dropped frame {d.index}"
                + (f" (+{d.count - 1})" if d.count > 1 else "")
                + f": {d.reason}"
            )
        if self.interrupted:
            lines.append("  interrupted")
        if self.error:
            lines.append(f"  stopped: {self.error}")
        return "\n".join(lines)


def watch(
    source: Source | int | str | os.PathLike,
    recognizer: Recognizer,
    *,
    every: int = 1,
    max_frames: int | None = None,
    on_result: Callable[[CapturedFrame, Recognition, float], None] | None = None,
    progress: bool | None = None,
    stream=None,
    prefetch: int = 2,
) -> WatchSummary:
    """Recognise the frames of a source as they come; Ctrl-C ends with the summary.

    Parameters
    ----------
    source : Source, or a spec for :func:`open_source`
        A spec is opened (with the recognizer table's depth) and closed here; a ``Source`` is
        consumed and closed.
    recognizer : Recognizer
        What to look for.
    every : int
        Recognise frames whose index is a multiple of ``every`` (1: all), >= 1.
    max_frames : int, optional
        Stop after this many frames from the source.
    on_result : callable, optional
        ``on_result(frame, recognition, elapsed_ms)`` after each recognised frame.
    progress : bool, optional
        A text bar on ``stream`` for sources of known length; None: only when ``stream`` is a
        terminal.
    stream : file, optional
        Where the bar goes (``sys.stderr``).
    prefetch : int
        Frames read ahead by a background thread, so that decoding (or the camera's wait)
        overlaps recognition; 0 reads in the calling thread. At the end or on Ctrl-C the read
        ahead frames (at most ``prefetch``) are discarded.

    Returns
    -------
    WatchSummary
    """
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise ValueError(f"The parameter `every` must be an integer >= 1, got {every!r}")
    if max_frames is not None and (
        isinstance(max_frames, bool) or not isinstance(max_frames, int) or max_frames < 0
    ):
        raise ValueError(f"The parameter `max_frames` must be an integer >= 0, got {max_frames!r}")
    if isinstance(prefetch, bool) or not isinstance(prefetch, int) or prefetch < 0:
        raise ValueError(f"The parameter `prefetch` must be an integer >= 0, got {prefetch!r}")
    if not isinstance(recognizer, Recognizer):
        raise TypeError(
            f"The parameter `recognizer` must be a Recognizer, got {type(recognizer).__name__}"
        )
    if not isinstance(source, Source):
        source = open_source(source, bits=recognizer.table.bits)
    total = source.total if max_frames is None else min(source.total or max_frames, max_frames)
    bar = ProgressBar(
        total, label=Path(source.name).name or source.name, enabled=progress, stream=stream
    )
    frames = processed = 0
    detections: dict[str, int] = {}
    interrupted, error = False, None
    start = time.perf_counter()
    try:
        with source:
            stream_of = source if not prefetch else _read_ahead(source, prefetch, max_frames)
            for frame in stream_of:
                if max_frames is not None and frames >= max_frames:
                    break
                frames += 1
                if frame.index % every == 0:
                    tick = time.perf_counter()
                    result = recognizer.recognize(frame.image)
                    elapsed_ms = (time.perf_counter() - tick) * 1000.0
                    processed += 1
                    for d in result.detections:
                        detections[d.target] = detections.get(d.target, 0) + 1
                    if on_result is not None:
                        on_result(frame, result, elapsed_ms)
                bar.update(frame.index + 1 if max_frames is None else frames)
    except KeyboardInterrupt:
        interrupted = True
    except SourceError as exc:
        error = str(exc)
    finally:
        bar.close()
    elapsed = time.perf_counter() - start
    return WatchSummary(
        source=source.name,
        frames=frames,
        processed=processed,
        detections=detections,
        elapsed_s=elapsed,
        fps=frames / elapsed if elapsed > 0 else 0.0,
        dropped=tuple(source.dropped),
        stats=source.stats,
        interrupted=interrupted,
        error=error,
    )


def _read_ahead(source: Source, depth: int, limit: int | None) -> Iterator[CapturedFrame]:
    """The frames of ``source`` read by a background thread, ``depth`` ahead of the consumer."""
    frames: queue.Queue = queue.Queue(maxsize=depth)
    stop = threading.Event()
    end = object()

    def put(item) -> bool:
        while not stop.is_set():
            try:
                frames.put(item, timeout=0.05)
                return True
            except queue.Full:
                continue
        return False

    def reader() -> None:
        try:
            for count, frame in enumerate(source, start=1):
                if not put(frame) or (limit is not None and count >= limit):
                    break
            put((end, None))
        except BaseException as exc:  # handed to the consumer, which raises it
            put((end, exc))

    thread = threading.Thread(target=reader, name=f"read {source.name}", daemon=True)
    thread.start()
    try:
        while True:
            item = frames.get()
            if isinstance(item, tuple) and item[0] is end:
                if item[1] is not None:
                    raise item[1]
                return
            yield item
    finally:
        stop.set()
        thread.join()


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


# ---------------------------------------------------------------------------------------------
# Helpers


def _check_size(size) -> tuple[int, int]:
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


def _device_path(spec) -> str | int | None:
    if isinstance(spec, bool):
        raise TypeError("The parameter `spec` must be a device index, a path or a pattern")
    if isinstance(spec, int):
        if not 0 <= spec <= MAX_DEVICE_INDEX:
            raise ValueError(
                f"The parameter `spec` must be a device index from 0 to {MAX_DEVICE_INDEX}, "
                f"got {spec}"
            )
        return spec
    if not isinstance(spec, (str, os.PathLike)):
        raise TypeError(
            "The parameter `spec` must be a device index, a path or a pattern, got "
            f"{type(spec).__name__}"
        )
    text = os.fspath(spec)
    if re.fullmatch(r"[0-9]+", text):
        if len(text) > 6 or int(text) > MAX_DEVICE_INDEX:
            raise ValueError(
                f"{text}: a device index must be from 0 to {MAX_DEVICE_INDEX} (/dev/video0 ..)"
            )
        return int(text)
    if re.fullmatch(r"/dev/video\d+", text):
        return text
    return None


def _device_trouble(name: str) -> str:
    if not os.path.exists(name):
        return "no such device (is the camera connected? 'v4l2-ctl --list-devices' lists them)"
    if not os.access(name, os.R_OK | os.W_OK):
        return (
            "permission denied (the user needs read and write access: add it to the device's "
            "group, usually 'video')"
        )
    return (
        "could not be opened (busy: in use by another program? 'fuser "
        f"{name}' names it; or not a video capture device)"
    )


def _fourcc_text(value: float) -> str:
    code = int(value) & 0xFFFFFFFF
    return "".join(chr((code >> (8 * i)) & 0xFF) for i in range(4)) if code else ""


def _to_gray(raw: np.ndarray, fourcc: str, mode: tuple[int, int] | None) -> np.ndarray:
    if raw.ndim == 2 and raw.shape[0] == 1 and raw.dtype == np.uint8 and raw.shape[1] > 1:
        if fourcc in ("MJPG", "JPEG"):
            image = cv2.imdecode(raw, cv2.IMREAD_GRAYSCALE)
            if image is None:
                raise ValueError(f"{fourcc} frame does not decode")
            return image
        width, height = mode or (0, 0)
        per_pixel = {"YUYV": 2, "GREY": 1}.get(fourcc, 0)
        if not per_pixel or raw.size != width * height * per_pixel:
            raise ValueError(
                f"raw {fourcc or '?'} frame of {raw.size} bytes does not fit the mode "
                f"{width} x {height}"
            )
        return np.ascontiguousarray(raw.reshape(height, width * per_pixel)[:, ::per_pixel])
    if raw.ndim == 3 and raw.shape[2] == 2 and raw.dtype == np.uint8:
        return np.ascontiguousarray(raw[:, :, 0])
    if raw.ndim == 3 and raw.shape[2] in (3, 4):
        return to_gray(raw)
    if raw.ndim == 2 and raw.dtype in (np.uint8, np.uint16):
        if fourcc == "YUYV" and raw.dtype == np.uint8:
            return np.ascontiguousarray(raw[:, ::2])
        return raw
    raise ValueError(f"{fourcc or '?'} frame of shape {raw.shape} and dtype {raw.dtype.name}")


def _check_depth(name: str, image: np.ndarray, bits: int) -> np.ndarray:
    if bits == 8 and image.dtype != np.uint8:
        raise SourceError(
            name, f"{image.dtype.name} image where 8-bit readings were asked for (use bits=10)"
        )
    if bits == 10:
        if image.dtype != np.uint16:
            raise SourceError(
                name, f"{image.dtype.name} image where 10-bit readings were asked for"
            )
        if image.size and int(image.max()) > 1023:
            raise SourceError(name, f"reading {int(image.max())} above 1023 in a 10-bit image")
    return image
