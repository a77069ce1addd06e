"""Vehicle pose from bearings to mapped marks, and odometry fusion (thesis App. A, §3.2.1, §7.2).

Frames and units
----------------
Floor (world) frame
    x, y on the floor, metres; a heading is counter-clockwise from +x, radians (ROS REP 103).
Vehicle frame
    x forward, y left; a bearing is the angle of a mark from the vehicle's forward axis,
    counter-clockwise positive, radians, as :meth:`vislandmark.camera.Camera.bearings` gives it.

The measurement model of every solver here is

    beta_i = atan2(y_i - y, x_i - x) - heading        (wrapped to [-pi, pi))

for a mark at (x_i, y_i) seen from the pose (x, y, heading). It is eqs. A-2 to A-4 of the thesis
written in one form for every mark (the thesis measures angles from the y axis and mixes signs).

The thesis names three methods (App. A): three bearings (:func:`triangulate3`, and
:func:`resect` for three or more), two bearings and the distance to one mark
(:func:`resect_distance`, §3.2.1), and, for frames with only one or two marks, the fusion of
consecutive frames with odometry (:class:`PoseFilter`, the further work of §7.2).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from .._validate import check_int, check_number
from .._yamlfile import read_yaml_mapping
from .camera import Camera

DEFAULT_SIGMA = math.radians(0.5)
"""Default bearing noise, radians (1-sigma): half a degree, a few pixels of the thesis camera."""

DEFAULT_ALPHA = 1e-3
"""Default significance of the residual test: a consistent set of bearings fails it 1 in 1000."""

DEFAULT_GATE = 9.0
"""Default Mahalanobis gate (squared, chi-square with 1 degree of freedom): 3 sigma."""

COT_LIMIT = 1e8
"""ToTal's bound on cot of a bearing difference (the difference is then below 1e-8 rad)."""

MIN_RELATIVE_D = 1e-10
"""ToTal's determinant D, relative to the squared circle centres, below which it is singular."""

MAX_START_TRIPLES = 20
"""Most triples of marks whose closed-form solutions :func:`resect` compares for its start."""

MAX_ASSIGNMENTS = 5000
"""Most mark assignments :func:`locate` tries without a prior before refusing."""


class DegenerateGeometry(ValueError):
    """The marks and bearings do not determine the pose.

    Raised for the singular configurations (the vehicle on the circle through three marks, which
    includes the line through collinear marks), too few marks, coinciding marks, or two poses
    that fit the measurements equally well. Never replaced by a guess.
    """


class InconsistentBearings(ValueError):
    """No pose fits the bearings within their noise, and the wrong one cannot be singled out."""


# --------------------------------------------------------------------------------------------
# Map of marks


@dataclass(frozen=True)
class Mark:
    """One mapped guide mark.

    Parameters
    ----------
    id : str
        Unique name of this mark on the map.
    target : str
        The target (as the recognizer reports it) that stands here; several marks may share one.
    x, y : float
        Position on the floor, metres, floor frame.
    height : float or None
        Height of the mark's centre above the floor, metres, when known.
    facing : float or None
        Direction the mark's face points, radians counter-clockwise from +x, when known. A mark
        is only visible from the half-plane in front of it.
    """

    id: str
    target: str
    x: float
    y: float
    height: float | None = None
    facing: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.id, str) or not self.id:
            raise TypeError(f"The parameter `id` must be a non-empty string, got {self.id!r}")
        if not isinstance(self.target, str) or not self.target:
            raise TypeError(
                f"The parameter `target` must be a non-empty string, got {self.target!r}"
            )
        object.__setattr__(self, "x", check_number(self.x, "x"))
        object.__setattr__(self, "y", check_number(self.y, "y"))
        if self.height is not None:
            object.__setattr__(self, "height", check_number(self.height, "height"))
        if self.facing is not None:
            object.__setattr__(self, "facing", check_number(self.facing, "facing"))

    @property
    def xy(self) -> tuple[float, float]:
        """(x, y), metres."""
        return (self.x, self.y)

    def faces(self, x: float, y: float) -> bool:
        """Whether the floor point (x, y) lies in front of the mark (always True without facing)."""
        if self.facing is None:
            return True
        return (x - self.x) * math.cos(self.facing) + (y - self.y) * math.sin(self.facing) > 0


_MAP_KEYS = ("name", "description", "marks")
_MARK_KEYS = ("id", "target", "x", "y", "height", "facing")


@dataclass(frozen=True)
class MarkMap:
    """The map of guide marks: where each mark stands on the floor.

    Parameters
    ----------
    marks : sequence of Mark
        The marks; ids must be unique. The same target may stand at several places.
    name, description : str
        Free text.

    Examples
    --------
    >>> m = MarkMap([Mark("A", "plate", 0.0, 3.0), Mark("B", "plate", 2.0, 3.0)])
    >>> [k.id for k in m.of_target("plate")], m.xy.shape
    (['A', 'B'], (2, 2))
    """

    marks: tuple[Mark, ...]
    name: str = ""
    description: str = ""

    def __post_init__(self) -> None:
        marks = tuple(self.marks)
        seen: dict[str, int] = {}
        for i, mark in enumerate(marks):
            if not isinstance(mark, Mark):
                raise TypeError(f"The parameter `marks[{i}]` must be a Mark, got {mark!r}")
            if mark.id in seen:
                raise ValueError(
                    f"The parameter `marks[{i}]` repeats the id {mark.id!r} "
                    f"of marks[{seen[mark.id]}]"
                )
            seen[mark.id] = i
        object.__setattr__(self, "marks", marks)

    @classmethod
    def load(cls, path: str | Path) -> MarkMap:
        """Read a map from YAML.

        The file holds ``marks:``, a list of mappings with keys ``id`` (string or integer),
        ``target`` (string), ``x``, ``y`` (metres), optional ``height`` (metres) and ``facing``
        (degrees counter-clockwise from +x); and optional ``name``, ``description``.

        Raises
        ------
        ValueError
            The file cannot be read, or a key is missing, unknown, of the wrong type, or an id is
            repeated; the message names the file and the key, e.g. ``marks[2].x``.
        """
        data = read_yaml_mapping(path)
        for key in data:
            if key not in _MAP_KEYS:
                raise ValueError(f"{path}: unknown key `{key}` (allowed: {', '.join(_MAP_KEYS)})")
        for key in ("name", "description"):
            if key in data and not isinstance(data[key], str):
                raise ValueError(f"{path}: key `{key}` must be a string, got {data[key]!r}")
        if "marks" not in data:
            raise ValueError(f"{path}: missing key `marks`")
        entries = data["marks"]
        if not isinstance(entries, list) or not entries:
            raise ValueError(f"{path}: key `marks` must be a non-empty list, got {entries!r}")
        marks = []
        seen: dict[str, int] = {}
        for i, entry in enumerate(entries):
            mark = _mark_from_file(path, i, entry)
            if mark.id in seen:
                raise ValueError(
                    f"{path}: key `marks[{i}].id` repeats the id {mark.id!r} "
                    f"of marks[{seen[mark.id]}]"
                )
            seen[mark.id] = i
            marks.append(mark)
        return cls(tuple(marks), data.get("name", ""), data.get("description", ""))

    def __len__(self) -> int:
        return len(self.marks)

    def __iter__(self):
        return iter(self.marks)

    def __getitem__(self, index: int) -> Mark:
        return self.marks[index]

    def get(self, mark_id: str) -> Mark:
        """The mark with this id; ``KeyError`` if there is none."""
        for mark in self.marks:
            if mark.id == mark_id:
                return mark
        raise KeyError(mark_id)

    def of_target(self, target: str) -> tuple[Mark, ...]:
        """The marks where this target stands, in map order."""
        return tuple(m for m in self.marks if m.target == target)

    @property
    def xy(self) -> np.ndarray:
        """Mark positions, shape (N, 2), metres."""
        return np.array([m.xy for m in self.marks], dtype=float).reshape(-1, 2)


# --------------------------------------------------------------------------------------------
# Pose


@dataclass(frozen=True)
class Pose:
    """A vehicle pose on the floor with its uncertainty.

    Parameters
    ----------
    x, y : float
        Position, metres, floor frame.
    heading : float
        Heading, radians counter-clockwise from +x, wrapped to [-pi, pi).
    covariance : ndarray, shape (3, 3)
        Covariance of (x, y, heading): m^2, m rad, rad^2.
    rejected : tuple of int
        Indexes (into the bearings given to :func:`resect`) of the bearings the residual test
        dropped as wrong associations; empty otherwise.
    chi2 : float
        Sum of squared normalised residuals of the bearings used (0 for an exact solution).
    dof : int
        Degrees of freedom of ``chi2``: measurements used minus 3.
    """

    x: float
    y: float
    heading: float
    covariance: np.ndarray = field(compare=False, repr=False)
    rejected: tuple[int, ...] = ()
    chi2: float = 0.0
    dof: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "x", check_number(self.x, "x"))
        object.__setattr__(self, "y", check_number(self.y, "y"))
        object.__setattr__(self, "heading", _wrap(check_number(self.heading, "heading")))
        cov = np.array(self.covariance, dtype=float)
        if cov.shape != (3, 3):
            raise ValueError(f"The parameter `covariance` must have shape (3, 3), got {cov.shape}")
        cov.flags.writeable = False
        object.__setattr__(self, "covariance", cov)
        object.__setattr__(self, "rejected", tuple(int(i) for i in self.rejected))

    @property
    def std(self) -> tuple[float, float, float]:
        """Standard deviations of x, y (metres) and heading (radians)."""
        return tuple(float(s) for s in np.sqrt(np.clip(np.diag(self.covariance), 0, None)))

    @property
    def position_std(self) -> float:
        """Root of the trace of the position covariance, metres (the 'radial' error)."""
        return float(math.sqrt(max(self.covariance[0, 0] + self.covariance[1, 1], 0.0)))

    @property
    def vector(self) -> np.ndarray:
        """(x, y, heading) as an array."""
        return np.array([self.x, self.y, self.heading])

    def bearing_to(self, xy) -> np.ndarray:
        """Bearings from this pose to floor points (..., 2), radians, vehicle frame, wrapped."""
        xy = np.asarray(xy, dtype=float)
        return _wrap(np.arctan2(xy[..., 1] - self.y, xy[..., 0] - self.x) - self.heading)


# --------------------------------------------------------------------------------------------
# Solvers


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
    xy = _marks_array(marks, "marks", count=3)
    sigma = _check_sigma(sigma)
    x, y = _total(b, xy)
    heading = _heading_from(b, xy, x, y)
    residual = np.abs(_wrap(b - (np.arctan2(xy[:, 1] - y, xy[:, 0] - x) - heading)))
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
    xy = _marks_array(marks, "marks", count=len(b))
    sigma = _check_sigma(sigma)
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
    xy = _marks_array(marks, "marks", count=2)
    index = check_int(index, "index", low=0, high=1)
    distance = check_number(distance, "distance")
    if distance <= 0:
        raise ValueError(f"The parameter `distance` must be positive (metres), got {distance}")
    sigma = _check_sigma(sigma)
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
            f"{math.degrees(abs(_wrap(phi))):.3g}° apart ({sep:.3g} m between them)"
        )
    q = max(-1.0, min(1.0, q))
    candidates = []
    for psi in (g - phi + math.asin(q), g - phi + math.pi - math.asin(q)):
        pos = xy[index] - distance * np.array([math.cos(psi), math.sin(psi)])
        ahead = np.dot(xy[other] - pos, [math.cos(psi + phi), math.sin(psi + phi)])
        if ahead > 1e-12 * sep:
            params = np.array([pos[0], pos[1], _wrap(psi - b[index])])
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

    Examples
    --------
    >>> distance_from_size(0.1, 20.0, 929.3)
    4.6465

    References
    ----------
    Thesis §3.2.1 and App. A: "the width or height of the target in the image plane".
    """
    size_m = check_number(size_m, "size_m")
    size_px = check_number(size_px, "size_px")
    focal_px = check_number(focal_px, "focal_px")
    for name, value in (("size_m", size_m), ("size_px", size_px), ("focal_px", focal_px)):
        if value <= 0:
            raise ValueError(f"The parameter `{name}` must be positive, got {value}")
    return focal_px * size_m / size_px


# --------------------------------------------------------------------------------------------
# Odometry fusion


@dataclass(frozen=True)
class Innovation:
    """The record of one :meth:`PoseFilter.update`.

    Attributes
    ----------
    innovation : float
        Measured minus predicted bearing, radians, wrapped.
    variance : float
        Its predicted variance H P H^T + sigma^2, rad^2.
    mahalanobis2 : float
        innovation^2 / variance.
    accepted : bool
        False when the gate refused it.
    """

    innovation: float
    variance: float
    mahalanobis2: float
    accepted: bool


class PoseFilter:
    """Extended Kalman filter over (x, y, heading), fusing wheel odometry with single bearings.

    Keeps the pose through frames with one or two marks (thesis App. A, last paragraph, and
    §7.2): each bearing to a mapped mark is one scalar update, gated by its Mahalanobis distance.

    Motion model (:meth:`predict`), with the increments (d, dtheta) applied at the mid heading:

        x += d cos(heading + dtheta / 2),  y += d sin(heading + dtheta / 2),  heading += dtheta

    and the increments' noise variances proportional to the distance and turn:

        var(d) = slip^2 |d|,   var(dtheta) = turn_slip^2 |dtheta| + drift^2 |d|

    so the errors accumulate as a random walk, independent of how often predict is called.
    Systematic errors (a wheel-scale error, a steady heading drift) are not in the model: choose
    the parameters generously enough to cover them between two sightings. A filter that is too
    confident refuses good bearings at the gate and then loses the pose.

    Parameters
    ----------
    initial : Pose
        Starting pose and covariance.
    slip : float
        Forward distance error after 1 m of travel, m / sqrt(m) (0.02: 2 cm after 1 m).
    turn_slip : float
        Turn error after turning 1 rad, rad / sqrt(rad).
    drift : float
        Heading error after 1 m of travel, rad / sqrt(m).
    gate : float
        Mahalanobis gate on the squared normalised innovation (chi-square, 1 degree of freedom;
        9.0 is 3 sigma, 6.63 is 1 %).
    """

    def __init__(
        self,
        initial: Pose,
        *,
        slip: float = 0.02,
        turn_slip: float = 0.02,
        drift: float = 0.01,
        gate: float = DEFAULT_GATE,
    ) -> None:
        if not isinstance(initial, Pose):
            raise TypeError(f"The parameter `initial` must be a Pose, got {initial!r}")
        self.slip = check_number(slip, "slip", low=0.0)
        self.turn_slip = check_number(turn_slip, "turn_slip", low=0.0)
        self.drift = check_number(drift, "drift", low=0.0)
        self.gate = check_number(gate, "gate", low=0.0)
        self._x = initial.vector.copy()
        self._p = np.array(initial.covariance, dtype=float)
        self.accepted = 0
        self.refused = 0
        self.last: Innovation | None = None

    @property
    def pose(self) -> Pose:
        """The current estimate."""
        return Pose(self._x[0], self._x[1], self._x[2], self._p.copy())

    def predict(self, d_forward: float, d_turn: float) -> None:
        """Apply one odometry increment: d_forward metres along the heading, d_turn radians CCW."""
        d = check_number(d_forward, "d_forward")
        dt = check_number(d_turn, "d_turn")
        mid = self._x[2] + dt / 2
        c, s = math.cos(mid), math.sin(mid)
        f = np.array([[1.0, 0.0, -d * s], [0.0, 1.0, d * c], [0.0, 0.0, 1.0]])
        g = np.array([[c, -d * s / 2], [s, d * c / 2], [0.0, 1.0]])
        q = np.diag([self.slip**2 * abs(d), self.turn_slip**2 * abs(dt) + self.drift**2 * abs(d)])
        self._x = self._x + np.array([d * c, d * s, dt])
        self._x[2] = _wrap(self._x[2])
        self._p = f @ self._p @ f.T + g @ q @ g.T

    def update(self, bearing: float, mark_xy, sigma: float = DEFAULT_SIGMA) -> bool:
        """Fuse one bearing to a mark at ``mark_xy`` (metres); False if the gate refused it.

        The innovation nu = wrap(beta - h(x)) with variance S = H P H^T + sigma^2 is accepted
        when nu^2 / S <= gate; the state then takes the Kalman step with the Joseph-form
        covariance update. The record is left in :attr:`last`, the counts in :attr:`accepted`
        and :attr:`refused`.
        """
        bearing = check_number(bearing, "bearing")
        sigma = _check_sigma(sigma)
        mark = _marks_array([mark_xy], "mark_xy", count=1)
        jac, predicted = _jacobian(self._x, mark)
        h = jac[0]
        nu = float(_wrap(bearing - predicted[0]))
        var = float(h @ self._p @ h + sigma**2)
        m2 = nu * nu / var
        ok = m2 <= self.gate
        self.last = Innovation(nu, var, m2, ok)
        if not ok:
            self.refused += 1
            return False
        k = self._p @ h / var
        self._x = self._x + k * nu
        self._x[2] = _wrap(self._x[2])
        a = np.eye(3) - np.outer(k, h)
        self._p = a @ self._p @ a.T + sigma**2 * np.outer(k, k)
        self.accepted += 1
        return True


# --------------------------------------------------------------------------------------------
# Association and prediction


@dataclass(frozen=True)
class Association:
    """Which mapped mark one detection was associated with, or why none.

    Attributes
    ----------
    index : int
        The detection's index in the input.
    target : str
        Its target name.
    bearing : float
        Its bearing, radians, vehicle frame.
    mark : Mark or None
        The mark, or None when unassociated.
    mahalanobis2 : float
        Squared normalised bearing difference to ``mark`` (NaN without one).
    candidates : tuple of str
        Ids of every mark of this target inside the gate.
    reason : str
        Empty when associated; otherwise why not.
    """

    index: int
    target: str
    bearing: float
    mark: Mark | None
    mahalanobis2: float
    candidates: tuple[str, ...]
    reason: str


def associate(
    bearings_by_target,
    mark_map: MarkMap,
    pose: Pose,
    camera: Camera,
    *,
    sigma: float = DEFAULT_SIGMA,
    gate: float = DEFAULT_GATE,
) -> tuple[Association, ...]:
    """Associate detections (target, bearing) with mapped marks, from a pose estimate.

    For each detection, the candidates are the marks of its target that face the vehicle and lie
    within the camera's horizontal field of view (widened by 3 sigma); each gets the predicted
    bearing h from ``pose`` and the variance S = H P H^T + sigma^2, P the pose covariance. A mark
    fits when wrap(beta - h)^2 / S <= gate. Exactly one fitting mark: associated. None: left
    unassociated. Two or more: ambiguous, left unassociated rather than guessed. Two detections
    fitting only the same mark are both left unassociated.

    Parameters
    ----------
    bearings_by_target : sequence of (str, float)
        (target name, bearing in radians) per detection.
    mark_map : MarkMap
    pose : Pose
        The estimate and its covariance.
    camera : Camera
        For the field of view and the pan.
    sigma : float, keyword only
        Bearing noise, radians.
    gate : float, keyword only
        Squared Mahalanobis gate, chi-square with 1 degree of freedom.

    Returns
    -------
    tuple of Association
        One per detection, in input order.
    """
    _check_types(mark_map, pose, camera)
    sigma = _check_sigma(sigma)
    gate = check_number(gate, "gate", low=0.0)
    half_fov = camera.fov[0] / 2
    out: list[Association] = []
    for i, item in enumerate(bearings_by_target):
        try:
            target, bearing = item
        except (TypeError, ValueError):
            raise TypeError(
                f"The parameter `bearings_by_target[{i}]` must be a (target, bearing) pair, "
                f"got {item!r}"
            ) from None
        if not isinstance(target, str):
            raise TypeError(f"The parameter `bearings_by_target[{i}]` target must be a string")
        bearing = check_number(bearing, f"bearings_by_target[{i}]")
        marks = [m for m in mark_map.of_target(target) if m.faces(pose.x, pose.y)]
        if not marks:
            reason = (
                f"target {target!r} is not on the map"
                if not mark_map.of_target(target)
                else f"no mark of target {target!r} faces the vehicle"
            )
            out.append(Association(i, target, bearing, None, math.nan, (), reason))
            continue
        xy = np.array([m.xy for m in marks])
        jac, predicted = _jacobian(pose.vector, xy)
        var = np.einsum("ij,jk,ik->i", jac, pose.covariance, jac) + sigma**2
        off_axis = np.abs(_wrap(predicted - camera.pan))
        visible = off_axis <= half_fov + 3 * np.sqrt(var)
        m2 = _wrap(bearing - predicted) ** 2 / var
        inside = np.flatnonzero(visible & (m2 <= gate))
        ids = tuple(marks[k].id for k in inside)
        if len(inside) == 1:
            k = int(inside[0])
            out.append(Association(i, target, bearing, marks[k], float(m2[k]), ids, ""))
        elif len(inside) == 0:
            k = int(np.argmin(m2))
            out.append(
                Association(
                    i,
                    target,
                    bearing,
                    None,
                    math.nan,
                    ids,
                    f"no mark of target {target!r} within the gate (nearest {marks[k].id!r} at "
                    f"{math.sqrt(m2[k]):.1f} sigma)",
                )
            )
        else:
            out.append(
                Association(
                    i,
                    target,
                    bearing,
                    None,
                    math.nan,
                    ids,
                    f"ambiguous: marks {', '.join(repr(s) for s in ids)} all fit",
                )
            )
    claimed: dict[str, list[int]] = {}
    for a in out:
        if a.mark is not None:
            claimed.setdefault(a.mark.id, []).append(a.index)
    for mark_id, indexes in claimed.items():
        if len(indexes) > 1:
            for i in indexes:
                a = out[i]
                out[i] = Association(
                    a.index,
                    a.target,
                    a.bearing,
                    None,
                    math.nan,
                    a.candidates,
                    f"detections {indexes} all fit mark {mark_id!r}",
                )
    return tuple(out)


@dataclass(frozen=True)
class MarkPrediction:
    """Where a mapped mark should appear in the next frame.

    Attributes
    ----------
    mark : Mark
    bearing : float
        Predicted bearing, radians, vehicle frame.
    bearing_std : float
        Its standard deviation from the pose covariance and the bearing noise, radians.
    u : float
        Predicted column, pixels (NaN when behind the camera).
    v : float
        Predicted row, pixels, when the mark's and the camera's heights are known; else NaN.
    in_view : bool
        Whether the predicted pixel is on the image and the mark faces the vehicle.
    region : (int, int, int, int) or None
        Search region (x0, y0, x1, y1), half-open, clipped to the image: the columns of
        bearing +- n_sigma * bearing_std plus a margin; the rows of range +- n_sigma * range_std
        at the mark's height when known, else the whole image height. None when it misses the
        image or the mark does not face the vehicle.
    """

    mark: Mark
    bearing: float
    bearing_std: float
    u: float
    v: float
    in_view: bool
    region: tuple[int, int, int, int] | None


def predict_marks(
    pose: Pose,
    mark_map: MarkMap,
    camera: Camera,
    *,
    camera_height: float | None = None,
    sigma: float = DEFAULT_SIGMA,
    n_sigma: float = 3.0,
    margin: int = 8,
) -> tuple[MarkPrediction, ...]:
    """Predict each mark's bearing, pixel and search region from a pose estimate.

    Parameters
    ----------
    pose : Pose
        The estimate; its covariance sizes the regions.
    mark_map : MarkMap
    camera : Camera
        Intrinsics, pan and tilt.
    camera_height : float, keyword only
        Height of the camera's optical centre above the floor, metres. With it and a mark's
        ``height``, rows are predicted too; otherwise the mark is taken level with the camera for
        its column, and its region spans the whole image height.
    sigma : float, keyword only
        Bearing noise, radians.
    n_sigma : float, keyword only
        Half-width of the region in standard deviations.
    margin : int, keyword only
        Pixels added on every side (the mark's own extent).

    Returns
    -------
    tuple of MarkPrediction
        One per mark, in map order.
    """
    _check_types(mark_map, pose, camera)
    sigma = _check_sigma(sigma)
    n_sigma = check_number(n_sigma, "n_sigma", low=0.0)
    margin = check_int(margin, "margin", low=0)
    if camera_height is not None:
        camera_height = check_number(camera_height, "camera_height")
    xy = mark_map.xy
    if len(xy) == 0:
        return ()
    jac, bearing = _jacobian(pose.vector, xy)
    var = np.einsum("ij,jk,ik->i", jac, pose.covariance, jac) + sigma**2
    b_std = np.sqrt(var)
    delta = xy - pose.vector[:2]
    rng = np.hypot(delta[:, 0], delta[:, 1])
    rjac = np.column_stack([-delta[:, 0] / rng, -delta[:, 1] / rng, np.zeros(len(rng))])
    r_std = np.sqrt(np.einsum("ij,jk,ik->i", rjac, pose.covariance, rjac))
    out = []
    for k, mark in enumerate(mark_map.marks):
        known = camera_height is not None and mark.height is not None
        z, h = (mark.height, camera_height) if known else (0.0, 0.0)
        centre = camera.project(_polar(bearing[k], rng[k], z), height=h)
        u, v = float(centre[0]), float(centre[1]) if known else math.nan
        faces = mark.faces(pose.x, pose.y)
        on_image = bool(np.isfinite(u)) and -0.5 <= u < camera.width - 0.5
        if known:
            on_image = on_image and -0.5 <= v < camera.height - 0.5
        region = None
        if faces:
            region = _search_region(
                camera,
                bearing[k],
                n_sigma * b_std[k],
                rng[k],
                n_sigma * r_std[k],
                z,
                h,
                known,
                margin,
            )
        out.append(
            MarkPrediction(
                mark, float(bearing[k]), float(b_std[k]), u, v, faces and on_image, region
            )
        )
    return tuple(out)


def pan_to_view(pose: Pose, mark: Mark | Sequence[float], camera: Camera) -> float:
    """The camera pan (radians, CCW positive) that brings a mark to the image's centre column.

    The mark's bearing from ``pose``, wrapped to [-pi, pi): with that pan the mark lies in the
    camera's vertical plane, so it projects to u = cx whatever the tilt. Turn the camera with
    ``dataclasses.replace(camera, pan=pan_to_view(...))``.
    """
    if not isinstance(pose, Pose):
        raise TypeError(f"The parameter `pose` must be a Pose, got {pose!r}")
    if not isinstance(camera, Camera):
        raise TypeError(f"The parameter `camera` must be a Camera, got {camera!r}")
    xy = _marks_array([mark], "mark", count=1)[0]
    return float(pose.bearing_to(xy))


# --------------------------------------------------------------------------------------------
# One frame end to end


@dataclass(frozen=True)
class Location:
    """The outcome of :func:`locate` for one frame.

    Attributes
    ----------
    pose : Pose or None
        The pose, or None when the detections did not determine one (see ``message``).
    bearings : tuple of float
        Each detection's bearing, radians, vehicle frame.
    marks : tuple of (Mark or None)
        The mark each detection was associated with.
    status : tuple of str
        Per detection: ``"used"``, ``"rejected"`` (associated, then dropped by the residual test
        or the gate) or ``"unassociated"``.
    reasons : tuple of str
        Per detection: empty when used, otherwise why not.
    method : str
        ``"resect"``, ``"update"`` (the prior refined by one or two bearings), or ``"none"``.
    message : str
        Empty when a pose was found; otherwise why none.
    """

    pose: Pose | None
    bearings: tuple[float, ...]
    marks: tuple[Mark | None, ...]
    status: tuple[str, ...]
    reasons: tuple[str, ...]
    method: str
    message: str = ""

    @property
    def used(self) -> tuple[int, ...]:
        """Indexes of the detections the pose rests on."""
        return tuple(i for i, s in enumerate(self.status) if s == "used")

    @property
    def rejected(self) -> tuple[int, ...]:
        """Indexes of associated detections dropped as outliers."""
        return tuple(i for i, s in enumerate(self.status) if s == "rejected")

    @property
    def unassociated(self) -> tuple[int, ...]:
        """Indexes of detections with no mark."""
        return tuple(i for i, s in enumerate(self.status) if s == "unassociated")


def locate(
    detections,
    camera: Camera,
    mark_map: MarkMap,
    *,
    prior: Pose | None = None,
    sigma: float = DEFAULT_SIGMA,
    alpha: float = DEFAULT_ALPHA,
    gate: float = DEFAULT_GATE,
) -> Location:
    """The vehicle pose from one frame's detections: bearings, association, resection.

    With a ``prior``: :func:`associate`, then :func:`resect` on three or more associated marks;
    with one or two (or when the resection fails), the prior is refined by gated bearing updates
    as in :class:`PoseFilter` without motion.

    Without a prior: a detection whose target stands at one place on the map (and is detected
    once) is associated with it. Targets at several places, or detected several times, are
    assigned in every way (at most :data:`MAX_ASSIGNMENTS`); each assignment is solved and
    scored by its chi^2, and the best is kept only when it passes the residual test and no other
    does (with only three marks the fit is exact for any assignment, so repeated targets then
    stay ambiguous unless the marks' facing rules assignments out). The chosen assignment is
    then resected with the residual test.

    Parameters
    ----------
    detections : sequence
        Objects with ``.target`` (str) and ``.center`` ((u, v) pixels), such as the
        recognizer's ``Detection``.
    camera : Camera
    mark_map : MarkMap
    prior : Pose, keyword only
    sigma : float, keyword only
        Bearing noise, radians.
    alpha : float, keyword only
        Significance of the residual test.
    gate : float, keyword only
        Association and update gate, chi-square 1 dof.

    Returns
    -------
    Location
    """
    if not isinstance(camera, Camera):
        raise TypeError(f"The parameter `camera` must be a Camera, got {camera!r}")
    if not isinstance(mark_map, MarkMap):
        raise TypeError(f"The parameter `mark_map` must be a MarkMap, got {mark_map!r}")
    if prior is not None and not isinstance(prior, Pose):
        raise TypeError(f"The parameter `prior` must be a Pose, got {prior!r}")
    sigma = _check_sigma(sigma)
    targets, centers = [], []
    for i, d in enumerate(detections):
        target, center = getattr(d, "target", None), getattr(d, "center", None)
        if not isinstance(target, str):
            raise TypeError(f"The parameter `detections[{i}].target` must be a string")
        try:
            u, v = (float(c) for c in center)
        except (TypeError, ValueError):
            raise TypeError(
                f"The parameter `detections[{i}].center` must be (u, v), got {center!r}"
            ) from None
        targets.append(target)
        centers.append((u, v))
    n = len(targets)
    if n == 0:
        return Location(None, (), (), (), (), "none", "no detections")
    uv = np.array(centers)
    bearings = camera.bearings(uv[:, 0], uv[:, 1])
    marks: list[Mark | None] = [None] * n
    reasons = [""] * n
    if prior is not None:
        for a in associate(
            list(zip(targets, bearings.tolist())), mark_map, prior, camera, sigma=sigma, gate=gate
        ):
            marks[a.index], reasons[a.index] = a.mark, a.reason
    else:
        assigned, why = _assign_without_prior(targets, bearings, mark_map, sigma, alpha)
        marks = assigned
        reasons = why
    status = ["unassociated" if m is None else "used" for m in marks]
    chosen = [i for i in range(n) if marks[i] is not None]
    result = dict(bearings=tuple(bearings.tolist()), marks=tuple(marks))
    message = ""
    if len(chosen) >= 3:
        try:
            pose = resect(
                bearings[chosen],
                np.array([marks[i].xy for i in chosen]),
                sigma,
                prior=prior,
                alpha=alpha,
            )
        except (DegenerateGeometry, InconsistentBearings) as exc:
            message = str(exc)
        else:
            for k in pose.rejected:
                status[chosen[k]] = "rejected"
                reasons[chosen[k]] = "dropped by the residual test"
            return Location(
                pose, status=tuple(status), reasons=tuple(reasons), method="resect", **result
            )
    if prior is not None and chosen:
        filt = PoseFilter(prior, gate=gate)
        for i in chosen:
            if not filt.update(float(bearings[i]), marks[i].xy, sigma):
                status[i] = "rejected"
                reasons[i] = f"refused by the gate ({math.sqrt(filt.last.mahalanobis2):.1f} sigma)"
        if filt.accepted:
            return Location(
                filt.pose, status=tuple(status), reasons=tuple(reasons), method="update", **result
            )
    if not message:
        message = (
            f"{len(chosen)} associated mark(s) and no prior: three are needed"
            if prior is None
            else "no associated mark fits the prior"
        )
    status = ["unassociated" if s == "used" else s for s in status]
    reasons = [r or message for r in reasons]
    return Location(
        None, status=tuple(status), reasons=tuple(reasons), method="none", message=message, **result
    )


# --------------------------------------------------------------------------------------------
# Helpers


@lru_cache(maxsize=512)
def chi2_quantile(p: float, dof: int) -> float:
    """Quantile of the chi-square distribution with ``dof`` degrees of freedom (0 for dof <= 0).

    Bisection on the regularised lower incomplete gamma function P(dof / 2, x / 2), evaluated by
    its power series; accurate to 1e-10 relative.

    >>> round(chi2_quantile(0.99, 2), 4), round(chi2_quantile(0.999, 1), 3)
    (9.2103, 10.828)

    Raises
    ------
    ValueError
        ``p`` is not a finite probability in [0, 1) (the quantile of 1 is infinite).
    TypeError
        ``dof`` is not an integer.
    """
    p = check_number(p, "p", low=0.0, high=1.0)
    if p >= 1.0:
        raise ValueError("The parameter `p` must be below 1 (the quantile of 1 is infinite)")
    dof = check_int(dof, "dof")
    if dof <= 0:
        return 0.0
    lo, hi = 0.0, dof + 50.0 + 20.0 * math.sqrt(dof)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if _chi2_cdf(mid, dof) < p:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-10 * hi:
            break
    return 0.5 * (lo + hi)


def _chi2_cdf(x: float, dof: int) -> float:
    a, z = dof / 2.0, x / 2.0
    if z <= 0:
        return 0.0
    term = total = 1.0
    k = 0
    while term > 1e-17 * total:
        k += 1
        term *= z / (a + k)
        total += term
    return min(1.0, math.exp(a * math.log(z) - z - math.lgamma(a + 1)) * total)


@dataclass(frozen=True)
class _Fit:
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
        score = float(np.median(np.abs(_wrap(b - np.arctan2(dy, dx) + params[2]))))
        if score < 2 * sigma:
            return params
        if score < best_score:
            best, best_score = params, score
    if best is None:
        raise DegenerateGeometry(f"every triple of marks is singular ({last})")
    return best


def _gauss_newton(b, xy, sigma, dist, params, max_iter) -> np.ndarray:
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
            params[2] = _wrap(params[2])
            break
        t = 1.0
        while True:
            trial = params + t * step
            trial[2] = _wrap(trial[2])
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
    r = _wrap(b - predicted) / sigma
    j = jac / sigma
    if dist is not None:
        k, d, ds = dist
        delta = xy[k] - params[:2]
        rng = math.hypot(delta[0], delta[1])
        r = np.append(r, (d - rng) / ds)
        j = np.vstack([j, [-delta[0] / rng / ds, -delta[1] / rng / ds, 0.0]])
    return r, j


def _jacobian(params, xy) -> tuple[np.ndarray, np.ndarray]:
    """d(bearing)/d(x, y, heading) for each mark, shape (N, 3), and the predicted bearings."""
    dx = xy[:, 0] - params[0]
    dy = xy[:, 1] - params[1]
    r2 = dx * dx + dy * dy
    if np.any(r2 == 0):
        raise DegenerateGeometry("the vehicle stands on a mark: its bearing is undefined")
    jac = np.empty((len(dx), 3))
    jac[:, 0] = dy / r2
    jac[:, 1] = -dx / r2
    jac[:, 2] = -1.0
    return jac, _wrap(np.arctan2(dy, dx) - params[2])


def _covariance(params, xy, sigma) -> np.ndarray:
    jac, _ = _jacobian(params, xy)
    return _inverse_information(jac.T @ jac / sigma**2)


def _inverse_information(info: np.ndarray) -> np.ndarray:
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
    """ToTal's position (Pierlot & Van Droogenbroeck 2014, Algorithm 1)."""
    (x1, y1), (x2, y2), (x3, y3) = xy.tolist()
    a1, a2, a3 = b.tolist()
    x1p, y1p, x3p, y3p = x1 - x2, y1 - y2, x3 - x2, y3 - y2
    t12, t23, t31 = _cot(a2 - a1), _cot(a3 - a2), _cot(a1 - a3)
    x12, y12 = x1p + t12 * y1p, y1p - t12 * x1p
    x23, y23 = x3p - t23 * y3p, y3p + t23 * x3p
    x31, y31 = (x3p + x1p) + t31 * (y3p - y1p), (y3p + y1p) - t31 * (x3p - x1p)
    k31 = x1p * x3p + y1p * y3p + t31 * (x1p * y3p - x3p * y1p)
    d = (x12 - x23) * (y23 - y31) - (y12 - y23) * (x23 - x31)
    # On the singular circle the three centres coincide, so D is compared with their size.
    size2 = max(x12 * x12 + y12 * y12, x23 * x23 + y23 * y23, x31 * x31 + y31 * y31)
    if not abs(d) > MIN_RELATIVE_D * size2:
        raise DegenerateGeometry(
            "singular geometry: the vehicle is on the circle through the three marks (or on the "
            "line through collinear marks); ToTal's determinant D vanishes"
        )
    return x2 + k31 * (y12 - y23) / d, y2 + k31 * (x23 - x12) / d


def _cot(angle: float) -> float:
    s = math.sin(angle)
    if abs(s) < 1.0 / COT_LIMIT:
        s = math.copysign(1.0 / COT_LIMIT, s)
    return math.cos(angle) / s


def _heading_from(b, xy, x, y) -> float:
    world = np.arctan2(xy[:, 1] - y, xy[:, 0] - x)
    return float(np.angle(np.sum(np.exp(1j * (world - b)))))


def _polar(bearing: float, rng: float, z: float) -> np.ndarray:
    return np.array([rng * math.cos(bearing), rng * math.sin(bearing), z])


def _search_region(camera, bearing, db, rng, dr, z, h, known, margin):
    """Bounding box of the projections of bearing +- db at range rng +- dr (rows if known)."""
    rel = camera.pan + np.clip(
        _wrap(np.array([bearing - db, bearing, bearing + db]) - camera.pan),
        -math.radians(89),
        math.radians(89),
    )
    ranges = np.array([max(rng - dr, 0.1 * rng), rng, rng + dr]) if known else np.array([rng])
    bb, rr = np.meshgrid(rel, ranges)
    pts = np.stack([rr * np.cos(bb), rr * np.sin(bb), np.full(bb.shape, z)], axis=-1)
    uv = camera.project(pts.reshape(-1, 3), height=h)
    good = np.all(np.isfinite(uv), axis=1)
    if not np.any(good):
        return None
    uv = uv[good]
    x0 = max(0, int(math.floor(uv[:, 0].min())) - margin)
    x1 = min(camera.width, int(math.ceil(uv[:, 0].max())) + margin + 1)
    if known:
        y0 = max(0, int(math.floor(uv[:, 1].min())) - margin)
        y1 = min(camera.height, int(math.ceil(uv[:, 1].max())) + margin + 1)
    else:
        y0, y1 = 0, camera.height
    if x0 >= x1 or y0 >= y1:
        return None
    return (x0, y0, x1, y1)


def _assign_without_prior(targets, bearings, mark_map, sigma, alpha):
    """Mark per detection (or None) and the reasons, from the targets and the geometry alone."""
    n = len(targets)
    marks: list[Mark | None] = [None] * n
    reasons = [""] * n
    groups: dict[str, list[int]] = {}
    for i, t in enumerate(targets):
        groups.setdefault(t, []).append(i)
    options_per_group = []
    for target, dets in groups.items():
        on_map = mark_map.of_target(target)
        if not on_map:
            for i in dets:
                reasons[i] = f"target {target!r} is not on the map"
            continue
        size = min(len(dets), len(on_map))
        options = [
            list(zip(chosen, perm))
            for chosen in itertools.combinations(dets, size)
            for perm in itertools.permutations(on_map, size)
        ]
        options_per_group.append(options)
    count = math.prod(len(o) for o in options_per_group) if options_per_group else 0
    if count == 0:
        return marks, reasons
    if count > MAX_ASSIGNMENTS:
        for group in options_per_group:
            for i, _ in group[0]:
                reasons[i] = f"{count} possible assignments to the map: give a prior"
        return marks, reasons
    if count == 1:
        for i, mark in itertools.chain.from_iterable(g[0] for g in options_per_group):
            marks[i] = mark
        return marks, reasons
    scored = []
    for combo in itertools.product(*options_per_group):
        pairs = sorted(itertools.chain.from_iterable(combo), key=lambda p: p[0])
        if len(pairs) < 3:
            continue
        idx = [i for i, _ in pairs]
        xy = np.array([m.xy for _, m in pairs])
        try:
            fit = _fit_subset(bearings[idx], xy, sigma, None, list(range(len(idx))), None, 30)
        except (DegenerateGeometry, InconsistentBearings):
            continue
        if not all(m.faces(fit.params[0], fit.params[1]) for _, m in pairs):
            continue
        scored.append((fit.chi2, fit.dof, pairs))
    scored.sort(key=lambda s: s[0])
    fitting = [s for s in scored if s[1] == 0 or s[0] <= chi2_quantile(1 - alpha, s[1])]
    involved = sorted({i for g in options_per_group for opt in g for i, _ in opt})
    if len(fitting) == 1:
        for i, mark in fitting[0][2]:
            marks[i] = mark
        return marks, reasons
    why = (
        "no assignment to the map fits the bearings"
        if not fitting
        else f"ambiguous: {len(fitting)} assignments to the map fit the bearings"
    )
    for i in involved:
        reasons[i] = why
    return marks, reasons


def _check_types(mark_map, pose, camera) -> None:
    if not isinstance(mark_map, MarkMap):
        raise TypeError(f"The parameter `mark_map` must be a MarkMap, got {mark_map!r}")
    if not isinstance(pose, Pose):
        raise TypeError(f"The parameter `pose` must be a Pose, got {pose!r}")
    if not isinstance(camera, Camera):
        raise TypeError(f"The parameter `camera` must be a Camera, got {camera!r}")


def _check_sigma(sigma) -> float:
    sigma = check_number(sigma, "sigma")
    if sigma <= 0:
        raise ValueError(f"The parameter `sigma` must be positive (radians), got {sigma}")
    return sigma


def _check_distinct(xy: np.ndarray) -> None:
    for i, j in itertools.combinations(range(len(xy)), 2):
        if np.array_equal(xy[i], xy[j]):
            raise DegenerateGeometry(f"marks {i} and {j} coincide at {tuple(xy[i].tolist())}")


def _bearing_array(bearings, name: str, *, count: int | None = None) -> np.ndarray:
    b = np.asarray(bearings, dtype=float)
    if b.ndim != 1:
        raise ValueError(f"The parameter `{name}` must be 1-dimensional, got shape {b.shape}")
    if count is not None and len(b) != count:
        raise ValueError(f"The parameter `{name}` must hold {count} bearings, got {len(b)}")
    if not np.all(np.isfinite(b)):
        raise ValueError(f"The parameter `{name}` must be finite, got {b}")
    return b


def _marks_array(marks, name: str, *, count: int | None = None) -> np.ndarray:
    if isinstance(marks, MarkMap):
        marks = marks.marks
    if isinstance(marks, (list, tuple)) and marks and isinstance(marks[0], Mark):
        marks = [m.xy for m in marks]
    try:
        xy = np.asarray(marks, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(
            f"The parameter `{name}` must be an (N, 2) array of positions or Marks"
        ) from None
    if xy.ndim != 2 or xy.shape[1] != 2:
        raise ValueError(f"The parameter `{name}` must have shape (N, 2), got {xy.shape}")
    if count is not None and len(xy) != count:
        raise ValueError(f"The parameter `{name}` must hold {count} marks, got {len(xy)}")
    if not np.all(np.isfinite(xy)):
        raise ValueError(f"The parameter `{name}` must be finite")
    return xy


def _prior_vector(prior) -> np.ndarray | None:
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
    return float(np.hypot(*(params[:2] - start[:2])) + abs(_wrap(params[2] - start[2])))


def _mark_from_file(path, i: int, entry) -> Mark:
    where = f"marks[{i}]"
    if not isinstance(entry, dict):
        raise ValueError(f"{path}: key `{where}` must be a mapping, got {entry!r}")
    for key in entry:
        if key not in _MARK_KEYS:
            raise ValueError(
                f"{path}: unknown key `{where}.{key}` (allowed: {', '.join(_MARK_KEYS)})"
            )
    for key in ("id", "target", "x", "y"):
        if key not in entry:
            raise ValueError(f"{path}: missing key `{where}.{key}`")
    mark_id = entry["id"]
    if isinstance(mark_id, bool) or not isinstance(mark_id, (str, int)) or mark_id == "":
        raise ValueError(
            f"{path}: key `{where}.id` must be a non-empty string or an integer, got {mark_id!r}"
        )
    target = entry["target"]
    if not isinstance(target, str) or not target:
        raise ValueError(f"{path}: key `{where}.target` must be a non-empty string, got {target!r}")
    values = {}
    for key, unit in (
        ("x", "metres"),
        ("y", "metres"),
        ("height", "metres"),
        ("facing", "degrees"),
    ):
        if key not in entry or (key in ("height", "facing") and entry[key] is None):
            continue
        value = entry[key]
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
        ):
            raise ValueError(
                f"{path}: key `{where}.{key}` must be a finite number ({unit}), got {value!r}"
            )
        values[key] = float(value)
    facing = values.get("facing")
    return Mark(
        str(mark_id),
        target,
        values["x"],
        values["y"],
        values.get("height"),
        None if facing is None else math.radians(facing),
    )


def _wrap(angle):
    """Wrap angles to [-pi, pi)."""
    return (
        (np.asarray(angle) + math.pi) % (2 * math.pi) - math.pi
        if np.ndim(angle)
        else ((angle + math.pi) % (2 * math.pi) - math.pi)
    )
