"""Log difference of edge intensity (thesis §4.3, eq. 4-6 and 4-7).

Beside an edge at x the sides are the means of the pixels 3 and 4 away: B_l = (B[x−3] + B[x−4])/2
and B_r = (B[x+3] + B[x+4])/2 (eq. 4-7); ΔB = B_b − B_d, bright side minus dark side (eq. 4-6).
Skipping the two pixels next to the edge steps over the blur of the analogue video (§6.5.2).
"""

from __future__ import annotations

import numpy as np

SIDE_NEAR = 3
"""Pixels from an edge to the nearer pixel of each side's pair (eq. 4-7)."""
SIDE_FAR = 4
"""Pixels from an edge to the farther pixel of each side's pair: an edge needs this many pixels
on either side of it on its line to be measured."""
SHORTEST_LINE = 2 * SIDE_FAR + 1
"""Pixels of the shortest line on which an edge can be measured."""


def measure_contrast(
    log: np.ndarray,
    line: np.ndarray,
    pos: np.ndarray,
    direction: np.ndarray,
    min_contrast: float = 20,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bright- and dark-side levels of each edge, and which edges pass the contrast threshold.

    Parameters
    ----------
    log : ndarray of uint8, shape (H, W)
        Log image scanned along its rows.
    line, pos, direction : ndarray, shape (M,)
        Edges from :func:`vislandmark.edgepick.pick_edges`.
    min_contrast : float
        Smallest ΔB kept, in log gray levels.

    Returns
    -------
    keep : ndarray of bool, shape (M,)
        Edges that can be measured (4 <= pos <= W − 5; nearer the border the window of eq. 4-7
        leaves the image), whose ΔB >= ``min_contrast`` and whose bright side lies where the
        direction says (ΔB > 0).
    high, low : ndarray of float32, shape (M,)
        B_b and B_d, the bright-side and dark-side levels (the side given by the direction).

    Examples
    --------
    >>> import numpy as np
    >>> log = np.array([[50] * 6 + [120] * 6], dtype=np.uint8)
    >>> keep, high, low = measure_contrast(log, np.array([0]), np.array([5]), np.array([1]))
    >>> bool(keep[0]), float(high[0]), float(low[0])
    (True, 120.0, 50.0)
    """
    width = log.shape[1]
    if width < SHORTEST_LINE:
        nothing = np.zeros(pos.shape[0], np.float32)
        return np.zeros(pos.shape[0], bool), nothing, nothing.copy()
    inside = (pos >= SIDE_FAR) & (pos <= width - 1 - SIDE_FAR)
    flat_log = np.ascontiguousarray(log).ravel()
    at = line.astype(np.intp) * width + np.where(inside, pos, SIDE_FAR)
    left = flat_log.take(at - SIDE_NEAR).astype(np.float32)
    left += flat_log.take(at - SIDE_FAR)
    left *= 0.5
    right = flat_log.take(at + SIDE_NEAR).astype(np.float32)
    right += flat_log.take(at + SIDE_FAR)
    right *= 0.5
    rising = direction > 0
    high = np.where(rising, right, left)
    low = np.where(rising, left, right)
    contrast = high - low
    keep = inside & (contrast >= min_contrast) & (contrast > 0)
    return keep, high, low
