"""Reading image files as gray frames, with errors that name the file."""

from __future__ import annotations

import os

import cv2
import numpy as np

from .extraction.logtable import to_gray


class ImageFileError(ValueError):
    """An image file that cannot be used; ``path`` and ``reason`` say which and why."""

    def __init__(self, path: str, reason: str) -> None:
        super().__init__(f"{path}: {reason}")
        self.path, self.reason = path, reason


def read_gray(path: str | os.PathLike, bits: int | None = None) -> np.ndarray:
    """Read an image file as a 2-D gray frame (colour converted by :func:`to_gray`).

    Parameters
    ----------
    path : str or path
        A PNG, JPEG, TIFF, ... file.
    bits : {8, 10} or None
        8 requires a uint8 image; 10 a 16-bit image with readings up to 1023; None takes
        either.

    Returns
    -------
    ndarray of uint8 or uint16, shape (H, W)

    Raises
    ------
    ImageFileError
        The file is missing, a directory, unreadable, empty, corrupt or of an unknown format,
        or of another depth than ``bits``.
    """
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
    if bits == 8 and image.dtype != np.uint8:
        raise ImageFileError(
            name,
            f"{image.dtype.name} image, but an 8-bit (uint8) one is "
            "needed; give a 10-bit table for 16-bit images",
        )
    if bits == 10:
        if image.dtype != np.uint16:
            raise ImageFileError(
                name, f"{image.dtype.name} image, but a 10-bit table needs 16-bit images"
            )
        if int(image.max()) > 1023:
            raise ImageFileError(name, f"reading {int(image.max())} is above 1023 (10-bit)")
    return image
