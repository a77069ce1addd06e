"""Image files as gray frames: :func:`vislandmark.sources.read_image` under its older name."""

from __future__ import annotations

import os

import numpy as np

from .sources.files import ImageFileError, read_image

__all__ = ["ImageFileError", "read_gray"]


def read_gray(path: str | os.PathLike, bits: int | None = None) -> np.ndarray:
    """:func:`vislandmark.sources.read_image` with ``bits`` also by position."""
    return read_image(path, bits=bits)
