"""The range to a mark from its apparent size: the vertical extent of a detection and the
physical height its target (or its map mark) gives it, through the camera.

A vertical segment of height H at horizontal range rho is seen between two rays whose
elevations e_top and e_bottom (above the floor's plane, :meth:`Camera.rays`: the distortion
undone, the tilt and pan applied) satisfy

    tan(e_top) - tan(e_bottom) = H / rho,   so   rho = H / (tan(e_top) - tan(e_bottom))

whatever the camera's mount height and the mark's height: the range is the horizontal range rho
of the sighting model (:func:`~vislandmark.pose.geometry.predict_ranges`). The vertical extent
is used, not the width: a mark turned on its wall keeps its height in the image and loses
width. Its noise is that of the two edges' rows (:data:`EDGE_SIGMA_PX` for the sub-pixel edges
a vertical find measures, :data:`LINE_SIGMA_PX` for the whole lines that bound a horizontal
find) and of the slant: the top and bottom edges of a mark not parallel to the image plane, or
off the optical axis, lie at different depths across its width, so that the extent's rows are
those of a corner, not of the mark's middle (:func:`slant_fraction`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .camera import Camera

EDGE_SIGMA_PX = 0.35
"""Noise of an edge a vertical find measures (sub-pixel, by the parabola through the
gradient), pixels, 1 sigma. On the simulator's frames at 1-5 m the extents of the built-in
marks are 0.3-0.6 px short (dark features on a bright ground) or long (a bright label on a
dark panel), a bias of the blurred edges' positions that this takes in."""

LINE_SIGMA_PX = 0.6
"""Noise of an edge bounded by a horizontal find's first or last line (line ∓ 0.5), pixels, 1
sigma: the quantisation to whole lines, 1/sqrt(12) = 0.29 px, and where between the lines a
partly covered line stops matching (up to a line), as measured on the simulator's frames."""

MAX_VIEW = math.radians(45.0)
"""The widest angle between the mark's face and the image plane that the recognizer reads
(``README.md``, *Accuracy off the square-on view*), radians: the slant's bound when the
mark's facing is not known."""

TILT_STD = math.radians(2.0)
"""How far the camera's tilt may be from its file's, radians: added to the elevation of the
mark's middle read from the image when the mount height or the mark's height is not known."""


class ApparentRanges(NamedTuple):
    """Ranges from apparent sizes: ``range`` (horizontal, metres) and ``sigma`` (metres, 1
    sigma), NaN where the size is not known."""

    range: np.ndarray
    sigma: np.ndarray

    @property
    def fraction(self) -> np.ndarray:
        """``sigma`` over ``range``: the relative noise of each range (NaN where none)."""
        return self.sigma / self.range


def apparent_ranges(
    extents, sizes, camera: Camera, *, whole_lines=None, heights=None
) -> ApparentRanges:
    """The horizontal ranges to marks from the vertical extents of their detections.

    Parameters
    ----------
    extents : array_like, shape (N, 4)
        (x0, y0, x1, y1) of each detection's ``extent``, pixels, on the distorted image.
    sizes : array_like, shape (N, 2)
        (width, height) of the physical extent each spans, metres (the target's ``size``, or
        its map mark's); NaN where not known.
    camera : Camera
        Intrinsics, distortion, tilt, pan and ``mount_height``.
    whole_lines : array_like of bool, shape (N, 2), keyword only
        Whether the extent's top and its bottom are a horizontal find's line boundaries (line
        ∓ 0.5, :data:`LINE_SIGMA_PX`) rather than sub-pixel edges (:data:`EDGE_SIGMA_PX`);
        default all True, the coarser (:func:`detection_extents` gives it from detections).
    heights : array_like, shape (N,), keyword only
        The marks' heights (their middle's) above the floor, metres, NaN where not known:
        with the camera's ``mount_height`` they give the slant (:func:`slant_fraction`).

    Returns
    -------
    ApparentRanges
        Range (metres) and sigma (metres) of each; NaN where the size is not known or the
        extent has no height.

    Raises
    ------
    ValueError
        ``extents``, ``sizes``, ``whole_lines`` or ``heights`` of the wrong shape, or a size
        not positive.

    Notes
    -----
    Assumed: the mark stands upright (its height vertical) and level (its roll, within the
    ±20° the recognizer reads, widens the extent by its width times the roll's sine and is not
    in the sigma), and its extent's top and bottom are the images of the physical extent's.
    """
    ext, size, lines, z = _checked(extents, sizes, whole_lines, heights)
    n = len(ext)
    u = 0.5 * (ext[:, 0] + ext[:, 2])
    rows = np.stack([ext[:, 1], ext[:, 3]], axis=1)
    offsets = np.array([0.0, -0.5, 0.5])
    v = rows[:, :, None] + offsets  # (N, 2, 3): each edge and half a pixel either side
    rays = camera.rays(np.broadcast_to(u[:, None, None], v.shape), v)
    tan = rays[..., 2] / np.hypot(rays[..., 0], rays[..., 1])
    spread = tan[:, 0, 0] - tan[:, 1, 0]
    known = np.isfinite(size).all(axis=1) & (spread > 0)
    rng = np.full(n, np.nan)
    rng[known] = size[known, 1] / spread[known]
    per_px = np.abs(tan[..., 2] - tan[..., 1])  # d(tan e) / dv at each edge
    edge_px = np.where(lines, LINE_SIGMA_PX, EDGE_SIGMA_PX)
    edges = np.hypot(*(per_px * edge_px).T)
    with np.errstate(invalid="ignore", divide="ignore"):
        middle = np.where(
            np.isfinite(z) & (camera.mount_height is not None),
            (z - (camera.mount_height or 0.0)) / rng,
            np.abs(0.5 * (tan[:, 0, 0] + tan[:, 1, 0])) + math.tan(TILT_STD),
        )
        bearing = camera.bearings(u, 0.5 * (rows[:, 0] + rows[:, 1])) - camera.pan
        slant = slant_fraction(size[:, 0] / rng, size[:, 0] / size[:, 1], middle, bearing)
        fraction = np.hypot(edges / spread, slant)
    sigma = np.where(known, fraction * rng, np.nan)
    return ApparentRanges(rng, sigma)


def slant_fraction(width_over_range, width_over_height, tan_middle, bearing) -> np.ndarray:
    """The slant's share of the noise of a range from an apparent height (a fraction, 1 sigma).

    Across a mark of width W at range rho the depth varies by up to W sin(a), a the angle
    between its face and the image plane: the extent's rows are then those of its nearer or
    farther corner, which changes its apparent height by up to the fraction

        k = (W / H) tan(e_m) sin(a)  +  W / (2 rho) tan|b|

    (the first: a mark above or below the camera, e_m its middle's elevation; the second: a
    mark off the optical axis at bearing b, read at the extent's middle column). Either sign
    may occur (a vertical find reaches the outermost corner, a horizontal find's lines stop at
    the innermost), so it is taken as uniform within ±k, with ``a`` up to :data:`MAX_VIEW`:
    k / sqrt(3).

    Parameters
    ----------
    width_over_range : array_like
        W / rho.
    width_over_height : array_like
        W / H.
    tan_middle : array_like
        tan(e_m), or a bound on it.
    bearing : array_like
        b, radians from the optical axis.

    Returns
    -------
    ndarray
    """
    k = np.abs(width_over_height * tan_middle) * math.sin(MAX_VIEW) + 0.5 * np.abs(
        width_over_range * np.tan(bearing)
    )
    return k / math.sqrt(3.0)


def detection_extents(detections) -> tuple[np.ndarray, np.ndarray]:
    """The ``extent`` of each detection (its ``box`` when it has none), (N, 4) pixels, and
    whether its top and bottom are the horizontal find's line boundaries, (N, 2) bool: where
    they are the ``box``'s (a vertical find's sub-pixel edges otherwise)."""
    boxes = np.array([d.box for d in detections], dtype=float).reshape(-1, 4)
    extents = np.array(
        [getattr(d, "extent", None) or d.box for d in detections], dtype=float
    ).reshape(-1, 4)
    empty = extents[:, 2] <= extents[:, 0]
    extents[empty] = boxes[empty]
    return extents, extents[:, [1, 3]] == boxes[:, [1, 3]]


def _checked(extents, sizes, whole_lines, heights):
    """The arguments of :func:`apparent_ranges` as arrays, checked."""
    ext = np.asarray(extents, dtype=float).reshape(-1, 4)
    size = np.asarray(sizes, dtype=float)
    if not size.size:
        size = size.reshape(0, 2)
    if size.shape != (len(ext), 2):
        raise ValueError(
            f"The parameter `sizes` must have shape ({len(ext)}, 2) (width, height metres), "
            f"got {size.shape}"
        )
    if np.any(size[np.isfinite(size)] <= 0):
        raise ValueError("The parameter `sizes` must be positive (metres) or NaN")
    lines = np.ones((len(ext), 2), bool) if whole_lines is None else np.asarray(whole_lines, bool)
    if lines.shape != (len(ext), 2):
        raise ValueError(
            f"The parameter `whole_lines` must have shape ({len(ext)}, 2), got {lines.shape}"
        )
    z = np.full(len(ext), np.nan) if heights is None else np.asarray(heights, dtype=float)
    if z.shape != (len(ext),):
        raise ValueError(
            f"The parameter `heights` must have shape ({len(ext)},) (metres), got {z.shape}"
        )
    return ext, size, lines, z
