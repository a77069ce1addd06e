"""Image files and video files as gray frames: the one image reader, folders, videos.

:func:`read_image` is how the package reads an image file, whatever asks for it (a folder
source, the batch, the calibrations, the command line): gray, 8-bit (uint8) or 10-bit (uint16
readings 0..1023), with an error naming the file and what is wrong with it.
"""

from __future__ import annotations

import os

import cv2
import numpy as np

from ..extraction.logtable import to_gray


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


def read_image(path: str | os.PathLike, *, bits: int | None = None) -> np.ndarray:
    """Read an image file as a 2-D gray frame.

    Colour images are converted to gray (:func:`~vislandmark.extraction.logtable.to_gray`;
    an alpha channel is ignored).

    Parameters
    ----------
    path : str or path
        A PNG, JPEG, TIFF, PGM, ... file.
    bits : {8, 10} or None
        8 requires an 8-bit image (uint8 readings 0..255); 10 a 16-bit image holding readings
        0..1023; None takes either.

    Returns
    -------
    ndarray of uint8 or uint16, shape (H, W)

    Raises
    ------
    ImageFileError
        The file is missing, a directory, unreadable, empty, corrupt or of an unknown format,
        or not of the depth ``bits`` asks for.
    ValueError
        ``bits`` is not 8, 10 or None.
    """
    if bits not in (8, 10, None):
        raise ValueError(f"The parameter `bits` must be 8, 10 or None, got {bits!r}")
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
    image = cv2.imdecode(data, cv2.IMREAD_UNCHANGED) if data.size else None
    if image is None:
        raise ImageFileError(name, "not a readable image (corrupt, truncated or unknown format)")
    if image.ndim == 3:
        image = to_gray(image[:, :, :3] if image.shape[2] == 4 else image)
    if image.dtype not in (np.uint8, np.uint16):
        raise ImageFileError(name, f"{image.dtype.name} image; expected 8-bit or 16-bit")
    problem = depth_problem(image, bits)
    if problem:
        raise ImageFileError(name, problem)
    return image


def depth_problem(image: np.ndarray, bits: int | None) -> str:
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
