"""The shape-preserving (monotone) cubic of Fritsch and Carlson, as SciPy's PCHIP, in NumPy."""

from __future__ import annotations

import numpy as np


def pchip_slopes(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Slopes dy/dx at the knots (x strictly rising) of the monotone cubic through (x, y)."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    h = np.diff(x)
    delta = np.diff(y) / h
    if x.size == 2:
        return np.full(2, delta[0])
    d = np.zeros_like(y)
    w1 = 2.0 * h[1:] + h[:-1]
    w2 = h[1:] + 2.0 * h[:-1]
    same = delta[:-1] * delta[1:] > 0
    safe0 = np.where(same, delta[:-1], 1.0)
    safe1 = np.where(same, delta[1:], 1.0)
    d[1:-1] = np.where(same, (w1 + w2) / (w1 / safe0 + w2 / safe1), 0.0)
    d[0] = _end_slope(h[0], h[1], delta[0], delta[1])
    d[-1] = _end_slope(h[-1], h[-2], delta[-1], delta[-2])
    return d


def pchip_eval(x: np.ndarray, y: np.ndarray, d: np.ndarray, xq: np.ndarray) -> np.ndarray:
    """The cubic Hermite through (x, y) with slopes ``d``, at ``xq`` (clamped to [x0, xn])."""
    x = np.asarray(x, float)
    xq = np.clip(np.asarray(xq, float), x[0], x[-1])
    k = np.clip(np.searchsorted(x, xq, side="right") - 1, 0, x.size - 2)
    h = x[k + 1] - x[k]
    s = (xq - x[k]) / h
    s2 = s * s
    s3 = s2 * s
    return (
        (2 * s3 - 3 * s2 + 1) * y[k]
        + (s3 - 2 * s2 + s) * h * d[k]
        + (-2 * s3 + 3 * s2) * y[k + 1]
        + (s3 - s2) * h * d[k + 1]
    )


def pchip(x: np.ndarray, y: np.ndarray, xq: np.ndarray) -> np.ndarray:
    """The monotone cubic through (x, y), x strictly rising, at ``xq`` (clamped)."""
    y = np.asarray(y, float)
    return pchip_eval(x, y, pchip_slopes(x, y), xq)


def _end_slope(h0: float, h1: float, m0: float, m1: float) -> float:
    d = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
    if np.sign(d) != np.sign(m0):
        return 0.0
    if np.sign(m0) != np.sign(m1) and abs(d) > abs(3.0 * m0):
        return 3.0 * m0
    return float(d)
