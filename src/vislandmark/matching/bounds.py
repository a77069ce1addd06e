"""Where the further edges of an identifier may lie, in whole pixels (thesis §5.1, eq. 5-8).

The second edge lies on its side of the primary edge at a distance within the identifier's
``distance``; each later edge k at l1·Rmin − Px < l_k < l1·Rmax + Px, l1 being the distance from
the primary to the second edge. Both are turned here into the nearest and the farthest whole
pixel, once; the NumPy matching and the compiled kernel look them up.
"""

from __future__ import annotations

import math

import numpy as np


def distance_window(distance: tuple[float, float]) -> tuple[int, int]:
    """(near, far): the whole pixels d, near <= d <= far, from the primary to the second edge
    that lie within ``distance`` (closed; at least one pixel)."""
    return max(1, math.ceil(distance[0])), math.floor(distance[1])


def ratio_window(
    l1: np.ndarray, ratio_lo: np.ndarray, ratio_hi: np.ndarray, slack: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(near, far) of eq. 5-8: the whole pixels l, near <= l <= far, with
    l1·ratio_lo − slack < l < l1·ratio_hi + slack (strict at both ends), as int64.

    The bounds are rounded to 1e-9 px first, so that l1·R landing on a whole pixel
    (100 · 0.57) stays excluded. The arguments broadcast.

    Examples
    --------
    >>> import numpy as np
    >>> near, far = ratio_window(np.array([100]), np.array([0.57]), np.array([0.8]), 0.0)
    >>> int(near[0]), int(far[0])
    (58, 79)
    """
    low = np.round(l1 * ratio_lo - slack, 9)
    high = np.round(l1 * ratio_hi + slack, 9)
    near = np.maximum(np.floor(low).astype(np.int64) + 1, 1)
    far = np.ceil(high).astype(np.int64) - 1
    return near, far


def ratio_windows(
    ratio_lo: np.ndarray, ratio_hi: np.ndarray, slack: np.ndarray, length: int
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`ratio_window` for every (edge, identifier) of the (K, N) allowance arrays and
    every l1 of a line of ``length`` pixels: two C-contiguous int64 arrays of shape
    (K, N, length), indexed [k, identifier, l1]."""
    l1 = np.arange(max(length, 1), dtype=np.int64)
    near, far = ratio_window(
        l1[None, None, :], ratio_lo[:, :, None], ratio_hi[:, :, None], slack[:, :, None]
    )
    return np.ascontiguousarray(near), np.ascontiguousarray(far)
