"""One-pixel edge determination (thesis §4.2.2, eq. 4-5).

Each run of contiguous above-threshold pixels of one sign on one line becomes one edge at
x = x_i + (x_t − x_i) // 2, x_i and x_t the first and last pixel of the run: the centre pixel of an
odd run, the one left of centre of an even run (Fig. 3.5: pixel 225 of 225–226, 219 of 218–220).
"""

from __future__ import annotations

import numpy as np


def pick_edges(
    line: np.ndarray, x: np.ndarray, sign: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reduce runs of candidate pixels to one pixel each.

    Parameters
    ----------
    line, x : ndarray of int, shape (N,)
        Line index and position of each candidate pixel, sorted by (line, x).
    sign : ndarray of int8, shape (N,)
        Sign of the central difference at each pixel.

    Returns
    -------
    line, pos, direction : ndarray, shape (M,)
        One entry per run: its line, the position of eq. 4-5 and its sign. A sign change ends a
        run, so opposite-sign neighbours give two edges; a pixel under the threshold ends a run,
        so two peaks separated by a weaker pixel that still passes the threshold are one edge
        (Fig. 4.9 class C) and two edges otherwise.

    Examples
    --------
    >>> import numpy as np
    >>> line = np.zeros(5, int); x = np.array([218, 219, 220, 225, 226]); s = np.ones(5, np.int8)
    >>> pick_edges(line, x, s)[1].tolist()
    [219, 225]
    """
    n = x.shape[0]
    if n == 0:
        return line[:0], x[:0], sign[:0]
    key = line.astype(np.intp) * (int(x.max()) + 2) + x
    starts_mask = np.empty(n, bool)
    starts_mask[0] = True
    np.not_equal(key[1:], key[:-1] + 1, out=starts_mask[1:])
    starts_mask[1:] |= sign[1:] != sign[:-1]
    starts = np.flatnonzero(starts_mask)
    ends = np.empty_like(starts)
    ends[:-1] = starts[1:] - 1
    ends[-1] = n - 1
    first, last = x[starts], x[ends]
    return line[starts], first + (last - first) // 2, sign[starts]
