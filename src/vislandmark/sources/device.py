"""Cameras: a V4L2 device through ``cv2.VideoCapture``, its frames fitted to the frame buffer.

The thesis grabbed 512 x 480 8-bit frames from a Pulnix TM-450 through a Matrox board (§3.3.2).
A :class:`DeviceSource` gives the same kind of frame from a camera of today.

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
driver accepted (:attr:`DeviceSource.mode`):

* ``CAP_PROP_FOURCC``: ``GREY`` then ``YUYV`` for 8 bits; ``Y10`` then ``Y16`` for 10 bits;
* ``CAP_PROP_FRAME_WIDTH`` / ``CAP_PROP_FRAME_HEIGHT``: the size; V4L2 drivers answer with
  their nearest supported mode;
* ``CAP_PROP_CONVERT_RGB`` = 0: raw frames, so gray and 16-bit data reach us unconverted
  (the FFmpeg and GStreamer backends call this ``CAP_PROP_FORMAT`` = -1).

Each frame is then converted to gray (the Y plane of YUYV; ``Y16`` readings shifted right by 6
to 0..1023; BGR through ``cv2.cvtColor``) and fitted to the frame-buffer size keeping the aspect
ratio: the largest centred window of the target aspect is cropped, then resized with
``cv2.INTER_AREA``. A 640 x 480 camera thus loses 64 columns each side and is not scaled; a
1280 x 720 one is cropped to 768 x 720 and scaled by 2/3.

A failed read on a camera is retried ``retries`` times with exponential backoff; then, with
``reconnect``, the device is released and opened again (counted in :attr:`SourceStats`).
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Iterator

import cv2
import numpy as np

from .._gray import to_gray
from .._validate import check_image
from .files import quiet_opencv
from .frames import CapturedFrame, CaptureFactory, Source, SourceError, check_size

MAX_DEVICE_INDEX = 4095
"""Largest V4L2 device index accepted (/dev/video4095)."""

_GRAY8 = ("GREY", "YUYV")
_GRAY10 = ("Y10 ", "Y16 ")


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
        with quiet_opencv():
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
    width, height = check_size(size)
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


def device_path(spec) -> str | int | None:
    """The camera ``spec`` names: a device index, a ``/dev/videoN`` path; None if no camera.

    Raises
    ------
    TypeError
        ``spec`` is not an integer, a string or a path.
    ValueError
        A device index outside 0..:data:`MAX_DEVICE_INDEX`.
    """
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
