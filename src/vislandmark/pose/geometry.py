"""The measurement model: the pose, the bearing and elevation it predicts, and their noise.

Frames and units
----------------
Floor (world) frame
    x, y on the floor, metres; a heading is counter-clockwise from +x, radians (ROS REP 103).
Vehicle frame
    x forward, y left; a bearing is the angle of a mark from the vehicle's forward axis,
    counter-clockwise positive, radians, as :meth:`vislandmark.pose.Camera.bearings` gives it.

Every solver, the filter and the association use one measurement model,

    beta_i = atan2(y_i - y, x_i - x) - heading        (wrapped to [-pi, pi))

for a mark at (x_i, y_i) seen from the pose (x, y, heading). It is eqs. A-2 to A-4 of the thesis
written in one form for every mark (the thesis measures angles from the y axis and mixes signs).
When the camera's mount height h and a mark's height z_i are known, the mark's row in the image
gives a second measurement, its elevation above the camera's horizontal plane,

    eps_i = atan2(z_i - h, rho_i),   rho_i = |(x_i - x, y_i - y)|

which carries the mark's range (:func:`predict_sightings`). A mark of known size gives its range
itself, from its apparent height (:func:`vislandmark.pose.apparent.apparent_ranges`): the
third measurement of the model, rho_i (:func:`predict_ranges`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._validate import check_number
from .marks import Mark, MarkMap

DEFAULT_SIGMA = math.radians(0.5)
"""Default bearing noise, radians (1 sigma): half a degree, about 8 pixels of the thesis camera.

It is the one default of ``locate``, ``track`` and ``demo`` (``--sigma`` in degrees overrides
it) and of :func:`~vislandmark.tracking.location.locate`, :func:`~vislandmark.pose.resect`,
:func:`~vislandmark.tracking.associate` and :class:`~vislandmark.tracking.PoseFilter`. It stands for
everything that moves a bearing from the truth: the detection's centre jitter, the
calibration's error (focal length, principal point, distortion), the mount's pan and the
vehicle's vibration. Poses' ``std`` scale with it.

To measure it for a camera, keep the vehicle still in front of a mapped mark, record some
hundred frames, and take the standard deviation of that mark's bearing over the frames
(``vislandmark locate --json`` prints ``bearing_deg`` per detection); add the calibration's
share, ``rms / fx`` radians. The simulator's frames spread by about 0.001° (sensor noise
alone); real cameras are dominated by calibration and vibration, so the default is
deliberately wide: a sigma too small makes the filter refuse good bearings and trust a wrong
pose, one too large only widens the reported ``std``."""

DEFAULT_GATE = 9.0
"""Default Mahalanobis gate (squared, chi-square with 1 degree of freedom): 3 sigma."""


class DegenerateGeometry(ValueError):
    """The marks and bearings do not determine the pose.

    Raised for the singular configurations (the vehicle on the circle through three marks, which
    includes the line through collinear marks), too few marks, coinciding marks, or two poses
    that fit the measurements equally well. Never replaced by a guess.
    """


class InconsistentBearings(ValueError):
    """No pose fits the bearings within their noise, and the wrong one cannot be singled out."""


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
        Indexes (into the bearings given to :func:`~vislandmark.pose.resect`) of the bearings
        the residual test dropped as wrong associations; empty otherwise.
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
        object.__setattr__(self, "heading", wrap_angle(check_number(self.heading, "heading")))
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

    def to_json(self) -> dict:
        """The pose as JSON: ``x``, ``y`` (metres, 4 decimals), ``heading_deg`` (3), and
        ``std`` of the three (see ``docs/formats.md``, *The track JSON line*)."""
        sx, sy, sh = self.std
        return {
            "x": round(self.x, 4),
            "y": round(self.y, 4),
            "heading_deg": round(math.degrees(self.heading), 3),
            "std": {
                "x": round(sx, 4),
                "y": round(sy, 4),
                "heading_deg": round(math.degrees(sh), 3),
            },
        }

    def bearing_to(self, xy) -> np.ndarray:
        """Bearings from this pose to floor points (..., 2), radians, vehicle frame, wrapped."""
        return predict_bearings(self.vector, np.asarray(xy, dtype=float))


def predict_bearings(params, xy) -> np.ndarray:
    """The bearing model: beta = atan2(y_m - y, x_m - x) - heading, wrapped.

    Parameters
    ----------
    params : array_like, shape (..., 3)
        Poses: x, y (metres), heading (radians).
    xy : array_like, shape (..., 2)
        Floor points, metres, broadcast against ``params`` (give ``params[:, None]`` for every
        point from every pose).

    Returns
    -------
    ndarray
        Radians, vehicle frame, in [-pi, pi).
    """
    params = np.asarray(params, dtype=float)
    xy = np.asarray(xy, dtype=float)
    angle = np.arctan2(xy[..., 1] - params[..., 1], xy[..., 0] - params[..., 0])
    return wrap_angle(angle - params[..., 2])


def _jacobian(params, xy) -> tuple[np.ndarray, np.ndarray]:
    """d(bearing)/d(x, y, heading) for each mark, shape (N, 3), and the predicted bearings."""
    bearing, _, h_b, *_ = predict_sightings(np.asarray(params, dtype=float), xy, None, None)
    return h_b, bearing


def predict_sightings(params, xy, z, camera_height) -> tuple[np.ndarray, ...]:
    """The bearings and elevations a pose predicts to marks, and their Jacobians.

    For a mark at (x_m, y_m) of height z_m and a camera whose optical centre is ``h`` above the
    floor, at horizontal range rho:

        beta = atan2(y_m - y, x_m - x) - heading,   eps = atan2(z_m - h, rho)

    Parameters
    ----------
    params : array_like, shape (3,) or (H, 3)
        The pose (x, y metres, heading radians), or H of them: every output then has a
        leading axis of H.
    xy : ndarray, shape (K, 2)
        The marks' positions, metres.
    z : ndarray, shape (K,)
        Their heights, metres; NaN where unknown.
    camera_height : float or None
        The camera's mount height, metres; None: no elevations.

    Returns
    -------
    bearing : ndarray, shape (K,)
        Radians, wrapped.
    elevation : ndarray, shape (K,)
        Radians; NaN where the height or the mount height is unknown.
    h_bearing, h_elevation : ndarray, shape (K, 3)
        d(bearing) and d(elevation) / d(x, y, heading); the elevation's rows are zero where it
        is NaN. A mark's own position enters with the opposite sign of the first two columns.
    d_height : ndarray, shape (K,)
        d(elevation) / d(z_m) (zero where the elevation is NaN).
    rho : ndarray, shape (K,)
        Horizontal ranges, metres.
    """
    params = np.asarray(params, dtype=float)
    x, y = params[..., 0, None], params[..., 1, None]
    dx = xy[:, 0] - x
    dy = xy[:, 1] - y
    r2 = dx * dx + dy * dy
    if not r2.all():
        raise DegenerateGeometry("the vehicle stands on a mark: its bearing is undefined")
    rho = np.sqrt(r2)
    h_b = np.stack([dy / r2, -dx / r2, np.full(r2.shape, -1.0)], axis=-1)
    bearing = predict_bearings(params[..., None, :], xy)
    if camera_height is None:
        nan = np.full(r2.shape, np.nan)
        return bearing, nan, h_b, np.zeros(h_b.shape), np.zeros(r2.shape), rho
    dz = z - camera_height
    elevation = np.arctan2(dz, rho)
    q = r2 + dz * dz
    g = dz / (rho * q)
    d_height = rho / q
    known = np.isfinite(dz)
    if not known.all():
        g = np.where(known, g, 0.0)
        d_height = np.where(known, d_height, 0.0)
    h_e = np.stack([g * dx, g * dy, np.zeros(r2.shape)], axis=-1)
    return bearing, elevation, h_b, h_e, d_height, rho


def predict_ranges(params, xy) -> tuple[np.ndarray, np.ndarray]:
    """The horizontal ranges a pose predicts to marks, rho = |(x_m - x, y_m - y)|, and their
    Jacobian: the range measurement of the sighting model (:func:`predict_sightings` the
    bearing and elevation).

    Parameters
    ----------
    params : array_like, shape (3,) or (H, 3)
        The pose: x, y (metres), heading (radians), or H of them: every output then has a
        leading axis of H.
    xy : ndarray, shape (K, 2)
        The marks' positions, metres.

    Returns
    -------
    rho : ndarray, shape (K,)
        Metres.
    h_range : ndarray, shape (K, 3)
        d(rho) / d(x, y, heading); a mark's own position enters with the opposite sign of the
        first two columns.
    """
    params = np.asarray(params, dtype=float)
    delta = xy - params[..., None, :2]
    rng = np.hypot(delta[..., 0], delta[..., 1])
    if not rng.all():
        raise DegenerateGeometry("the vehicle stands on a mark: its range has no direction")
    return rng, np.stack([-delta[..., 0] / rng, -delta[..., 1] / rng, np.zeros(rng.shape)], -1)


def range_noise(h_range, range_sigma, marks_cov=None) -> np.ndarray:
    """The variance of each range measurement with the mark's own uncertainty, m^2:
    range_sigma^2 + j' C j, j the derivative by the mark's position (the negated first two
    columns of ``h_range``, :func:`predict_ranges`) and C its covariance (``marks_cov``,
    (K, 2, 2) m^2; None: exact positions)."""
    r_rr = np.square(np.asarray(range_sigma, dtype=float)) + np.zeros(np.shape(h_range)[:-1])
    if marks_cov is not None:
        j = -np.asarray(h_range)[..., :2]
        r_rr = r_rr + np.einsum("...ki,kij,...kj->...k", j, marks_cov, j)
    return r_rr


def sighting_noise(
    h_bearing, h_elevation, d_height, sigma, sigma_elevation, marks_cov=None, height_std=None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The measurement covariance of each mark's bearing and elevation, with the mark's own
    uncertainty: the noise half of the sighting model (:func:`predict_sightings` the other).

        r_bb = sigma^2 + j_b' C j_b,   r_ee = sigma_e^2 + (d eps / d z  std_z)^2 + j_e' C j_e,
        r_be = j_b' C j_e

    with j_b, j_e the derivatives by the mark's position (the negated first two columns of
    ``h_bearing``, ``h_elevation``) and C its position covariance.

    Parameters
    ----------
    h_bearing, h_elevation : ndarray, shape (..., K, 3)
        As :func:`predict_sightings` gives them (rad per m, rad per rad).
    d_height : ndarray, shape (..., K)
        d(elevation) / d(z_m), rad per m.
    sigma, sigma_elevation : float
        Bearing and elevation noise, radians.
    marks_cov : ndarray, shape (K, 2, 2), optional
        The marks' position covariances, m^2; None: exact positions.
    height_std : ndarray, shape (K,), optional
        The marks' height standard deviations, metres; None: exact heights.

    Returns
    -------
    r_bb, r_ee, r_be : ndarray, shape (..., K)
        rad^2.
    """
    shape = np.shape(h_bearing)[:-1]
    r_bb = np.full(shape, sigma**2)
    z_std = 0.0 if height_std is None else height_std
    r_ee = sigma_elevation**2 + (d_height * z_std) ** 2
    r_be = np.zeros(shape)
    if marks_cov is not None:
        jb, je = -h_bearing[..., :2], -h_elevation[..., :2]
        r_bb = r_bb + np.einsum("...ki,kij,...kj->...k", jb, marks_cov, jb)
        r_ee = r_ee + np.einsum("...ki,kij,...kj->...k", je, marks_cov, je)
        r_be = np.einsum("...ki,kij,...kj->...k", jb, marks_cov, je)
    return r_bb, r_ee, r_be


def projected_variance(jac, cov) -> np.ndarray:
    """diag(J P J^T): the variance each row of ``jac`` (K, n) carries from ``cov`` (n, n)."""
    return np.einsum("ij,jk,ik->i", jac, cov, jac)


def wrap_angle(angle):
    """Angles (radians, a number or an array) wrapped to [-pi, pi)."""
    return (
        (np.asarray(angle) + math.pi) % (2 * math.pi) - math.pi
        if np.ndim(angle)
        else ((angle + math.pi) % (2 * math.pi) - math.pi)
    )


def check_sigma(sigma) -> float:
    """The bearing noise ``sigma``, radians, checked to be a positive number."""
    sigma = check_number(sigma, "sigma")
    if sigma <= 0:
        raise ValueError(f"The parameter `sigma` must be positive (radians), got {sigma}")
    return sigma


def marks_array(marks, name: str, *, count: int | None = None) -> np.ndarray:
    """Mark positions (N, 2), metres, from an array, a sequence of Mark or a MarkMap."""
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
