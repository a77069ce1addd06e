"""Image files and video files as gray frames: the one image reader, folders, videos.

:func:`read_image` is how the package reads an image file, whatever asks for it (a folder
source, the batch, the calibrations, the command line): gray, 8-bit (uint8) or 10-bit (uint16
readings 0..1023), with an error naming the file and what is wrong with it.

A folder or a glob pattern is read in natural order (``f2`` before ``f10``, :func:`natural_key`);
a video file through OpenCV's FFmpeg backend. Files are read as stored (no cropping, no
resizing).
"""

from __future__ import annotations

import contextlib
import glob
import math
import os
import re
import struct
from collections.abc import Iterator, Sequence
from pathlib import Path

import cv2
import numpy as np

from .._gray import to_gray
from .._validate import MAX_PIXELS
from .frames import CapturedFrame, CaptureFactory, Source, SourceError

IMAGE_SUFFIXES = frozenset(
    {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm", ".pnm", ".webp"}
)
"""File name endings a folder source reads as images (case-insensitive)."""


class ImageFileError(ValueError):
    """An image file that cannot be used.

    Attributes
    ----------
    path : str
        The file.
    reason : str
        What is wrong with it (the message without the file's name).
    """

    def __init__(self, path: str, reason: str) -> None:
        super().__init__(f"{path}: {reason}")
        self.path, self.reason = path, reason


def read_image(
    path: str | os.PathLike, *, bits: int | None = None, max_pixels: int = MAX_PIXELS
) -> np.ndarray:
    """Read an image file as a 2-D gray frame.

    Colour images are converted to gray (:func:`~vislandmark.to_gray`;
    an alpha channel is ignored).

    Parameters
    ----------
    path : str or path
        A PNG, JPEG, TIFF, PGM, ... file.
    bits : {8, 10} or None
        8 requires an 8-bit image (uint8 readings 0..255); 10 a 16-bit image holding readings
        0..1023; None takes either.
    max_pixels : int, keyword only
        Largest width x height accepted. PNG, JPEG and BMP files are refused from their header,
        before decoding; other formats after decoding.

    Returns
    -------
    ndarray of uint8 or uint16, shape (H, W)

    Raises
    ------
    ImageFileError
        The file is missing, a directory, unreadable, empty, corrupt or of an unknown format,
        or not of the depth ``bits`` asks for, or larger than ``max_pixels``.
    ValueError
        ``bits`` is not 8, 10 or None; ``max_pixels`` is not a positive integer.
    """
    if bits not in (8, 10, None):
        raise ValueError(f"The parameter `bits` must be 8, 10 or None, got {bits!r}")
    max_pixels = check_max_pixels(max_pixels)
    name = os.fspath(path)
    try:
        if os.path.isdir(name):
            raise ImageFileError(name, "is a directory, expected an image file")
        if not os.path.exists(name):
            raise ImageFileError(name, "no such file")
        data = np.fromfile(name, dtype=np.uint8)
    except PermissionError:
        raise ImageFileError(name, "permission denied") from None
    except OSError as exc:
        raise ImageFileError(name, f"cannot be read ({exc.strerror or exc})") from None
    size = encoded_size(data[:65536].tobytes())
    if size is not None and size[0] * size[1] > max_pixels:
        raise ImageFileError(name, too_many_pixels(*size, max_pixels))
    cut = png_problem(data)
    if cut:
        raise ImageFileError(name, cut)
    image = decode(data, cv2.IMREAD_UNCHANGED)
    if image is None:
        raise ImageFileError(name, "not a readable image (corrupt, truncated or unknown format)")
    if image.shape[0] * image.shape[1] > max_pixels:
        raise ImageFileError(name, too_many_pixels(image.shape[1], image.shape[0], max_pixels))
    if image.ndim == 3:
        image = to_gray(image[:, :, :3] if image.shape[2] == 4 else image)
    if image.dtype not in (np.uint8, np.uint16):
        raise ImageFileError(name, f"{image.dtype.name} image; expected 8-bit or 16-bit")
    problem = _depth_problem(image, bits)
    if problem:
        raise ImageFileError(name, problem)
    return image


def check_max_pixels(max_pixels) -> int:
    """``max_pixels`` after checking it is a positive integer."""
    if isinstance(max_pixels, bool) or not isinstance(max_pixels, int) or max_pixels < 1:
        raise ValueError(f"The parameter `max_pixels` must be a positive int, got {max_pixels!r}")
    return max_pixels


def too_many_pixels(width: int, height: int, max_pixels: int) -> str:
    """The reason an image of ``width`` x ``height`` pixels is refused."""
    return (
        f"declares {width}x{height} = {width * height} pixels, more than the limit of "
        f"{max_pixels} (--max-pixels)"
    )


PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def png_problem(data: np.ndarray) -> str:
    """Why encoded data that starts as a PNG is not a whole one; empty if it is whole or not
    a PNG.

    Walks the chunks (length, type, data, CRC) from the signature to ``IEND``, so that a
    truncated file is refused by name before the decoder prints anything of its own.
    """
    raw = memoryview(data.reshape(-1)) if isinstance(data, np.ndarray) else memoryview(data)
    total = raw.nbytes
    if bytes(raw[:8]) != PNG_SIGNATURE:
        return ""
    pos, kind = 8, None
    while pos + 8 <= total:
        length = struct.unpack(">I", raw[pos : pos + 4])[0]
        kind = bytes(raw[pos + 4 : pos + 8]).decode("latin-1")
        if not (kind.isascii() and kind.isalpha()):
            return f"a corrupt PNG: the chunk at byte {pos} has no chunk type"
        end = pos + 12 + length
        if end > total:
            return (
                f"a truncated PNG: it ends inside its {kind} chunk ({total} bytes of the "
                f"{end} it needs)"
            )
        if kind == "IEND":
            return ""
        pos = end
    if kind is None:
        return f"a truncated PNG: it ends inside its first chunk's header ({total} bytes)"
    return f"a truncated PNG: it ends after its {kind} chunk ({total} bytes, no IEND chunk)"


FFMPEG_QUIET = "-8"
"""FFmpeg's log level AV_LOG_QUIET, given to OpenCV's FFmpeg backend through
``OPENCV_FFMPEG_LOGLEVEL`` unless the environment sets one."""


@contextlib.contextmanager
def quiet_opencv() -> Iterator[None]:
    """Hold back OpenCV's own log lines (``[ WARN:0@0.4] global cap.cpp:212 ...``) and FFmpeg's
    (``moov atom not found``) while a file or camera is opened or decoded: the caller says
    what is wrong in one line, naming the file."""
    os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", FFMPEG_QUIET)
    level = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
    try:
        yield
    finally:
        cv2.utils.logging.setLogLevel(level)


def decode(data: np.ndarray, flags: int) -> np.ndarray | None:
    """``cv2.imdecode`` of encoded data, None for empty or undecodable data, with OpenCV's own
    log lines held back (the caller says what is wrong, naming the file)."""
    if not data.size:
        return None
    with quiet_opencv():
        return cv2.imdecode(data, flags)


def encoded_size(head: bytes) -> tuple[int, int] | None:
    """(width, height) in pixels from a PNG, JPEG or BMP header; None for other data, or cut.

    Parameters
    ----------
    head : bytes
        The start of the encoded data (a JPEG's frame header may follow some kilobytes of
        metadata; 64 KiB is plenty).
    """
    if head[:8] == b"\x89PNG\r\n\x1a\n":
        if head[12:16] == b"IHDR" and len(head) >= 24:
            return struct.unpack(">II", head[16:24])
        return None
    if head[:2] == b"BM" and len(head) >= 26:
        width, height = struct.unpack("<ii", head[18:26])
        return abs(width), abs(height)
    if head[:2] != b"\xff\xd8":
        return None
    pos = 2
    while pos + 9 <= len(head):
        if head[pos] != 0xFF:
            return None
        marker = head[pos + 1]
        if marker in (0xD8, 0x01, 0xFF) or 0xD0 <= marker <= 0xD7:
            pos += 1 if marker == 0xFF else 2
            continue
        length = struct.unpack(">H", head[pos + 2 : pos + 4])[0]
        if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC):
            height, width = struct.unpack(">HH", head[pos + 5 : pos + 9])
            return width, height
        pos += 2 + length
    return None


def _depth_problem(image: np.ndarray, bits: int | None) -> str:
    """Why the gray frame ``image`` is not of the depth ``bits`` asks for; empty if it is."""
    if bits == 8 and image.dtype != np.uint8:
        return (
            f"{image.dtype.name} image where 8-bit readings were asked for; a 16-bit image "
            "needs bits=10 (a 10-bit table)"
        )
    if bits == 10:
        if image.dtype != np.uint16:
            return (
                f"{image.dtype.name} image where 10-bit readings were asked for; a 10-bit "
                "table needs 16-bit images"
            )
        if image.size and int(image.max()) > 1023:
            return f"reading {int(image.max())} is above 1023 (10-bit)"
    return ""


def natural_key(path: str | os.PathLike) -> tuple:
    """Sort key of a file name in natural order: digit runs compare as numbers (``f2 < f10``)."""
    parts = re.split(r"(\d+)", os.fspath(path))
    return tuple((0, int(p), p) if p.isdigit() else (1, 0, p.casefold()) for p in parts)


def image_files(spec: str | os.PathLike) -> list[Path] | None:
    """The image files a folder or a glob pattern holds, in natural order; an image file alone.

    Returns
    -------
    list of Path or None
        None when ``spec`` is neither a folder, a pattern nor a file ending in
        :data:`IMAGE_SUFFIXES`.

    Raises
    ------
    SourceError
        A folder without images, or a pattern that matches no file.
    """
    text = os.fspath(spec)
    path = Path(text)
    if path.is_dir():
        files = [p for p in path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file()]
        if not files:
            raise SourceError(
                text, "folder holds no images (" + ", ".join(sorted(IMAGE_SUFFIXES)) + ")"
            )
        return sorted(files, key=natural_key)
    if glob.has_magic(text):
        files = [Path(p) for p in glob.glob(text) if Path(p).is_file()]
        if not files:
            raise SourceError(text, "the pattern matches no files")
        return sorted(files, key=natural_key)
    if path.suffix.lower() in IMAGE_SUFFIXES and path.exists():
        return [path]
    return None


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
    files = image_files(spec)
    if files is None:
        text = os.fspath(spec)
        if not os.path.exists(text):
            raise SourceError(text, "no such file or folder")
        raise SourceError(text, "not a folder, a glob pattern or an image file")
    return [str(p) for p in files]


DECIMAL_STAMP = re.compile(r"\d+\.\d+")
"""A file name (without its suffix) that is a stamp: seconds with a decimal point."""


def stamps_from_names(files: Sequence[str | os.PathLike]) -> tuple[float, ...] | None:
    """The stamps, seconds, that the files' names are (``1700000000.125.png`` is 1700000000.125
    s), when every name is a number of seconds with a decimal point and they increase;
    else None (``0001.png``, a frame's number, is no stamp)."""
    names = [Path(f).stem for f in files]
    if not all(DECIMAL_STAMP.fullmatch(name) for name in names):
        return None
    stamps = tuple(float(name) for name in names)
    if not stamps or any(b <= a for a, b in zip(stamps, stamps[1:])):
        return None
    return stamps


class ImageSource(Source):
    """Image files in a fixed order; an unreadable file is dropped with its index.

    Image files carry no recording time. Frame ``i`` is stamped, with ``fps``, ``i / fps``
    seconds; without it, with the number its file is named (``1700000000.125.png``: seconds)
    when every file of the source is so named (:func:`stamps_from_names`); else with the time
    since the source was opened when it was read.

    Attributes
    ----------
    stamps : tuple of float or None
        Each file's stamp, seconds, when ``fps`` or the names give them; None when the frames
        are stamped with when they are read.
    """

    kind = "images"

    def __init__(
        self,
        name: str,
        files: Sequence[Path],
        *,
        bits: int,
        on_drop,
        max_pixels: int = MAX_PIXELS,
        fps: float | None = None,
    ) -> None:
        super().__init__(name, bits=bits, on_drop=on_drop)
        self.max_pixels = check_max_pixels(max_pixels)
        self.files = list(files)
        self.total = len(self.files)
        if fps is not None and not (isinstance(fps, (int, float)) and 0 < fps < math.inf):
            raise ValueError(f"The parameter `fps` must be frames per second > 0, got {fps!r}")
        self.fps = None if fps is None else float(fps)
        if self.fps is not None:
            self.stamps = tuple(i / self.fps for i in range(self.total))
        else:
            self.stamps = stamps_from_names(self.files)

    def _frames(self) -> Iterator[CapturedFrame]:
        for index, path in enumerate(self.files):
            if self._closed:
                return
            try:
                image = read_image(path, bits=self.bits, max_pixels=self.max_pixels)
            except ImageFileError as exc:
                self._drop(index, str(exc))
                continue
            stamp = self.stamps[index] if self.stamps is not None else self._since_open()
            yield CapturedFrame(index, stamp, image, str(path))


class VideoSource(Source):
    """A video file through OpenCV's FFmpeg backend.

    A frame that fails to decode is dropped with its index; when decoding stops before the
    frame count the container declares, the unread end is dropped as one entry.
    """

    kind = "video"

    def __init__(self, name: str, *, factory: CaptureFactory, bits: int, on_drop) -> None:
        super().__init__(name, bits=bits, on_drop=on_drop)
        with quiet_opencv():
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
            problem = _depth_problem(image, self.bits)
            if problem:
                raise SourceError(self.name, problem)
            seconds = float(self._cap.get(cv2.CAP_PROP_POS_MSEC)) / 1000.0
            if not math.isfinite(seconds) or (seconds <= 0 and index and self.fps):
                seconds = index / self.fps if self.fps else self._since_open()
            yield CapturedFrame(index, seconds, image, self.name)
            index += 1
