"""The pose from bearings to three or more marks, or two and a distance (thesis App. A, §3.2.1).

The thesis names three methods (App. A): three bearings (:func:`triangulate3`, closed form, and
:func:`resect`, least squares for three or more with an outlier test), and two bearings and the
distance to one mark (:func:`resect_distance`, with :func:`distance_from_size`, §3.2.1). The
third, for frames with only one or two marks, is the fusion of consecutive frames with odometry
(:class:`~vislandmark.pose.PoseFilter`, the further work of §7.2). The measurement model and
the frames are those of :mod:`vislandmark.pose.geometry`.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._stats import chi2_quantile
from .._validate import check_int, check_number
from .geometry import (
    DEFAULT_SIGMA,
    DegenerateGeometry,
    InconsistentBearings,
    Pose,
    _jacobian,
    check_sigma,
    marks_array,
    wrap_angle,
)

DEFAULT_ALPHA = 1e-3
"""Default significance of the residual test: a consistent set of bearings fails it 1 in 1000."""

COT_LIMIT = 1e8
"""ToTal's bound on cot of a bearing difference (the difference is then below 1e-8 rad)."""

MIN_RELATIVE_D = 1e-10
"""ToTal's determinant D, relative to the squared circle centres, below which it is singular."""

MAX_START_TRIPLES = 20
"""Most triples of marks whose closed-form solutions :func:`resect` compares for its start."""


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
    heading = _heading_from(b, xy, x, y)
    residual = np.abs(wrap_angle(b - (np.arctan2(xy[:, 1] - y, xy[:, 0] - x) - heading)))
    if residual.max() > 1e-6:
        raise DegenerateGeometry(
            "no pose reproduces these bearings to these marks (a residual of "
            f"{math.degrees(residual.max()):.3g}°); are the bearings in the marks' order?"
        )
    cov = _covariance(np.array([x, y, heading]), xy, sigma)
    return Pose(x, y, heading, cov)


def resect(
    bearings,
    marks,
    sigma: float = DEFAULT_SIGMA,
    *,
    prior: Pose | Sequence[float] | None = None,
    alpha: float = DEFAULT_ALPHA,
    distance: float | None = None,
    distance_index: int = 0,
    distance_sigma: float | None = None,
    max_iter: int = 30,
) -> Pose:
    """Least-squares pose from the bearings to three or more marks, with an outlier test.

    Gauss-Newton on the wrapped residuals r_i = wrap(beta_i - h_i(x, y, heading)), with
    dh_i/d(x, y, heading) = ((y_i - y) / rho_i^2, -(x_i - x) / rho_i^2, -1), started from the
    closed form (:func:`triangulate3` on the first triple that is not singular) or from
    ``prior``. The covariance is sigma^2 (J^T J)^-1 at the solution.

    Residual test: chi^2 = sum (r_i / sigma)^2 is compared with the chi-square quantile of
    ``1 - alpha`` for N - 3 degrees of freedom. When it fails and five or more bearings are left,
    each bearing is left out in turn; the one whose removal gives the smallest chi^2 is dropped
    (reported in ``Pose.rejected``) if that fit passes and no other removal does, and the test
    repeats. With four bearings a wrong one is detectable but not identifiable (every normalised
    residual is the same), so that case raises.

    Parameters
    ----------
    bearings : array_like, shape (N,)
        Bearings to the marks, radians, vehicle frame.
    marks : array_like, shape (N, 2), or sequence of Mark
        The marks' floor positions, metres.
    sigma : float
        Bearing noise, radians, 1-sigma (default 0.5°).
    prior : Pose or (x, y, heading), keyword only
        Starting point instead of the closed form.
    alpha : float, keyword only
        Significance of the residual test, in (0, 1).
    distance : float, keyword only
        Measured distance to mark ``distance_index``, metres (see :func:`distance_from_size`);
        adds one measurement, which makes two marks enough.
    distance_index : int, keyword only
        Which mark the distance is to.
    distance_sigma : float, keyword only
        Its noise, metres; default 5 % of ``distance``.
    max_iter : int, keyword only
        Gauss-Newton iterations at most.

    Returns
    -------
    Pose
        With ``rejected``, ``chi2`` and ``dof`` of the final fit.

    Raises
    ------
    DegenerateGeometry
        Fewer than three marks without a distance (underdetermined), the singular geometry, or
        coinciding marks.
    InconsistentBearings
        The residual test fails and no single wrong bearing can be identified.

    References
    ----------
    Thesis App. A, eqs. A-1..A-4 (first method, three or more marks); Pierlot & Van
    Droogenbroeck 2014 for the start.
    """
    b = _bearing_array(bearings, "bearings")
    xy = marks_array(marks, "marks", count=len(b))
    sigma = check_sigma(sigma)
    alpha = check_number(alpha, "alpha", low=1e-15, high=0.5)
    max_iter = check_int(max_iter, "max_iter", low=1)
    dist = None
    if distance is not None:
        distance_index = check_int(distance_index, "distance_index", low=0, high=len(b) - 1)
        distance = check_number(distance, "distance", low=0.0)
        if distance_sigma is None:
            distance_sigma = 0.05 * distance
        distance_sigma = check_number(distance_sigma, "distance_sigma")
        if distance <= 0 or distance_sigma <= 0:
            raise ValueError("The parameters `distance` and `distance_sigma` must be positive")
        dist = (distance_index, distance, distance_sigma)
    if len(b) < 2 or (len(b) < 3 and dist is None):
        raise DegenerateGeometry(
            f"{len(b)} bearing(s) leave the pose underdetermined: give three marks, a distance "
            "(resect_distance), or fuse frames with PoseFilter"
        )
    _check_distinct(xy)
    start = _prior_vector(prior)
    active = list(range(len(b)))
    fit = _fit_subset(b, xy, sigma, dist, active, start, max_iter)
    rejected: list[int] = []
    while fit.dof > 0 and fit.chi2 > chi2_quantile(1 - alpha, fit.dof):
        if len(active) < 5:
            raise InconsistentBearings(
                f"the bearings do not fit one pose (chi2 = {fit.chi2:.3g} for {fit.dof} degree(s) "
                f"of freedom, limit {chi2_quantile(1 - alpha, fit.dof):.3g}) and with "
                f"{len(active)} marks the wrong one cannot be identified"
            )
        trials = []
        for i in active:
            rest = [j for j in active if j != i]
            try:
                trials.append((_fit_subset(b, xy, sigma, dist, rest, None, max_iter), i))
            except DegenerateGeometry:
                continue
        trials.sort(key=lambda t: t[0].chi2)
        passing = [t for t in trials if t[0].chi2 <= chi2_quantile(1 - alpha, t[0].dof)]
        if len(passing) != 1:
            raise InconsistentBearings(
                f"the bearings do not fit one pose (chi2 = {fit.chi2:.3g}, {fit.dof} dof) and "
                f"{len(passing)} different marks could be the wrong one"
            )
        fit, drop = passing[0]
        active.remove(drop)
        rejected.append(drop)
    return Pose(
        fit.params[0], fit.params[1], fit.params[2], fit.cov, tuple(rejected), fit.chi2, fit.dof
    )


def resect_distance(
    bearings,
    marks,
    distance: float,
    index: int = 0,
    *,
    sigma: float = DEFAULT_SIGMA,
    distance_sigma: float | None = None,
    prior: Pose | Sequence[float] | None = None,
) -> Pose:
    """Pose from the bearings to two marks and the distance to one of them (thesis §3.2.1).

    The vehicle is at distance d from mark k, in world direction psi = heading + beta_k; the other
    mark o is then seen at psi + phi, phi = beta_o - beta_k. With Delta = m_o - m_k = L (cos g,
    sin g), the condition that m_o lies on that ray is

        sin(psi + phi - g) = -d sin(phi) / L

    whose two roots are kept when m_o is in front (not behind) of the vehicle along the ray.
    Both roots survive when the distance exceeds the marks' separation (the ambiguous case of
    the triangle with two sides and a non-included angle); then ``prior`` decides.

    Parameters
    ----------
    bearings : array_like, shape (2,)
        Bearings to the two marks, radians, vehicle frame.
    marks : array_like, shape (2, 2), or sequence of Mark
        Their floor positions, metres.
    distance : float
        Distance from the vehicle (camera) to mark ``index``, metres, positive.
    index : int
        0 or 1: which mark the distance is to.
    sigma : float, keyword only
        Bearing noise, radians.
    distance_sigma : float, keyword only
        Distance noise, metres; default 5 % of ``distance``.
    prior : Pose or (x, y, heading), keyword only
        Picks the nearer of two solutions.

    Returns
    -------
    Pose
        Covariance (J^T W J)^-1 from the two bearings and the distance.

    Raises
    ------
    DegenerateGeometry
        Two solutions and no prior; the marks coincide; the solution is tangent (infinitely
        sensitive).
    InconsistentBearings
        No pose has that distance and those bearings.

    References
    ----------
    Thesis §3.2.1 and App. A (second method).
    """
    b = _bearing_array(bearings, "bearings", count=2)
    xy = marks_array(marks, "marks", count=2)
    index = check_int(index, "index", low=0, high=1)
    distance = check_number(distance, "distance")
    if distance <= 0:
        raise ValueError(f"The parameter `distance` must be positive (metres), got {distance}")
    sigma = check_sigma(sigma)
    if distance_sigma is None:
        distance_sigma = 0.05 * distance
    distance_sigma = check_number(distance_sigma, "distance_sigma")
    if distance_sigma <= 0:
        raise ValueError(f"The parameter `distance_sigma` must be positive, got {distance_sigma}")
    _check_distinct(xy)
    other = 1 - index
    delta = xy[other] - xy[index]
    sep = float(np.hypot(*delta))
    g = math.atan2(delta[1], delta[0])
    phi = float(b[other] - b[index])
    q = -distance * math.sin(phi) / sep
    if abs(q) > 1 + 1e-12:
        raise InconsistentBearings(
            f"no pose is {distance:.3g} m from mark {index} and sees the two marks "
            f"{math.degrees(abs(wrap_angle(phi))):.3g}° apart ({sep:.3g} m between them)"
        )
    q = max(-1.0, min(1.0, q))
    candidates = []
    for psi in (g - phi + math.asin(q), g - phi + math.pi - math.asin(q)):
        pos = xy[index] - distance * np.array([math.cos(psi), math.sin(psi)])
        ahead = np.dot(xy[other] - pos, [math.cos(psi + phi), math.sin(psi + phi)])
        if ahead > 1e-12 * sep:
            params = np.array([pos[0], pos[1], wrap_angle(psi - b[index])])
            if all(np.linalg.norm(params[:2] - c[:2]) > 1e-9 * sep for c in candidates):
                candidates.append(params)
    if not candidates:
        raise InconsistentBearings("no pose in front of both marks fits the distance and bearings")
    if len(candidates) == 2:
        start = _prior_vector(prior)
        if start is None:
            a, c = candidates
            raise DegenerateGeometry(
                "two poses fit two bearings and the distance: "
                f"({a[0]:.3f}, {a[1]:.3f}, {math.degrees(a[2]):.1f}°) and "
                f"({c[0]:.3f}, {c[1]:.3f}, {math.degrees(c[2]):.1f}°); give a prior"
            )
        candidates.sort(key=lambda c: _pose_distance(c, start))
    params = candidates[0]
    jac, _ = _jacobian(params, xy)
    rng = np.hypot(*(xy[index] - params[:2]))
    drow = np.array([-(xy[index, 0] - params[0]) / rng, -(xy[index, 1] - params[1]) / rng, 0.0])
    whitened = np.vstack([jac / sigma, drow / distance_sigma])
    cov = _inverse_information(whitened.T @ whitened)
    return Pose(params[0], params[1], params[2], cov)


def distance_from_size(size_m: float, size_px: float, focal_px: float) -> float:
    """Distance to a mark of known size from its size in the image, metres.

    d = f * S / s (pinhole): S the mark's width (or height), metres; s its width (height) in the
    image, pixels; f the focal length along the same axis (``Camera.fx`` for widths, ``fy`` for
    heights). This is the depth along the optical axis for a mark facing the camera; for a mark
    off-axis by an angle b, the distance along the ray is d / cos(b).

    References
    ----------
    Thesis §3.2.1 and App. A: "the width or height of the target in the image plane".

    Examples
    --------
    >>> round(distance_from_size(0.1, 20.0, 929.3), 4)
    4.6465
    """
    size_m = check_number(size_m, "size_m")
    size_px = check_number(size_px, "size_px")
    focal_px = check_number(focal_px, "focal_px")
    for name, value in (("size_m", size_m), ("size_px", size_px), ("focal_px", focal_px)):
        if value <= 0:
            raise ValueError(f"The parameter `{name}` must be positive, got {value}")
    return focal_px * size_m / size_px


@dataclass(frozen=True)
class _Fit:
    """One least-squares fit: (x, y, heading), its covariance, chi^2 and its dof."""

    params: np.ndarray
    cov: np.ndarray
    chi2: float
    dof: int


def _fit_subset(b, xy, sigma, dist, active, start, max_iter) -> _Fit:
    """Gauss-Newton on the marks ``active`` (and the distance, if to one of them)."""
    idx = np.asarray(active)
    sub_b, sub_xy = b[idx], xy[idx]
    sub_dist = None
    if dist is not None and dist[0] in active:
        sub_dist = (active.index(dist[0]), dist[1], dist[2])
    n_meas = len(idx) + (sub_dist is not None)
    if n_meas < 3:
        raise DegenerateGeometry(f"{n_meas} measurements leave the pose underdetermined")
    if start is None:
        start = _closed_form_start(sub_b, sub_xy, sub_dist, sigma)
    params = _gauss_newton(sub_b, sub_xy, sigma, sub_dist, np.asarray(start, float), max_iter)
    r, whitened = _whitened(params, sub_b, sub_xy, sigma, sub_dist)
    cov = _inverse_information(whitened.T @ whitened)
    return _Fit(params, cov, float(r @ r), n_meas - 3)


def _closed_form_start(b, xy, dist, sigma) -> np.ndarray:
    """The ToTal solution of the triple whose pose best fits all the bearings.

    Triples are scored by the median absolute residual over every mark (least median of
    squares), so that neither a near-singular triple nor one wrong bearing spoils the start; the
    first triple scoring under 2 sigma is taken at once.
    """
    if len(b) == 2:
        k, d, ds = dist
        return resect_distance(b, xy, d, k, distance_sigma=ds).vector
    best, best_score, last = None, math.inf, None
    for triple in itertools.islice(itertools.combinations(range(len(b)), 3), MAX_START_TRIPLES):
        t = list(triple)
        try:
            x, y = _total(b[t], xy[t])
        except DegenerateGeometry as exc:
            last = exc
            continue
        params = np.array([x, y, _heading_from(b[t], xy[t], x, y)])
        dx, dy = xy[:, 0] - x, xy[:, 1] - y
        if len(b) == 3:
            return params
        score = float(np.median(np.abs(wrap_angle(b - np.arctan2(dy, dx) + params[2]))))
        if score < 2 * sigma:
            return params
        if score < best_score:
            best, best_score = params, score
    if best is None:
        raise DegenerateGeometry(f"every triple of marks is singular ({last})")
    return best


def _gauss_newton(b, xy, sigma, dist, params, max_iter) -> np.ndarray:
    """Gauss-Newton from ``params`` with step halving; stops when the step is below 1e-9."""
    scale = 1.0 + float(np.max(np.abs(xy)))
    r, j = _whitened(params, b, xy, sigma, dist)
    cost = float(r @ r)
    for _ in range(max_iter):
        try:
            step = np.linalg.solve(j.T @ j, j.T @ r)
        except np.linalg.LinAlgError:
            raise DegenerateGeometry("the normal equations are singular") from None
        if math.hypot(step[0], step[1]) < 1e-9 * scale and abs(step[2]) < 1e-9:
            params = params + step
            params[2] = wrap_angle(params[2])
            break
        t = 1.0
        while True:
            trial = params + t * step
            trial[2] = wrap_angle(trial[2])
            r_new, j_new = _whitened(trial, b, xy, sigma, dist)
            new_cost = float(r_new @ r_new)
            if new_cost <= cost or t < 0.1:
                break
            t *= 0.5
        if new_cost > cost:
            break
        params, r, j, cost = trial, r_new, j_new, new_cost
    return params


def _whitened(params, b, xy, sigma, dist):
    """Residuals (measured minus predicted) and the Jacobian of the prediction, over sigma."""
    jac, predicted = _jacobian(params, xy)
    r = wrap_angle(b - predicted) / sigma
    j = jac / sigma
    if dist is not None:
        k, d, ds = dist
        delta = xy[k] - params[:2]
        rng = math.hypot(delta[0], delta[1])
        r = np.append(r, (d - rng) / ds)
        j = np.vstack([j, [-delta[0] / rng / ds, -delta[1] / rng / ds, 0.0]])
    return r, j


def _covariance(params, xy, sigma) -> np.ndarray:
    """sigma^2 (J^T J)^-1 of the bearings to ``xy`` at ``params``."""
    jac, _ = _jacobian(params, xy)
    return _inverse_information(jac.T @ jac / sigma**2)


def _inverse_information(info: np.ndarray) -> np.ndarray:
    """The covariance from the information matrix, refusing a singular one."""
    d = np.sqrt(np.diag(info))
    if not np.all(d > 0):
        raise DegenerateGeometry("the measurements do not constrain every pose component")
    corr = info / np.outer(d, d)
    eig = np.linalg.eigvalsh(corr)
    if eig[0] <= 1e-12 * eig[-1]:
        raise DegenerateGeometry(
            "the geometry is singular: the vehicle is (nearly) on the circle through the marks"
        )
    cov = np.linalg.inv(corr) / np.outer(d, d)
    return 0.5 * (cov + cov.T)


def _total(b: np.ndarray, xy: np.ndarray) -> tuple[float, float]:
    """ToTal's position (Pierlot & Van Droogenbroeck 2014, Algorithm 1) for one triple."""
    x, y, ok = total_many(b[None, :], xy[None, :, :])
    if not ok[0]:
        raise DegenerateGeometry(
            "singular geometry: the vehicle is on the circle through the three marks (or on the "
            "line through collinear marks); ToTal's determinant D vanishes"
        )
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


def _cot(angle: float) -> float:
    """cot(angle), bounded by :data:`COT_LIMIT`."""
    s = math.sin(angle)
    if abs(s) < 1.0 / COT_LIMIT:
        s = math.copysign(1.0 / COT_LIMIT, s)
    return math.cos(angle) / s


def _heading_from(b, xy, x, y) -> float:
    """The heading from (x, y): the circular mean of world direction minus bearing."""
    world = np.arctan2(xy[:, 1] - y, xy[:, 0] - x)
    return float(np.angle(np.sum(np.exp(1j * (world - b)))))


def _check_distinct(xy: np.ndarray) -> None:
    """Refuse two marks at the same place."""
    for i, j in itertools.combinations(range(len(xy)), 2):
        if np.array_equal(xy[i], xy[j]):
            raise DegenerateGeometry(f"marks {i} and {j} coincide at {tuple(xy[i].tolist())}")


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


def _prior_vector(prior) -> np.ndarray | None:
    """(x, y, heading) of a Pose or a sequence, or None."""
    if prior is None:
        return None
    if isinstance(prior, Pose):
        return prior.vector
    try:
        vec = np.asarray(prior, dtype=float).reshape(3)
    except (TypeError, ValueError):
        raise TypeError(
            f"The parameter `prior` must be a Pose or (x, y, heading), got {prior!r}"
        ) from None
    if not np.all(np.isfinite(vec)):
        raise ValueError(f"The parameter `prior` must be finite, got {vec}")
    return vec


def _pose_distance(params: np.ndarray, start: np.ndarray) -> float:
    """Distance between two poses: metres of position plus radians of heading."""
    return float(np.hypot(*(params[:2] - start[:2])) + abs(wrap_angle(params[2] - start[2])))
