"""Near-misses made from the example itself, and copies of the mark in its frame (thesis §7.3,
Fig. 7.3: a pattern with an extra feature is taken for the target).

A taught target must find the mark and nothing that merely resembles it. Beside clutter and
the other marks, each candidate is tried on the example's frame with its box changed into a
near-miss: the mark inverted, mirrored (where the mark is not symmetric), with an extra feature
beside it, and cut short. A detection of a near-miss is a false one. A detection elsewhere in
an example's frame that shows the mark again (:func:`is_copy`) is a find, not a false one.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..extraction.logtable import LogTable

ALIKE = 0.8
"""Correlation of log levels above which a patch is taken for a copy of the example's box."""
SYMMETRIC = 0.95
"""Correlation of the box's log levels with their mirror image above which the mark is taken
to be symmetric (its mirror image is the mark itself, no near-miss)."""
PART = 1 / 3
"""The extra feature's size, and the part of the box a cut removes, as a fraction of the box's
width and height."""


class NearMiss(NamedTuple):
    """A near-miss of the example: its label, the frame's readings, and the region that holds
    it (x0, y0, x1, y1, pixels, half-open): a detection there is a false one."""

    label: str
    image: np.ndarray
    region: tuple[int, int, int, int]


def near_miss_frames(
    frame: np.ndarray, box: tuple[int, int, int, int], table: LogTable
) -> list[NearMiss]:
    """The example's frame with the mark in ``box`` turned into each near-miss.

    * ``inverted``: the box's readings r turned to min + max − r;
    * ``mirrored left-right``, ``mirrored top-bottom``: the box flipped, unless its log levels
      correlate with the flipped ones by more than :data:`SYMMETRIC`;
    * ``extra feature right-top`` (``right-bottom``, ``left-top``, ``left-bottom``): a block of
      the box's darkest readings (its 5th percentile), a third of the box wide and high,
      across the box's side at the upper or lower middle of its height (the top or bottom row
      of a pattern of cells), half inside the box;
    * ``cut short right`` (``left``, ``top``, ``bottom``): that third of the box filled with the
      readings around it (the median of its outermost ring of pixels).

    Parameters
    ----------
    frame : ndarray, shape (H, W)
        The example's readings.
    box : (x0, y0, x1, y1)
        Pixels around the mark (half-open).
    table : LogTable
        Reading to log level conversion (for the symmetry test).

    Returns
    -------
    list of NearMiss
    """
    x0, y0, x1, y1 = box
    height, width = frame.shape
    w, h = x1 - x0, y1 - y0
    inside = frame[y0:y1, x0:x1]
    out = []

    def changed(label: str, patch: np.ndarray, region=box) -> None:
        image = frame.copy()
        image[y0:y1, x0:x1] = patch
        out.append(NearMiss(label, image, region))

    lo, hi = int(inside.min()), int(inside.max())
    changed("inverted", (lo + hi - inside.astype(np.int64)).astype(frame.dtype))
    log = table.apply(inside).astype(np.float64)
    for label, flipped in (
        ("mirrored left-right", inside[:, ::-1]),
        ("mirrored top-bottom", inside[::-1]),
    ):
        if (
            _correlation(log, table.apply(np.ascontiguousarray(flipped)).astype(np.float64))
            <= SYMMETRIC
        ):
            changed(label, flipped)
    dark = np.percentile(inside, 5).astype(frame.dtype)
    bw, bh = max(3, round(w * PART)), max(3, round(h * PART))
    for side, sx in (("right", x1 - bw // 2), ("left", x0 - bw + bw // 2)):
        for level, sy in (("top", y0 + h // 2 - bh), ("bottom", y0 + h // 2)):
            a, b = max(0, sx), min(width, sx + bw)
            c, d = max(0, sy), min(height, sy + bh)
            image = frame.copy()
            image[c:d, a:b] = dark
            region = (min(x0, a), min(y0, c), max(x1, b), max(y1, d))
            out.append(NearMiss(f"extra feature {side}-{level}", image, region))
    ring = np.concatenate([inside[0], inside[-1], inside[:, 0], inside[:, -1]])
    ground = np.median(ring).astype(frame.dtype)
    cw, ch = max(1, round(w * PART)), max(1, round(h * PART))
    cuts = {
        "right": (slice(None), slice(w - cw, w)),
        "left": (slice(None), slice(0, cw)),
        "top": (slice(0, ch), slice(None)),
        "bottom": (slice(h - ch, h), slice(None)),
    }
    for side, where in cuts.items():
        patch = inside.copy()
        patch[where] = ground
        changed(f"cut short {side}", patch)
    return out


def is_copy(log: np.ndarray, box, shift: tuple[float, float]) -> bool:
    """Whether the log image ``log`` shows the content of ``box`` (x0, y0, x1, y1, pixels)
    again at ``shift`` (du, dv pixels) from it: their log levels correlate by more than
    :data:`ALIKE`. A shifted box that leaves the frame is no copy."""
    x0, y0, x1, y1 = (int(round(v)) for v in box)
    du, dv = int(round(shift[0])), int(round(shift[1]))
    height, width = log.shape
    if (
        min(x0, x0 + du, y0, y0 + dv) < 0
        or max(x1, x1 + du) > width
        or max(y1, y1 + dv) > height
        or x1 - x0 < 2
        or y1 - y0 < 2
    ):
        return False
    here = log[y0:y1, x0:x1].astype(np.float64)
    there = log[y0 + dv : y1 + dv, x0 + du : x1 + du].astype(np.float64)
    return _correlation(here, there) > ALIKE


def _correlation(a: np.ndarray, b: np.ndarray) -> float:
    """Pearson correlation of two arrays of one shape; 0 when either is constant."""
    a, b = a - a.mean(), b - b.mean()
    scale = float(np.sqrt((a * a).sum() * (b * b).sum()))
    return float((a * b).sum() / scale) if scale > 0 else 0.0
