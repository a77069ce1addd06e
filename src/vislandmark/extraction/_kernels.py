"""Compiled kernels of edge extraction (Numba, the ``fast`` extra).

The dense full-frame passes (log table of 8-bit frames, central difference, threshold) stay
with OpenCV; what follows them works on some thousands of candidate pixels, where a NumPy call
costs more in overhead than in work. These kernels do the arithmetic of
:mod:`~vislandmark.extraction.edgepick` and :mod:`~vislandmark.extraction.contrast` after the
threshold, of the 10-bit look-up of :class:`~vislandmark.extraction.LogTable` and of
:func:`~vislandmark.extraction.areas.area_edges`, and give the same results in the same order.

Imported only through :func:`vislandmark._engine.kernels`.
"""

from __future__ import annotations

import numpy as np

from .._engine import jit
from .._kernels import first_at
from .contrast import SIDE_FAR, SIDE_NEAR


@jit
def lookup(frame, values):
    """``values[frame]`` for a C-contiguous frame of readings, and the largest reading (readings
    past the table's end look up its last entry; the caller refuses them)."""
    flat = frame.reshape(-1)
    out = np.empty(flat.shape[0], np.uint8)
    last = values.shape[0] - 1
    top = 0
    for i in range(flat.shape[0]):
        reading = flat[i]
        top = max(top, reading)
        out[i] = values[min(reading, last)]
    return out.reshape(frame.shape), top


@jit
def _edge_arrays(n):
    """Room for n edges: (line, pos) as the rows of one int32 array, the directions, and
    (high, low) as the rows of one float32 array (three arrays to hand back, not five)."""
    return np.empty((2, n), np.int32), np.empty(n, np.int8), np.empty((2, n), np.float32)


@jit
def _first_edges(places, direction, levels, n):
    """Copies of the first n edges of :func:`_edge_arrays`' arrays."""
    return places[:, :n].copy(), direction[:n].copy(), levels[:, :n].copy()


@jit
def _nonzero(mask):
    """Flat indices of the non-zero bytes of a C-contiguous uint8 array, in order, skipping
    zero bytes 64 at a time, then 8 at a time."""
    flat = mask.reshape(-1)
    total = flat.shape[0]
    n_words = total // 8
    words = flat[: n_words * 8].view(np.uint64)
    out = np.empty(total, np.int64)
    n = 0
    for block in range(n_words // 8):
        j0 = 8 * block
        either = words[j0] | words[j0 + 1] | words[j0 + 2] | words[j0 + 3]
        either |= words[j0 + 4] | words[j0 + 5] | words[j0 + 6] | words[j0 + 7]
        if either == 0:
            continue
        for j in range(j0, j0 + 8):
            if words[j] == 0:
                continue
            for i in range(8 * j, 8 * j + 8):
                if flat[i] != 0:
                    out[n] = i
                    n += 1
    for i in range(64 * (n_words // 8), total):
        if flat[i] != 0:
            out[n] = i
            n += 1
    return out[:n]


@jit
def edges_from_mask(window, mask, min_contrast, first_line, step, xa, x0, x1, length):
    """Edges of a thresholded window: runs, eq. 4-5 positions, eq. 4-7 sides, the filters.

    ``mask`` (C-contiguous, shape (h, w − 2)) is non-zero where |G| at column x + 1 of
    ``window`` exceeds the threshold. Returns the edges that
    :func:`~vislandmark.extraction.extract_edges` keeps as ((line, pos), direction,
    (high, low)), lines and positions in frame coordinates, each pair the rows of one array.
    """
    return _edges_from_candidates(
        window, _nonzero(mask), min_contrast, first_line, step, xa, x0, x1, length
    )


@jit
def area_edges(log, areas, margin, threshold, min_contrast, step):
    """The edges along the columns of each area (rows of x0, y0, x1, y1), each as
    :func:`~vislandmark.extraction.extract_edges` gives them for ``axis="cols", roi=area``, one
    after the other: ((line, pos), direction, (high, low)) as :func:`edges_from_mask` returns
    them, and bounds, area g's edges being ``bounds[g]`` up to ``bounds[g + 1]``. ``margin`` is
    :func:`~vislandmark.extraction.edges.context_margin` for the columns. The central difference
    and the threshold are computed here, pixel by pixel, which is faster than OpenCV's passes
    over small areas."""
    height, width = log.shape
    n_areas = areas.shape[0]
    total = 0
    for q in range(n_areas):
        first_line = -(-areas[q, 0] // step) * step
        n_cols = max(0, (areas[q, 2] - first_line + step - 1) // step)
        total += n_cols * (min(height, areas[q, 3] + margin) - max(0, areas[q, 1] - margin))
    places, directions, levels = _edge_arrays(total)
    bounds = np.zeros(n_areas + 1, np.int64)
    n = 0
    for q in range(n_areas):
        x0, y0, x1, y1 = areas[q, 0], areas[q, 1], areas[q, 2], areas[q, 3]
        first_line = -(-x0 // step) * step
        n_cols = max(0, (x1 - first_line + step - 1) // step)
        ya, yb = max(0, y0 - margin), min(height, y1 + margin)
        if n_cols > 0 and yb - ya >= 3:
            window = log[ya:yb, first_line : first_line + (n_cols - 1) * step + 1 : step].T
            mw = yb - ya - 2
            candidates = np.empty(n_cols * mw, np.int64)
            m = 0
            for r in range(n_cols):
                for x in range(1, yb - ya - 1):
                    g = np.int32(window[r, x + 1]) - np.int32(window[r, x - 1])
                    if g > threshold or g < -threshold:
                        candidates[m] = r * mw + x - 1
                        m += 1
            found = _edges_from_candidates(
                window, candidates[:m], min_contrast, first_line, step, ya, y0, y1, height
            )
            k = found[1].shape[0]
            places[:, n : n + k] = found[0]
            directions[n : n + k] = found[1]
            levels[:, n : n + k] = found[2]
            n += k
        bounds[q + 1] = n
    return _first_edges(places, directions, levels, n) + (bounds,)


@jit
def gather_areas(line, pos, direction, high, low, areas):
    """The edges (sorted by line and position) inside each area (rows of x0, y0, x1, y1):
    lines x0 <= line < x1, positions y0 <= pos < y1, one area after the other, as
    :func:`area_edges` returns them."""
    n_areas = areas.shape[0]
    spans = np.empty((n_areas, 2), np.int64)
    total = 0
    for q in range(n_areas):
        spans[q, 0] = first_at(line, 0, line.shape[0], areas[q, 0])
        spans[q, 1] = first_at(line, spans[q, 0], line.shape[0], areas[q, 2])
        total += spans[q, 1] - spans[q, 0]
    places, directions, levels = _edge_arrays(total)
    bounds = np.zeros(n_areas + 1, np.int64)
    n = 0
    for q in range(n_areas):
        for e in range(spans[q, 0], spans[q, 1]):
            if areas[q, 1] <= pos[e] < areas[q, 3]:
                places[0, n] = line[e]
                places[1, n] = pos[e]
                directions[n] = direction[e]
                levels[0, n] = high[e]
                levels[1, n] = low[e]
                n += 1
        bounds[q + 1] = n
    return _first_edges(places, directions, levels, n) + (bounds,)


@jit
def _edges_from_candidates(window, candidates, min_contrast, first_line, step, xa, x0, x1, length):
    """The edges of :func:`edges_from_mask` from the flat indices (into the (h, w − 2) mask)
    of the candidate pixels, in order."""
    w = window.shape[1]
    mw = w - 2
    m = candidates.shape[0]
    places, directions, levels = _edge_arrays(m)
    threshold_contrast = np.float32(min_contrast)
    half = np.float32(0.5)
    n = 0
    c = 0
    row, row_start = 0, 0
    while c < m:
        while candidates[c] >= row_start + mw:
            row += 1
            row_start += mw
        first = candidates[c] - row_start + 1
        sign = 1 if window[row, first + 1] > window[row, first - 1] else -1
        last = first
        c += 1
        while c < m and candidates[c] == candidates[c - 1] + 1:
            x = last + 1
            if x > mw or (1 if window[row, x + 1] > window[row, x - 1] else -1) != sign:
                break
            last = x
            c += 1
        p = first + (last - first) // 2
        pos = p + xa
        if p < SIDE_FAR or p > w - 1 - SIDE_FAR or pos < x0 or pos >= x1:
            continue
        if pos < SIDE_FAR or pos > length - 1 - SIDE_FAR:
            continue
        near_left, far_left = window[row, p - SIDE_NEAR], window[row, p - SIDE_FAR]
        near_right, far_right = window[row, p + SIDE_NEAR], window[row, p + SIDE_FAR]
        left = (np.float32(near_left) + np.float32(far_left)) * half
        right = (np.float32(near_right) + np.float32(far_right)) * half
        if sign > 0:
            high, low = right, left
        else:
            high, low = left, right
        contrast = high - low
        if contrast >= threshold_contrast and contrast > 0:
            places[0, n] = first_line + row * step
            places[1, n] = pos
            directions[n] = sign
            levels[0, n] = high
            levels[1, n] = low
            n += 1
    return _first_edges(places, directions, levels, n)
