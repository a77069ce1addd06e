"""The pose from bearings to three or more marks, or two and a distance (thesis App. A, §3.2.1).

The thesis names three methods (App. A): three bearings (:func:`triangulate3`, closed form, and
:func:`resect`, least squares for three or more with an outlier test), and two bearings and the
distance to one mark (:func:`resect_distance`, with :func:`distance_from_size`, §3.2.1). The
third, for frames with only one or two marks, is the fusion of consecutive frames with odometry
(:class:`~vislandmark.tracking.PoseFilter`, the further work of §7.2). The measurement model and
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
from .closed_form import (
    _SINGULAR_TRIPLE,
    COT_LIMIT,
    MIN_RELATIVE_D,
    _bearing_array,
    _heading_from,
    _inverse_information,
    total_many,
    triangulate3,
)
from .geometry import (
    DEFAULT_SIGMA,
    DegenerateGeometry,
    InconsistentBearings,
    Pose,
    _jacobian,
    check_sigma,
    marks_array,
    predict_bearings,
    predict_ranges,
    wrap_angle,
)
from .ranges import DISTANCE_SIGMA_FRACTION, Distances, distance_noise, measured_distances

__all__ = [
    "COT_LIMIT",
    "DEFAULT_ALPHA",
    "DISTANCE_SIGMA_FRACTION",
    "MAX_START_TRIPLES",
    "MIN_IDENTIFIABLE",
    "MIN_RELATIVE_D",
    "MIN_AHEAD",
    "MIN_STEP_FRACTION",
    "SAME_SOLUTION",
    "SINE_ROUNDING",
    "START_SCORE",
    "STEP_TOLERANCE",
    "distance_from_size",
    "resect",
    "resect_distance",
    "total_many",
    "triangulate3",
]

DEFAULT_ALPHA = 1e-3
"""Default significance of the residual test: a consistent set of bearings fails it 1 in 1000."""

MAX_START_TRIPLES = 20
"""Most triples of marks whose closed-form solutions :func:`resect` compares for its start."""

START_SCORE = 2.0
"""A triple's closed form whose median absolute residual over every mark is below this many
sigma is :func:`resect`'s start at once, without looking at the other triples."""

MIN_IDENTIFIABLE = 5
"""Fewest bearings among which the residual test can single out one wrong bearing: with four,
every normalised residual is the same."""

STEP_TOLERANCE = 1e-9
"""Gauss-Newton stops on a step below this: radians of heading, and of position relative to
1 m plus the marks' extent."""

MIN_STEP_FRACTION = 0.1
"""The step halving stops once the step is shortened below this fraction of the full step."""

SINE_ROUNDING = 1e-12
""":func:`resect_distance`: how far beyond +-1 the sine of its solution may be from rounding."""

MIN_AHEAD = 1e-12
""":func:`resect_distance`: how far ahead of the vehicle, along its ray, the other mark must be,
relative to the marks' separation."""

SAME_SOLUTION = 1e-9
""":func:`resect_distance`: two solutions nearer than this, relative to the marks' separation,
are one."""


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
    ranges=None,
    range_sigma=DISTANCE_SIGMA_FRACTION,
    max_iter: int = 30,
) -> Pose:
    """Least-squares pose from the bearings to three or more marks (or two, with a range),
    with an outlier test.

    Gauss-Newton on the wrapped residuals r_i = wrap(beta_i - h_i(x, y, heading)), with
    dh_i/d(x, y, heading) = ((y_i - y) / rho_i^2, -(x_i - x) / rho_i^2, -1), started from the
    closed form (:func:`total_many` on the triple whose pose fits every bearing best, see
    :data:`START_SCORE`) or from ``prior``. The covariance is sigma^2 (J^T J)^-1 at the solution.

    Residual test: chi^2 = sum (r_i / sigma)^2 against the chi-square quantile of ``1 - alpha``
    for N - 3 degrees of freedom. When it fails with five or more bearings left, the one whose
    removal gives the smallest chi^2 is dropped (``Pose.rejected``) if that fit passes and no
    other removal does, and the test repeats; four bearings raise (a wrong one is detectable,
    not identifiable).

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
    distance, distance_index, distance_sigma : keyword only
        A measured distance (metres, :func:`distance_from_size`) to mark ``distance_index``,
        one more measurement, and its noise (metres; default 5 % of ``distance``).
    ranges, range_sigma : keyword only
        Measured horizontal ranges to the marks (metres, NaN where none; not with
        ``distance``), each one more measurement dropped with its mark's bearing by the
        residual test, and their noise as a fraction of each range (default 5 %): one
        fraction, or one a mark (:attr:`~vislandmark.pose.apparent.ApparentRanges.fraction`).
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
    dist = measured_distances(
        len(b), (distance, distance_index, distance_sigma), (ranges, range_sigma)
    )
    _check_determined(b, xy, dist)
    fit, rejected = _fit_rejecting(b, xy, sigma, dist, _prior_vector(prior), alpha, max_iter)
    return fit.pose(rejected)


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
    distance_sigma = distance_noise(distance, distance_sigma)
    if distance_sigma <= 0:
        raise ValueError(f"The parameter `distance_sigma` must be positive, got {distance_sigma}")
    _check_distinct(xy)
    params = _nearest(_distance_solutions(b, xy, distance, index), prior)
    _, bearing_rows = _whitened(params, b, xy, sigma, None)
    _, range_row = predict_ranges(params, xy[index, None])
    whitened = np.vstack([bearing_rows, range_row / distance_sigma])
    return Pose(params[0], params[1], params[2], _inverse_information(whitened.T @ whitened))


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

    def passes(self, alpha: float) -> bool:
        """Whether chi^2 is within the quantile of ``1 - alpha`` for its dof."""
        return self.chi2 <= chi2_quantile(1 - alpha, self.dof)

    def pose(self, rejected: Sequence[int]) -> Pose:
        """The fit as a Pose, with the bearings the residual test dropped."""
        x, y, heading = self.params
        return Pose(x, y, heading, self.cov, tuple(rejected), self.chi2, self.dof)


def _check_determined(b: np.ndarray, xy: np.ndarray, dist: Distances | None) -> None:
    """Refuse too few measurements for the three unknowns, and coinciding marks."""
    if len(b) < 2 or (len(b) < 3 and dist is None):
        raise DegenerateGeometry(
            f"{len(b)} bearing(s) leave the pose underdetermined: give three marks, a distance "
            "(resect_distance), or fuse frames with PoseFilter"
        )
    _check_distinct(xy)


def _fit_rejecting(b, xy, sigma, dist, start, alpha, max_iter) -> tuple[_Fit, list[int]]:
    """The fit of every bearing, wrong ones dropped one at a time while the residual test fails.

    Returns the final fit and the indexes of the dropped bearings, in the order dropped.
    """
    active = list(range(len(b)))
    fit = _fit_subset(b, xy, sigma, dist, active, start, max_iter)
    rejected: list[int] = []
    while fit.dof > 0 and not fit.passes(alpha):
        if len(active) < MIN_IDENTIFIABLE:
            raise InconsistentBearings(
                f"the bearings do not fit one pose (chi2 = {fit.chi2:.3g} for {fit.dof} degree(s) "
                f"of freedom, limit {chi2_quantile(1 - alpha, fit.dof):.3g}) and with "
                f"{len(active)} marks the wrong one cannot be identified"
            )
        failed = fit
        fit, drop = _without_wrong(b, xy, sigma, dist, active, alpha, max_iter, failed)
        active.remove(drop)
        rejected.append(drop)
    return fit, rejected


def _without_wrong(b, xy, sigma, dist, active, alpha, max_iter, failed) -> tuple[_Fit, int]:
    """The fit that passes with one bearing of ``active`` left out, and that bearing's index.

    Raises InconsistentBearings unless exactly one removal passes (``failed`` is the fit of all
    of ``active``, for the message).
    """
    trials = []
    for i in active:
        rest = [j for j in active if j != i]
        try:
            trials.append((_fit_subset(b, xy, sigma, dist, rest, None, max_iter), i))
        except DegenerateGeometry:
            continue
    trials.sort(key=lambda t: t[0].chi2)
    passing = [t for t in trials if t[0].passes(alpha)]
    if len(passing) != 1:
        raise InconsistentBearings(
            f"the bearings do not fit one pose (chi2 = {failed.chi2:.3g}, {failed.dof} dof) and "
            f"{len(passing)} different marks could be the wrong one"
        )
    return passing[0]


def _fit_subset(b, xy, sigma, dist, active, start, max_iter) -> _Fit:
    """Gauss-Newton on the marks ``active`` (and the distance, if to one of them)."""
    idx = np.asarray(active)
    sub_b, sub_xy = b[idx], xy[idx]
    sub_dist = None if dist is None else dist.within(active)
    n_meas = len(idx) + (0 if sub_dist is None else len(sub_dist.index))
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
    first triple, in the order of :func:`itertools.combinations`, scoring under
    :data:`START_SCORE` sigma is taken, else the best.
    """
    if len(b) == 2:
        if len(dist.index) == 1:
            return resect_distance(
                b, xy, dist.value[0], dist.index[0], distance_sigma=dist.sigma[0]
            ).vector
        solutions = _distance_solutions(b, xy, dist.value[0], dist.index[0])
        costs = [float(np.sum(_whitened(p, b, xy, sigma, dist)[0] ** 2)) for p in solutions]
        return solutions[int(np.argmin(costs))]
    combos = itertools.combinations(range(len(b)), 3)
    triples = np.array(list(itertools.islice(combos, MAX_START_TRIPLES)))
    x, y, ok = total_many(b[triples], xy[triples])
    if not ok.any():
        raise DegenerateGeometry(f"every triple of marks is singular ({_SINGULAR_TRIPLE})")
    headings = _heading_from(b[triples[ok]], xy[triples[ok]], x[ok], y[ok])
    starts = np.column_stack([x[ok], y[ok], headings])
    if len(b) == 3:
        return starts[0]
    score = np.median(np.abs(wrap_angle(b - predict_bearings(starts[:, None], xy))), axis=1)
    good = np.flatnonzero(score < START_SCORE * sigma)
    return starts[good[0] if len(good) else np.argmin(score)]


def _gauss_newton(b, xy, sigma, dist, params, max_iter) -> np.ndarray:
    """Gauss-Newton from ``params`` with step halving, until the step is below
    :data:`STEP_TOLERANCE`."""
    scale = 1.0 + float(np.max(np.abs(xy)))
    r, j = _whitened(params, b, xy, sigma, dist)
    cost = float(r @ r)
    for _ in range(max_iter):
        try:
            step = np.linalg.solve(j.T @ j, j.T @ r)
        except np.linalg.LinAlgError:
            raise DegenerateGeometry("the normal equations are singular") from None
        if math.hypot(step[0], step[1]) < STEP_TOLERANCE * scale and abs(step[2]) < STEP_TOLERANCE:
            params = params + step
            params[2] = wrap_angle(params[2])
            break
        t = 1.0
        while True:
            trial = params + t * step
            trial[2] = wrap_angle(trial[2])
            r_new, j_new = _whitened(trial, b, xy, sigma, dist)
            new_cost = float(r_new @ r_new)
            if new_cost <= cost or t < MIN_STEP_FRACTION:
                break
            t *= 0.5
        if new_cost > cost:
            break
        params, r, j, cost = trial, r_new, j_new, new_cost
    return params


def _whitened(params, b, xy, sigma, dist: Distances | None):
    """Residuals (measured minus predicted) and the Jacobian of the prediction, over their noise:
    the bearings to ``xy``, then the distance when given."""
    jac, predicted = _jacobian(params, xy)
    r = wrap_angle(b - predicted) / sigma
    j = jac / sigma
    if dist is not None:
        rows, jac_rows = [], []
        for k, d, ds in zip(*dist):
            delta = xy[k] - params[:2]
            rng = math.hypot(delta[0], delta[1])
            rows.append((d - rng) / ds)
            jac_rows.append([-delta[0] / rng / ds, -delta[1] / rng / ds, 0.0])
        r = np.append(r, rows)
        j = np.vstack([j, jac_rows])
    return r, j


def _check_distinct(xy: np.ndarray) -> None:
    """Refuse two marks at the same place."""
    for i, j in itertools.combinations(range(len(xy)), 2):
        if np.array_equal(xy[i], xy[j]):
            raise DegenerateGeometry(f"marks {i} and {j} coincide at {tuple(xy[i].tolist())}")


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


def _distance_solutions(b, xy, distance: float, index: int) -> list[np.ndarray]:
    """The poses (x, y, heading) at ``distance`` from mark ``index`` that see the two marks at
    the bearings ``b`` with the other mark ahead: one or two (:func:`resect_distance`)."""
    other = 1 - index
    delta = xy[other] - xy[index]
    sep = float(np.hypot(*delta))
    g = math.atan2(delta[1], delta[0])
    phi = float(b[other] - b[index])
    q = -distance * math.sin(phi) / sep
    if abs(q) > 1 + SINE_ROUNDING:
        raise InconsistentBearings(
            f"no pose is {distance:.3g} m from mark {index} and sees the two marks "
            f"{math.degrees(abs(wrap_angle(phi))):.3g}° apart ({sep:.3g} m between them)"
        )
    q = max(-1.0, min(1.0, q))
    solutions: list[np.ndarray] = []
    for psi in (g - phi + math.asin(q), g - phi + math.pi - math.asin(q)):
        pos = xy[index] - distance * np.array([math.cos(psi), math.sin(psi)])
        ahead = np.dot(xy[other] - pos, [math.cos(psi + phi), math.sin(psi + phi)])
        if ahead > MIN_AHEAD * sep:
            params = np.array([pos[0], pos[1], wrap_angle(psi - b[index])])
            if all(np.linalg.norm(params[:2] - c[:2]) > SAME_SOLUTION * sep for c in solutions):
                solutions.append(params)
    if not solutions:
        raise InconsistentBearings("no pose in front of both marks fits the distance and bearings")
    return solutions


def _nearest(solutions: list[np.ndarray], prior) -> np.ndarray:
    """The one solution, or of two the nearer to ``prior``; two and no prior raise."""
    if len(solutions) == 1:
        return solutions[0]
    start = _prior_vector(prior)
    if start is None:
        a, c = solutions
        raise DegenerateGeometry(
            "two poses fit two bearings and the distance: "
            f"({a[0]:.3f}, {a[1]:.3f}, {math.degrees(a[2]):.1f}°) and "
            f"({c[0]:.3f}, {c[1]:.3f}, {math.degrees(c[2]):.1f}°); give a prior"
        )
    return min(solutions, key=lambda c: _pose_distance(c, start))


def _pose_distance(params: np.ndarray, start: np.ndarray) -> float:
    """Distance between two poses: metres of position plus radians of heading."""
    return float(np.hypot(*(params[:2] - start[:2])) + abs(wrap_angle(params[2] - start[2])))
