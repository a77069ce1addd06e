"""The inputs the calibrations share: image names, a series of frames, apertures, areas."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .._validate import check_box, check_choice, check_image
from ..sources.files import read_image


def image_names(names: Sequence[str] | None, n: int) -> list[str]:
    """``names`` as ``n`` strings; None gives "image 0", "image 1", ..."""
    if names is None:
        return [f"image {i}" for i in range(n)]
    names = [str(s) for s in names]
    if len(names) != n:
        raise ValueError(f"The parameter `names` has {len(names)} names for {n} images")
    return names


def check_series(images, bits: int, names) -> tuple[np.ndarray, list[str]]:
    """The series stacked, shape (N, H, W), and its names, after checking it (at least 3 frames,
    one shape, the depth of ``bits``)."""
    if isinstance(images, np.ndarray) and images.ndim == 3:
        images = list(images)
    try:
        n = len(images)
    except TypeError:
        raise TypeError(
            f"The parameter `images` must be a sequence of images, got {type(images).__name__}"
        ) from None
    if n < 3:
        raise ValueError(
            f"The parameter `images` has {n} image{'s' * (n != 1)}; a series needs at least 3"
        )
    names = image_names(names, n)
    dtype = np.uint8 if bits == 8 else np.uint16
    first = None
    for im, nm in zip(images, names):
        im = check_image(im, nm, dtypes=(dtype,))
        if first is None:
            first = im.shape
        elif im.shape != first:
            raise ValueError(
                f"{nm}: shape {im.shape}, the first image has {first}; a series is of one scene "
                "from one place"
            )
        if bits == 10 and int(im.max()) > 1023:
            raise ValueError(f"{nm}: reading {int(im.max())} is above 1023 (10-bit)")
    return np.stack(images), names


def check_apertures(apertures, n: int) -> np.ndarray:
    """log10 of the relative light of each aperture index, (1 / index)² (eq. 4-2)."""
    try:
        a = np.asarray(apertures, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(
            f"The parameter `apertures` must be numbers (aperture indexes), got {apertures!r}"
        ) from None
    if a.ndim != 1 or a.size != n:
        raise ValueError(f"The parameter `apertures` has {a.size} values for {n} images")
    bad = np.flatnonzero(~np.isfinite(a) | (a <= 0))
    if bad.size:
        raise ValueError(
            f"The parameter `apertures` must be positive aperture indexes, got {a[bad[0]]:g} "
            f"at position {bad[0]}"
        )
    uniq, counts = np.unique(a, return_counts=True)
    if (counts > 1).any():
        rep = uniq[counts > 1][0]
        where = np.flatnonzero(a == rep).tolist()
        raise ValueError(
            f"The parameter `apertures` must be distinct: {rep:g} is given at positions {where}"
        )
    return -2.0 * np.log10(a)


def check_areas(areas, shape: tuple[int, int], image_name: str) -> list[tuple[int, int, int, int]]:
    """The areas as boxes (x0, y0, x1, y1) after checking each lies inside frames of ``shape``.

    Raises
    ------
    TypeError
        An area that is not four integers (the message names ``areas[j]``).
    ValueError
        An area without pixels or reaching outside the frame (the message names ``areas[j]``
        and the image), or no area at all.
    """
    boxes = [
        check_box(area, shape, f"areas[{j}]", image=image_name) for j, area in enumerate(areas)
    ]
    if not boxes:
        raise ValueError("The parameter `areas` is empty; give at least one area or None")
    return boxes


def load_images(paths: Sequence[str | Path], *, bits: int | None = None) -> list[np.ndarray]:
    """Deprecated: :func:`vislandmark.sources.read_image` of each file, all of one depth.

    Parameters
    ----------
    paths : sequence of str or Path
        Image files (PNG, TIFF, JPEG, ...). 16-bit files hold 10-bit readings 0..1023.
    bits : {8, 10} or None
        Depth wanted: 8 requires uint8 files, 10 requires 16-bit files with readings up to 1023;
        None accepts either, the same for every file.

    Raises
    ------
    ValueError
        A file is missing, unreadable, of another depth than asked or than the first file
        (:class:`~vislandmark.sources.ImageFileError`).
    """
    warnings.warn(
        "vislandmark.calibration.load_images is deprecated; use vislandmark.sources.read_image "
        "on each file",
        DeprecationWarning,
        stacklevel=2,
    )
    if bits is not None:
        check_choice(bits, "bits", (8, 10))
    out: list[np.ndarray] = []
    for p in paths:
        want = bits if bits is not None or not out else (8 if out[0].dtype == np.uint8 else 10)
        out.append(read_image(p, bits=want))
    return out
