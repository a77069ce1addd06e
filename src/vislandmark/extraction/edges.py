"""The edges of a whole frame: one struct of arrays, extracted in one vectorised pass.

:func:`extract_edges` chains :mod:`~vislandmark.extraction.gradient` (eq. 4-4),
:mod:`~vislandmark.extraction.edgepick` (eq. 4-5) and :mod:`~vislandmark.extraction.contrast`
(eq. 4-6, 4-7) over every scanned line at once.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import cv2
import numpy as np

from .._engine import kernels, resolve_engine
from .._validate import (
    check_choice,
    check_image,
    check_int,
    check_number,
    check_roi,
)
from .contrast import SIDE_FAR, measure_contrast
from .edgepick import pick_edges
from .gradient import threshold_gradient, threshold_mask

AXES = ("rows", "cols")


@dataclass(frozen=True, eq=False)
class EdgeArrays:
    """Arrays of edges, one entry an edge: ``line``, ``pos``, ``direction``, ``high`` and
    ``low``, as :class:`Edges` describes them; what :class:`Edges` and
    :class:`~vislandmark.extraction.areas.AreaEdges` both hold."""

    line: np.ndarray
    pos: np.ndarray
    direction: np.ndarray
    high: np.ndarray
    low: np.ndarray

    def __len__(self) -> int:
        return int(self.pos.shape[0])


@dataclass(frozen=True, eq=False)
class Edges(EdgeArrays):
    """Edges found along the lines of one frame, sorted by (line, pos).

    Attributes
    ----------
    line : ndarray of int32
        Row index (``axis="rows"``) or column index (``axis="cols"``) of each edge.
    pos : ndarray of int32
        Pixel along the line: the column for rows, the row for columns.
    direction : ndarray of int8
        +1 dark to bright along the scan (rising), −1 bright to dark (falling).
    high, low : ndarray of float32
        Bright-side and dark-side log gray levels (eq. 4-7).
    axis : {"rows", "cols"}
        Which lines were scanned.
    shape : tuple of int
        (H, W) of the frame.
    step : int
        Every ``step``-th line was scanned.
    """

    axis: str = "rows"
    shape: tuple[int, int] = (0, 0)
    step: int = 1

    @cached_property
    def contrast(self) -> np.ndarray:
        """ΔB = high − low, log gray levels (eq. 4-6)."""
        return self.high - self.low

    @cached_property
    def level(self) -> np.ndarray:
        """Log average edge intensity, (high + low) / 2 (§5.1)."""
        return (self.high + self.low) * 0.5

    @cached_property
    def key(self) -> np.ndarray:
        """line · (line_length + 1) + pos as int64: one sorted key for (line, pos) lookups."""
        return self.line.astype(np.int64) * (self.line_length + 1) + self.pos

    @property
    def line_length(self) -> int:
        """Pixels along one scanned line: W for rows, H for columns."""
        return self.shape[1] if self.axis == "rows" else self.shape[0]

    def subset(self, mask: np.ndarray) -> Edges:
        """The edges selected by a boolean mask or index array, order kept."""
        return Edges(
            self.line[mask],
            self.pos[mask],
            self.direction[mask],
            self.high[mask],
            self.low[mask],
            self.axis,
            self.shape,
            self.step,
        )

    def on_line(self, line: int) -> Edges:
        """The edges of one scanned line."""
        lo, hi = np.searchsorted(self.line, [line, line + 1])
        return self.subset(slice(lo, hi))


def extract_edges(
    log: np.ndarray,
    *,
    axis: str = "rows",
    threshold: int = 40,
    min_contrast: float = 20,
    step: int = 1,
    roi: tuple[int, int, int, int] | None = None,
    engine: str = "auto",
) -> Edges:
    """Find the edges of a log image along rows or columns, with their contrast.

    Parameters
    ----------
    log : ndarray of uint8, shape (H, W)
        Log image, from :meth:`vislandmark.LogTable.apply`.
    axis : {"rows", "cols"}
        Scan rows (finds vertical edges) or columns (horizontal edges). Columns give exactly the
        rows result of the transposed frame.
    threshold : int
        Differential threshold: |G| = |I(x+1) − I(x−1)| must exceed it, log levels (thesis 40).
    min_contrast : float
        Smallest ΔB kept, log levels, >= 0.
    step : int
        Scan the lines whose index is a multiple of ``step`` (the thesis used 3).
    roi : (x0, y0, x1, y1), optional
        Only edges with x0 <= column < x1 and y0 <= row < y1, computed from the pixels around
        the region alone; equal to the full extraction restricted to the region.
    engine : {"auto", "numpy", "numba"}
        Who runs the sparse stages after the threshold: compiled kernels (the ``fast`` extra),
        NumPy, or the kernels when Numba is installed. The results are the same.

    Returns
    -------
    Edges
        Sorted by (line, pos). Edges within 4 pixels of either end of a line are dropped: the
        window of eq. 4-7 would leave the image.

    Notes
    -----
    1. G(x) = I(x+1) − I(x−1), pixels with |G| > threshold (eq. 4-4, §4.2.1).
    2. One pixel per run of same-sign pixels, x = x_i + (x_t − x_i) // 2 (eq. 4-5, §4.2.2).
    3. High and low from the pixels 3 and 4 away on each side, ΔB = high − low, edges with
       ΔB < ``min_contrast`` dropped (eq. 4-6, 4-7, §4.3).

    Examples
    --------
    >>> import numpy as np
    >>> log = np.full((1, 16), 60, np.uint8); log[0, 8:] = 160
    >>> e = extract_edges(log)
    >>> e.pos.tolist(), e.direction.tolist(), e.contrast.tolist()
    ([7], [1], [100.0])
    """
    log = check_image(log, "log", dtypes=(np.uint8,))
    check_choice(axis, "axis", AXES)
    threshold = check_int(threshold, "threshold", low=0, high=254)
    min_contrast = check_number(min_contrast, "min_contrast", low=0, high=255)
    step = check_int(step, "step", low=1)
    engine = resolve_engine(engine)
    if roi is not None:
        roi = check_roi(roi, (int(log.shape[0]), int(log.shape[1])))
    return _extract(log, axis, threshold, min_contrast, step, roi, engine)


def context_margin(threshold: int, length: int) -> int:
    """Pixels beyond a region, along a line of ``length`` pixels, that its edges depend on.

    The levels along a run of |G| > ``threshold`` of one sign change by more than ``threshold``
    every second pixel, over at most 255 levels, so that either end of the run lies at most
    ``255 // threshold`` pixels from its edge (eq. 4-5); beyond that the pixels that end the
    run and the window of eq. 4-7 reach :data:`~.contrast.SIDE_FAR` pixels further. With
    threshold 0 a run can take the whole line.
    """
    return length if threshold == 0 else 255 // threshold + SIDE_FAR


def _extract(
    log: np.ndarray,
    axis: str,
    threshold: int,
    min_contrast: float,
    step: int,
    roi: tuple[int, int, int, int] | None,
    engine: str,
) -> Edges:
    """:func:`extract_edges` on arguments already checked, ``engine`` resolved."""
    shape = (int(log.shape[0]), int(log.shape[1]))

    if axis == "cols" and roi is not None:
        roi = (roi[1], roi[0], roi[3], roi[2])
    n_lines, length = (shape[1], shape[0]) if axis == "cols" else shape
    x0, y0, x1, y1 = roi if roi is not None else (0, 0, length, n_lines)

    first_line = -(-y0 // step) * step
    margin = context_margin(threshold, length)
    xa, xb = max(0, x0 - margin), min(length, x1 + margin)
    if first_line >= y1:
        window = np.empty((0, xb - xa), np.uint8)
    elif axis == "rows":
        window = log[first_line:y1:step, xa:xb]
    else:
        window = cv2.transpose(np.ascontiguousarray(log[xa:xb, first_line:y1:step]))
    if engine == "numba" and window.shape[0] > 0 and window.shape[1] >= 3:
        window = np.ascontiguousarray(window)  # one compiled layout for every window
        places, direction, levels = kernels("extraction").edges_from_mask(
            window,
            threshold_mask(window, threshold),
            min_contrast,
            first_line,
            step,
            xa,
            x0,
            x1,
            length,
        )
        return Edges(*places, direction, *levels, axis, shape, step)
    if window.shape[0] == 0 or window.shape[1] == 0:
        row = x = np.empty(0, np.int32)
        sign = np.empty(0, np.int8)
    else:
        row, x, sign = threshold_gradient(window, threshold)
    row, x, direction = pick_edges(row, x, sign)
    keep, high, low = measure_contrast(window, row, x, direction, min_contrast)
    line = (first_line + row.astype(np.int64) * step).astype(np.int32)
    pos = (x + xa).astype(np.int32, copy=False)
    keep &= (pos >= x0) & (pos < x1) & (pos >= SIDE_FAR) & (pos <= length - 1 - SIDE_FAR)
    return Edges(line[keep], pos[keep], direction[keep], high[keep], low[keep], axis, shape, step)
