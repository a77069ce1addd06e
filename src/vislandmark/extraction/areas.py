"""The edges along the columns of several small areas of a frame, one area after the other.

The vertical verification (thesis §5.2, Fig. 5.6) looks for each vertical identifier only in the
local areas of its candidates; :func:`area_edges` gives the edges of each area's rectangle as
:func:`~vislandmark.extraction.extract_edges` gives them for that rectangle alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._engine import kernels
from .edges import EdgeArrays, Edges, _extract, context_margin

DIRECT_AREA_PIXELS = 12_000
"""Areas of up to this many pixels in all are differentiated pixel by pixel by the compiled
kernel; more, and OpenCV's passes over the rectangle around all of them are faster (the edges
are the same either way)."""

_EDGE_DTYPES = (np.int32, np.int32, np.int8, np.float32, np.float32)


@dataclass(frozen=True, eq=False)
class AreaEdges(EdgeArrays):
    """Edges along the columns of several areas, one area after the other.

    Attributes
    ----------
    line, pos, direction, high, low : ndarray
        As in :class:`~vislandmark.extraction.Edges`: area g's edges are ``bounds[g]`` up to
        ``bounds[g + 1]``, sorted by (line, pos).
    bounds : ndarray of int64, shape (G + 1,)
        Where each area's edges start, and their number in all.
    shape : (int, int)
        (H, W) of the frame.
    step : int
        Every ``step``-th column was scanned.
    """

    bounds: np.ndarray
    shape: tuple[int, int]
    step: int

    def area(self, g: int) -> Edges:
        """Area g's edges."""
        part = slice(int(self.bounds[g]), int(self.bounds[g + 1]))
        return Edges(
            self.line[part],
            self.pos[part],
            self.direction[part],
            self.high[part],
            self.low[part],
            "cols",
            self.shape,
            self.step,
        )


def area_edges(
    log: np.ndarray,
    areas: np.ndarray,
    threshold: int,
    min_contrast: float,
    step: int,
    *,
    engine: str,
    direct_pixels: int | None = None,
) -> AreaEdges:
    """The edges along the columns of each area, as the extraction of that area alone.

    Parameters
    ----------
    log : ndarray of uint8, shape (H, W)
        Log image, C-contiguous.
    areas : ndarray of int64, shape (G, 4)
        (x0, y0, x1, y1) of each area, inside the image, half-open, C-contiguous.
    threshold, min_contrast, step
        As for :func:`~vislandmark.extraction.extract_edges`, already checked.
    engine : {"numpy", "numba"}
        Resolved engine.
    direct_pixels : int, optional
        With the kernels, areas of up to this many pixels in all (:data:`DIRECT_AREA_PIXELS`
        by default) are differentiated pixel by pixel; more, and their edges are gathered from
        one extraction over the rectangle around all of them (the same edges).

    Returns
    -------
    AreaEdges
    """
    shape = (int(log.shape[0]), int(log.shape[1]))
    rectangles = areas.tolist()
    pixels = sum((x1 - x0) * (y1 - y0) for x0, y0, x1, y1 in rectangles)
    if direct_pixels is None:
        direct_pixels = DIRECT_AREA_PIXELS
    if engine == "numba" and pixels <= direct_pixels:
        margin = context_margin(threshold, shape[0])
        places, direction, levels, bounds = kernels("extraction").area_edges(
            log, areas, margin, threshold, min_contrast, step
        )
        return AreaEdges(*places, direction, *levels, bounds, shape, step)
    if not rectangles:
        empty = Edges(*(np.empty(0, t) for t in _EDGE_DTYPES), "cols", shape, step)
        return gather_areas(empty, areas, engine=engine)
    corners = list(zip(*rectangles))
    union = (min(corners[0]), min(corners[1]), max(corners[2]), max(corners[3]))
    edges = _extract(log, "cols", threshold, min_contrast, step, union, engine)
    return gather_areas(edges, areas, engine=engine)


def gather_areas(edges: Edges, areas: np.ndarray, *, engine: str) -> AreaEdges:
    """The edges (along columns, sorted) inside each area (x0, y0, x1, y1): lines
    x0 <= line < x1 and positions y0 <= pos < y1, one area after the other. ``engine`` is
    resolved."""
    if engine == "numba":
        places, direction, levels, bounds = kernels("extraction").gather_areas(
            edges.line, edges.pos, edges.direction, edges.high, edges.low, areas
        )
        return AreaEdges(*places, direction, *levels, bounds, edges.shape, edges.step)
    start = np.searchsorted(edges.line, areas[:, 0])
    stop = np.searchsorted(edges.line, areas[:, 2])
    counts = np.maximum(stop - start, 0)
    area = np.repeat(np.arange(areas.shape[0]), counts)
    at = np.arange(area.shape[0]) - np.repeat(np.cumsum(counts) - counts, counts) + start[area]
    pos = edges.pos[at]
    keep = (pos >= areas[area, 1]) & (pos < areas[area, 3])
    at = at[keep]
    bounds = np.zeros(areas.shape[0] + 1, np.int64)
    np.cumsum(np.bincount(area[keep], minlength=areas.shape[0]), out=bounds[1:])
    return AreaEdges(
        edges.line[at],
        edges.pos[at],
        edges.direction[at],
        edges.high[at],
        edges.low[at],
        bounds,
        edges.shape,
        edges.step,
    )
