"""The pose from the bearings to three marks in closed form: the ToTal algorithm (thesis App. A).

:func:`triangulate3` for one triple, :func:`total_many` for many at once (the start of
:func:`~vislandmark.pose.resect` and the proposals of :mod:`vislandmark.tracking.proposals`). The
measurement model and the frames are those of :mod:`vislandmark.pose.geometry`.
"""

from __future__ import annotations

import math

import numpy as np

from .geometry import (
    DEFAULT_SIGMA,
    DegenerateGeometry,
    Pose,
    _jacobian,
    check_sigma,
    marks_array,
    predict_bearings,
    wrap_angle,
)

COT_LIMIT = 1e8
"""ToTal's bound on cot of a bearing difference (the difference is then below 1e-8 rad)."""

MIN_RELATIVE_D = 1e-10
"""ToTal's determinant D, relative to the squared circle centres, below which it is singular."""

EXACT_RESIDUAL = 1e-6
"""Largest residual, radians, of a bearing that :func:`triangulate3`'s pose reproduces."""

MIN_RELATIVE_EIGENVALUE = 1e-12
"""Smallest eigenvalue of the normalised information matrix, relative to its largest, of a pose
the measurements determine."""

_SINGULAR_TRIPLE = (
    "singular geometry: the vehicle is on the circle through the three marks (or on the "
    "line through collinear marks); ToTal's determinant D vanishes"
)


def triangulate3(bearings, marks, *, sigma: float = DEFAULT_SIGMA) -> Pose:
    """Pose from the bearings to three marks, closed form: the ToTal algorithm.

    With the marks relative to the second, x'_i = x_i - x_2, and T_ij = cot(beta_j - beta_i):

        x'_12 = x'_1 + T_12 y'_1,   y'_12 = y'_1 - T_12 x'_1
        x'_23 = x'_3 - T_23 y'_3,   y'_23 = y'_3 + T_23 x'_3
        x'_31 = (x'_3 + x'_1) + T_31 (y'_3 - y'_1),   y'_31 = (y'_3 + y'_1) - T_31 (x'_3 - x'_1)
        k'_31 = x'_1 x'_3 + y'_1 y'_3 + T_31 (x'_1 y'_3 - x'_3 y'_1)
        D = (x'_12 - x'_23)(y'_23 - y'_31) - (y'_12 - y'_23)(x'_23 - x'_31)
        x = x_2 + k'_31 (y'_12 - y'_23) / D,   y = y_2 + k'_31 (x'_23 - x'_12) / D

    (x'_ij, y'_ij) are the centres of the circles through two marks and the vehicle, shifted;
    D = 0 exactly when the vehicle is on the circle through the three marks (for collinear marks,
    the line through them). The heading is the circular mean of atan2(y_i - y, x_i - x) - beta_i.

    Parameters
    ----------
    bearings : array_like, shape (3,)
        Bearings to the marks, radians, vehicle frame, counter-clockwise positive.
    marks : array_like, shape (3, 2), or sequence of Mark
        The marks' floor positions, metres. Any order; collinear marks are fine unless the
        vehicle is on their line.
    sigma : float, keyword only
        Bearing noise, radians, for the covariance sigma^2 (J^T J)^-1 of the result.

    Returns
    -------
    Pose
        With ``chi2 = 0``, ``dof = 0``.

    Raises
    ------
    DegenerateGeometry
        The singular configuration (|D| below :data:`MIN_RELATIVE_D` of its terms), coinciding
        marks, or bearings no pose reproduces (e.g. permuted so that a mark would be behind).

    References
    ----------
    V. Pierlot and M. Van Droogenbroeck, "A New Three Object Triangulation Algorithm for Mobile
    Robot Positioning", IEEE Trans. Robotics 30(3), 566-577, 2014. Thesis App. A, eqs. A-2..A-4.

    Examples
    --------
    >>> p = triangulate3(np.radians([45.0, 135.0, -90.0]), [[1, 1], [-1, 1], [0, -1]])
    >>> round(p.x, 12) + 0.0, round(p.y, 12) + 0.0, round(p.heading, 12) + 0.0
    (0.0, 0.0, 0.0)
    """
    b = _bearing_array(bearings, "bearings", count=3)
    xy = marks_array(marks, "marks", count=3)
    sigma = check_sigma(sigma)
    x, y = _total(b, xy)
    params = np.array([x, y, _heading_from(b, xy, x, y)])
    residual = np.abs(wrap_angle(b - predict_bearings(params, xy)))
    if residual.max() > EXACT_RESIDUAL:
        raise DegenerateGeometry(
            "no pose reproduces these bearings to these marks (a residual of "
            f"{math.degrees(residual.max()):.3g}°); are the bearings in the marks' order?"
        )
    jac, _ = _jacobian(params, xy)
    return Pose(x, y, params[2], _inverse_information(jac.T @ jac / sigma**2))


def _total(b: np.ndarray, xy: np.ndarray) -> tuple[float, float]:
    """ToTal's position (Pierlot & Van Droogenbroeck 2014, Algorithm 1) for one triple."""
    x, y, ok = total_many(b[None, :], xy[None, :, :])
    if not ok[0]:
        raise DegenerateGeometry(_SINGULAR_TRIPLE)
    return float(x[0]), float(y[0])


def total_many(b: np.ndarray, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ToTal for many triples at once: positions and which triples are not singular.

    Parameters
    ----------
    b : ndarray, shape (T, 3)
        Bearings to each triple's marks, radians.
    xy : ndarray, shape (T, 3, 2)
        The marks, metres.

    Returns
    -------
    x, y : ndarray, shape (T,)
        Positions, metres (NaN where singular).
    ok : ndarray of bool, shape (T,)
        False where D vanishes relative to the circle centres (:data:`MIN_RELATIVE_D`).
    """
    x1, y1 = xy[:, 0, 0], xy[:, 0, 1]
    x2, y2 = xy[:, 1, 0], xy[:, 1, 1]
    x3, y3 = xy[:, 2, 0], xy[:, 2, 1]
    x1p, y1p, x3p, y3p = x1 - x2, y1 - y2, x3 - x2, y3 - y2
    t12 = _cot_many(b[:, 1] - b[:, 0])
    t23 = _cot_many(b[:, 2] - b[:, 1])
    t31 = _cot_many(b[:, 0] - b[:, 2])
    x12, y12 = x1p + t12 * y1p, y1p - t12 * x1p
    x23, y23 = x3p - t23 * y3p, y3p + t23 * x3p
    x31, y31 = (x3p + x1p) + t31 * (y3p - y1p), (y3p + y1p) - t31 * (x3p - x1p)
    k31 = x1p * x3p + y1p * y3p + t31 * (x1p * y3p - x3p * y1p)
    d = (x12 - x23) * (y23 - y31) - (y12 - y23) * (x23 - x31)
    # On the singular circle the three centres coincide, so D is compared with their size.
    size2 = np.maximum.reduce([x12 * x12 + y12 * y12, x23 * x23 + y23 * y23, x31 * x31 + y31 * y31])
    ok = np.abs(d) > MIN_RELATIVE_D * size2
    safe = np.where(ok, d, 1.0)
    x = np.where(ok, x2 + k31 * (y12 - y23) / safe, np.nan)
    y = np.where(ok, y2 + k31 * (x23 - x12) / safe, np.nan)
    return x, y, ok


def _cot_many(angle: np.ndarray) -> np.ndarray:
    """cot of angles, bounded by :data:`COT_LIMIT`."""
    s = np.sin(angle)
    s = np.where(np.abs(s) < 1.0 / COT_LIMIT, np.copysign(1.0 / COT_LIMIT, s), s)
    return np.cos(angle) / s


def _heading_from(b, xy, x, y):
    """The heading, radians, from the position (x, y): the circular mean of the marks' world
    directions minus their bearings ``b``.

    ``b`` (..., K) and ``xy`` (..., K, 2) for positions ``x``, ``y`` of shape (...): a float for
    one position, an array of T headings for T.
    """
    world = np.arctan2(xy[..., 1] - np.expand_dims(y, -1), xy[..., 0] - np.expand_dims(x, -1))
    heading = np.angle(np.sum(np.exp(1j * (world - b)), axis=-1))
    return float(heading) if np.ndim(heading) == 0 else heading


def _inverse_information(info: np.ndarray) -> np.ndarray:
    """The covariance from the information matrix, refusing a singular one."""
    d = np.sqrt(np.diag(info))
    if not np.all(d > 0):
        raise DegenerateGeometry("the measurements do not constrain every pose component")
    corr = info / np.outer(d, d)
    eig = np.linalg.eigvalsh(corr)
    if eig[0] <= MIN_RELATIVE_EIGENVALUE * eig[-1]:
        raise DegenerateGeometry(
            "the geometry is singular: the vehicle is (nearly) on the circle through the marks"
        )
    cov = np.linalg.inv(corr) / np.outer(d, d)
    return 0.5 * (cov + cov.T)


def _bearing_array(bearings, name: str, *, count: int | None = None) -> np.ndarray:
    """Bearings as a finite 1-d array, radians, of ``count`` values when given."""
    b = np.asarray(bearings, dtype=float)
    if b.ndim != 1:
        raise ValueError(f"The parameter `{name}` must be 1-dimensional, got shape {b.shape}")
    if count is not None and len(b) != count:
        raise ValueError(f"The parameter `{name}` must hold {count} bearings, got {len(b)}")
    if not np.all(np.isfinite(b)):
        raise ValueError(f"The parameter `{name}` must be finite, got {b}")
    return b
