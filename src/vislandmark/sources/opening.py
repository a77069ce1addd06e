"""Opening a source from what the user names: a camera, a bag, a video, a folder, a pattern.

:func:`open_source` gives 512 x 480 gray frames, the thesis's frame buffer (§3.3.2), from

* a camera: a device index (``0``, ``"0"``) or a path ``/dev/videoN``, read through
  ``cv2.VideoCapture`` with the V4L2 backend (:mod:`vislandmark.sources.device`);
* a ROS bag (a ``.bag``, ``.mcap`` or ``.db3`` file, or a ROS 2 bag folder), one image topic
  of it, each frame stamped with its header stamp (:mod:`vislandmark.sources.bags`, the
  ``ros`` extra);
* a video file, read through OpenCV's FFmpeg backend;
* a folder of images, or a glob pattern (``"run/*.png"``), in natural order (``f2`` before
  ``f10``); a single image file is a source of one frame.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from pathlib import Path

import cv2

from .bags import BagSource, is_bag
from .device import DeviceSource, device_path
from .files import MAX_PIXELS, ImageSource, VideoSource, check_max_pixels, image_files
from .frames import FRAME_SIZE, CaptureFactory, Dropped, Source, SourceError, check_size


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
    topic: str | None = None,
    max_pixels: int = MAX_PIXELS,
    fps: float | None = None,
) -> Source:
    """Open a camera, a bag, a video file, a folder or glob of images as a source of gray frames.

    Parameters
    ----------
    spec : int, str or path
        A device index (``0`` or ``"0"``) or ``/dev/videoN``; a bag (``.bag``, ``.mcap``,
        ``.db3``, or a folder holding a ROS 2 ``metadata.yaml``); a video file; a folder of
        images; a glob pattern of images; an image file.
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
    topic : str, optional
        A bag's image topic (default: its only ``sensor_msgs/Image`` or ``CompressedImage``
        topic); refused for other sources.
    max_pixels : int
        Image files and bag messages declaring more pixels are dropped before decoding.
    fps : float, optional
        Frames per second of image files, which carry no recording time: frame ``i`` is
        stamped ``i / fps`` seconds (see :class:`ImageSource`); refused for other sources.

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
    size = check_size(size)
    _check_options(bits, retries, backoff)
    max_pixels = check_max_pixels(max_pixels)
    factory = capture_factory if capture_factory is not None else cv2.VideoCapture
    options = dict(on_drop=on_drop, bits=bits)
    if isinstance(spec, (str, os.PathLike)) and is_bag(spec):
        _no_fps(fps, os.fspath(spec))
        return BagSource(spec, topic, max_pixels=max_pixels, on_drop=on_drop)
    if topic is not None:
        raise SourceError(os.fspath(spec), f"not a bag, so it has no topic {topic!r}")
    device = device_path(spec)
    if device is not None:
        _no_fps(fps, str(device))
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
    files = image_files(text)
    if files is not None:
        return ImageSource(text, files, max_pixels=max_pixels, fps=fps, **options)
    if not Path(text).exists():
        raise SourceError(text, "no such file, folder or device")
    _no_fps(fps, text)
    return VideoSource(text, factory=factory, **options)


def _check_options(bits, retries, backoff) -> None:
    """Refuse ``bits``, ``retries`` or ``backoff`` out of range (see :func:`open_source`)."""
    if bits not in (8, 10):
        raise ValueError(f"The parameter `bits` must be 8 or 10, got {bits!r}")
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise ValueError(f"The parameter `retries` must be an integer >= 0, got {retries!r}")
    if not (isinstance(backoff, (int, float)) and math.isfinite(backoff) and backoff >= 0):
        raise ValueError(f"The parameter `backoff` must be seconds >= 0, got {backoff!r}")


def _no_fps(fps, name: str) -> None:
    """Refuse ``fps`` for a source with stamps of its own (a bag, a camera, a video)."""
    if fps is not None:
        raise SourceError(name, "fps is for image files, which carry no stamps; it has its own")
