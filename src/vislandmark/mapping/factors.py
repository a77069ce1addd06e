"""The survey's factors that GTSAM does not have: odometry with its calibration, elevation and
range.

Each is evaluated for all their measurements at once in NumPy and handed to GTSAM as one
linear ``JacobianFactor`` each per measurement: a Python ``CustomFactor`` would call back into
Python once per factor and linearisation, and GTSAM's optimisers copy every value for each
such call. The bearings are GTSAM's own ``BearingFactor2D``.

Variables (GTSAM keys): ``x`` i, frame i's pose (``Pose2``); ``l`` j, mark j's floor position
(``Point2``); ``h`` j, its height above the floor (a 1-vector, metres); ``c`` 0, the odometry's
calibration (b, c): heading drift, rad / m, and distance scale correction, fraction.
Derivatives are taken in GTSAM's tangent spaces: a pose moves by R(heading) (vx, vy) and turns by
omega; a point and a vector move additively.
"""

from __future__ import annotations

import gtsam
import numpy as np

from ..pose.geometry import wrap_angle
from ..tracking.motion import relative_motion


def pose_key(frame: int) -> int:
    """The key of frame ``frame``'s pose."""
    return gtsam.symbol("x", int(frame))


def mark_key(index: int) -> int:
    """The key of mark ``index``'s floor position."""
    return gtsam.symbol("l", int(index))


def height_key(index: int) -> int:
    """The key of mark ``index``'s height."""
    return gtsam.symbol("h", int(index))


def keys(letter: str, indices) -> list[int]:
    """The keys of many variables of one letter at once: GTSAM's symbol (letter << 56) | index."""
    return ((ord(letter) << 56) + np.asarray(indices, dtype=np.int64)).tolist()


SMALLEST_ROOT = 1e-300
"""The least whitened residual Huber's slope is divided by: a residual on the threshold is
zero there."""

SMALLEST_RANGE = 1e-6
"""The least floor distance a range's direction is taken from, metres."""

CALIBRATION_KEY = gtsam.symbol("c", 0)
"""The key of the odometry's calibration (b rad / m, c fraction)."""

_UNIT = {n: gtsam.noiseModel.Unit.Create(n) for n in (1, 2, 3)}


def robust_whiten(r: np.ndarray, k: float | None) -> tuple[np.ndarray, np.ndarray]:
    """Huber's loss as a least-squares residual: (e, de/dr) with e^2 / 2 = rho(r).

    rho(r) = r^2 / 2 for |r| <= k, and k |r| - k^2 / 2 beyond: the residual is sign(r)
    sqrt(2 k |r| - k^2) there, with derivative k / |e|. ``k`` None gives r itself.
    """
    if k is None:
        return r, np.ones_like(r)
    big = np.abs(r) > k
    e = r.copy()
    slope = np.ones_like(r)
    root = np.sqrt(np.maximum(2 * k * np.abs(r[big]) - k * k, 0.0))
    e[big] = np.sign(r[big]) * root
    slope[big] = k / np.maximum(root, SMALLEST_ROOT)
    return e, slope


class State:
    """The values of a graph as arrays: poses of frames ``lo``..``hi``, marks, calibration.

    Parameters
    ----------
    values : gtsam.Values
    lo : int
        The first frame whose pose ``values`` holds; all frames from it to the last are there.
    marks : sequence of int
        The mark indices whose position ``values`` holds.
    heights : sequence of int
        The mark indices whose height it holds.
    calibrated : bool
        Whether it holds the calibration.
    """

    def __init__(self, values, lo: int, marks, heights, calibrated: bool) -> None:
        self.lo = lo
        self.poses = gtsam.utilities.extractPose2(values).reshape(-1, 3)
        self.marks = {j: np.asarray(values.atPoint2(mark_key(j)), float) for j in marks}
        self.heights = {j: float(values.atVector(height_key(j))[0]) for j in heights}
        self.calibration = (
            np.asarray(values.atVector(CALIBRATION_KEY), float) if calibrated else np.zeros(2)
        )

    def pose(self, frames) -> np.ndarray:
        """Poses (K, 3) of the given frames."""
        return self.poses[np.asarray(frames) - self.lo]


class OdometryFactors:
    """The odometry between consecutive frames, with the calibration as an unknown.

    The error of the increment from frame k to k + 1 is the relative pose of the two pose
    variables minus the corrected increment (:func:`~vislandmark.tracking.motion.relative_motion`),
    whitened by the Cholesky factor of its covariance.

    Parameters
    ----------
    first : int
        The frame the first increment starts from.
    d, dturn : ndarray, shape (K,)
        The increments, metres and radians.
    covariance : ndarray, shape (K, 3, 3)
        Their covariances (:func:`~vislandmark.tracking.motion.increment_covariance`).
    calibrated : bool
        Whether the calibration is a variable; else it is (0, 0).
    """

    def __init__(self, first: int, d, dturn, covariance, calibrated: bool) -> None:
        self.frames = first + np.arange(len(d))
        self.d = np.asarray(d, float)
        self.dturn = np.asarray(dturn, float)
        self.whiten = np.linalg.inv(np.linalg.cholesky(covariance))
        self.calibrated = calibrated

    def _linear(self, state: State, jacobians: bool):
        a = state.pose(self.frames)
        b = state.pose(self.frames + 1)
        predicted, jac_c = relative_motion(self.d, self.dturn, *state.calibration)
        ca, sa = np.cos(a[:, 2]), np.sin(a[:, 2])
        dx, dy = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
        rel = np.column_stack([ca * dx + sa * dy, -sa * dx + ca * dy, b[:, 2] - a[:, 2]])
        err = rel - predicted
        err[:, 2] = wrap_angle(err[:, 2])
        white = np.einsum("kij,kj->ki", self.whiten, err)
        if not jacobians:
            return white, None
        k = len(err)
        ja = np.zeros((k, 3, 3))
        ja[:, 0, 0] = ja[:, 1, 1] = ja[:, 2, 2] = -1.0
        ja[:, 0, 2] = rel[:, 1]
        ja[:, 1, 2] = -rel[:, 0]
        cr, sr = np.cos(rel[:, 2]), np.sin(rel[:, 2])
        jb = np.zeros((k, 3, 3))
        jb[:, 0, 0], jb[:, 0, 1] = cr, -sr
        jb[:, 1, 0], jb[:, 1, 1] = sr, cr
        jb[:, 2, 2] = 1.0
        blocks = [self.whiten @ ja, self.whiten @ jb]
        if self.calibrated:
            blocks.append(-(self.whiten @ jac_c))
        return white, blocks

    def error(self, state: State) -> float:
        """Half the sum of the squared whitened errors."""
        white, _ = self._linear(state, False)
        return 0.5 * float(np.sum(white**2))

    def linearize(self, state: State) -> list:
        """One ``JacobianFactor`` per increment: A delta = -error."""
        white, blocks = self._linear(state, True)
        ends = keys("x", self.frames), keys("x", self.frames + 1)
        rhs = -white
        if self.calibrated:
            return [
                gtsam.JacobianFactor(ka, aa, kb, ab, CALIBRATION_KEY, ac, r, _UNIT[3])
                for ka, kb, aa, ab, ac, r in zip(*ends, *blocks, rhs)
            ]
        return [
            gtsam.JacobianFactor(ka, aa, kb, ab, r, _UNIT[3])
            for ka, kb, aa, ab, r in zip(*ends, *blocks, rhs)
        ]


class _ScalarFactors:
    """Factors of one scalar measurement each: their normalised residuals and loss, from the
    subclass's ``_linear(state, jacobians)`` and ``robust``."""

    robust: float | None

    def residuals(self, state: State) -> np.ndarray:
        """(predicted - measured) / sigma for each measurement."""
        return self._linear(state, False)[0]

    def error(self, state: State) -> float:
        """The sum of Huber's loss (or half the squares) of the normalised residuals."""
        e, _ = robust_whiten(self.residuals(state), self.robust)
        return 0.5 * float(np.sum(e**2))


def _pose_columns(world: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """(N, 1, 3): a residual's derivative by the pose's retraction (x, y along its own axes,
    as gtsam's ``Pose2``; the heading's column 0) from its derivative ``world`` (N, 2) by the
    pose's position in the floor frame, at ``heading`` (N,) radians."""
    c, s = np.cos(heading), np.sin(heading)
    jx = np.zeros((len(world), 1, 3))
    jx[:, 0, 0] = world[:, 0] * c + world[:, 1] * s
    jx[:, 0, 1] = -world[:, 0] * s + world[:, 1] * c
    return jx


class ElevationFactors(_ScalarFactors):
    """Elevations of marks: atan2(z - mount_height, range) against the measured angle.

    Parameters
    ----------
    frames : ndarray of int, shape (S,)
        The frame of each elevation.
    marks : ndarray of int, shape (S,)
        The mark index of each.
    measured : ndarray, shape (S,)
        Radians.
    mount_height : float
        The camera's optical centre above the floor, metres.
    sigma : float
        The elevations' noise, radians.
    fixed : dict of int to float
        Heights of marks that are not variables (known marks), metres; every other mark's
        height is the variable ``h`` of its index.
    robust : float or None
        Huber's k, in sigmas; None for a Gaussian loss.
    """

    def __init__(self, frames, marks, measured, mount_height, sigma, fixed, robust) -> None:
        self.frames = np.asarray(frames, np.int64)
        self.marks = np.asarray(marks, np.int64)
        self.measured = np.asarray(measured, float)
        self.mount_height = float(mount_height)
        self.sigma = float(sigma)
        self.fixed = dict(fixed)
        self.robust = robust
        self.free = np.array([m not in self.fixed for m in self.marks], dtype=bool)

    def _linear(self, state: State, jacobians: bool):
        pose = state.pose(self.frames)
        xy = np.array([state.marks[m] for m in self.marks]).reshape(-1, 2)
        z = np.array([self.fixed[m] if m in self.fixed else state.heights[m] for m in self.marks])
        rel = xy - pose[:, :2]
        rho = np.hypot(rel[:, 0], rel[:, 1])
        dz = z - self.mount_height
        r = (np.arctan2(dz, rho) - self.measured) / self.sigma
        if not jacobians:
            return r, None
        e, slope = robust_whiten(r, self.robust)
        q = slope / (self.sigma * (rho**2 + dz**2))
        unit = rel / rho[:, None]
        d_rho = (-dz * q)[:, None]
        jx = _pose_columns(-unit * d_rho, pose[:, 2])
        jl = (unit * d_rho)[:, None, :]
        jh = (rho * q)[:, None, None]
        return r, (e, jx, jl, jh)

    def linearize(self, state: State) -> list:
        """One ``JacobianFactor`` per elevation."""
        _, (e, jx, jl, jh) = self._linear(state, True)
        rhs = -e[:, None]
        xs, ls, hs = keys("x", self.frames), keys("l", self.marks), keys("h", self.marks)
        unit = _UNIT[1]
        return [
            gtsam.JacobianFactor(kx, ax, kl, al, kh, ah, r, unit)
            if free
            else gtsam.JacobianFactor(kx, ax, kl, al, r, unit)
            for kx, kl, kh, ax, al, ah, r, free in zip(
                xs, ls, hs, jx, jl, jh, rhs, self.free.tolist()
            )
        ]


class RangeFactors(_ScalarFactors):
    """Ranges to marks: the floor distance from the pose to the mark against the measured one.

    The ranges are horizontal, on the floor, as the sighting model's
    (:func:`~vislandmark.pose.geometry.predict_ranges`, :attr:`~vislandmark.tracking.
    Sightings.range`).

    Parameters
    ----------
    frames : ndarray of int, shape (S,)
        The frame of each range.
    marks : ndarray of int, shape (S,)
        The mark index of each.
    measured : ndarray, shape (S,)
        Floor distances, metres.
    sigma : ndarray, shape (S,)
        Their std, metres.
    robust : float or None
        Huber's k, in sigmas; None for a Gaussian loss.
    """

    def __init__(self, frames, marks, measured, sigma, robust) -> None:
        self.frames = np.asarray(frames, np.int64)
        self.marks = np.asarray(marks, np.int64)
        self.measured = np.asarray(measured, float)
        self.sigma = np.asarray(sigma, float)
        self.robust = robust

    def _linear(self, state: State, jacobians: bool):
        pose = state.pose(self.frames)
        xy = np.array([state.marks[m] for m in self.marks]).reshape(-1, 2)
        rel = xy - pose[:, :2]
        rho = np.maximum(np.hypot(rel[:, 0], rel[:, 1]), SMALLEST_RANGE)
        r = (rho - self.measured) / self.sigma
        if not jacobians:
            return r, None
        e, slope = robust_whiten(r, self.robust)
        unit = rel / rho[:, None] * (slope / self.sigma)[:, None]
        jx = _pose_columns(-unit, pose[:, 2])
        jl = unit[:, None, :]
        return r, (e, jx, jl)

    def linearize(self, state: State) -> list:
        """One ``JacobianFactor`` per range."""
        _, (e, jx, jl) = self._linear(state, True)
        rhs = -e[:, None]
        xs, ls = keys("x", self.frames), keys("l", self.marks)
        return [
            gtsam.JacobianFactor(kx, ax, kl, al, r, _UNIT[1])
            for kx, kl, ax, al, r in zip(xs, ls, jx, jl, rhs)
        ]
