"""The odometry model (thesis §7.2): how an increment moves a pose, and how it errs.

One model moves every pose: the filter's prediction and the tracker's hypotheses, the survey's
graph and dead reckoning, and the simulated drive's odometry. An increment is a signed forward
distance d (metres, negative in reverse) and a turn dtheta (radians, counter-clockwise),
applied at the mid heading:

    x' = x + d cos(heading + dtheta / 2),  y' = y + d sin(heading + dtheta / 2),
    heading' = heading + dtheta

A badly calibrated vehicle's odometry errs steadily: a heading drift b (radians per metre driven,
either way) and a distance scale correction c (a fraction: -0.03 for odometry that reads 3 %
long), so that the true increment is (:func:`correct`)

    d' = (1 + c) d,   dtheta' = dtheta - b |d|

What is left is random (:class:`MotionNoise`, :func:`increment_covariance`), a walk whose
variance grows with the distance and the turn:

    var(d) = slip^2 |d|,  var(dtheta) = turn_slip^2 |dtheta| + drift^2 |d|,
    var(sideways) = lateral_slip^2 |d|

plus a floor per increment, so that a vehicle standing still may be jostled a little. Without
odometry a pose wanders by :data:`WANDER` per square root of a second.

:class:`Odometry` holds sampled odometry poses (as :func:`vislandmark.sources.read_odometry`
reads them from a bag or a CSV), and :class:`OdometryTrack` turns them into the increment
between two stamps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from .._validate import check_number
from ..pose.geometry import wrap_angle

SLIP = 0.02
"""Random forward-distance error of odometry, m / sqrt(m): 2 cm after 1 m."""

TURN_SLIP = 0.02
"""Random turn error, rad / sqrt(rad)."""

DRIFT = math.radians(1.0)
"""Random heading error per distance, rad / sqrt(m): 1° after 1 m."""

BIAS_STD = math.radians(5.0)
"""Prior standard deviation of the odometry's steady heading drift, rad / m (learnt)."""

BIAS_WALK = math.radians(0.5)
"""How far that heading drift may wander, rad / m per sqrt(m) driven."""

SCALE_STD = 0.05
"""Prior standard deviation of the odometry's distance scale error, fraction (learnt)."""

LATERAL_SLIP = 0.005
"""Random sideways error the survey's graph allows, m / sqrt(m): 5 mm after 1 m."""

FLOOR = (1e-4, 1e-4)
"""Noise the survey's graph gives every increment, however small: metres (each of x, y) and
radians."""

WANDER = (0.5, 0.5, 0.2)
"""Without odometry: the random walk of a vehicle that may move, in x, y (m / sqrt(s)) and
heading (rad / sqrt(s))."""


@dataclass(frozen=True)
class MotionNoise:
    """The odometry's errors: the random walk of its increments, and the priors of its steady
    heading drift and distance scale, which the filters and the survey learn.

    Attributes
    ----------
    slip : float
        Forward distance error, m / sqrt(m) (0.02: 2 cm after 1 m).
    turn_slip : float
        Turn error, rad / sqrt(rad).
    drift : float
        Random heading error per distance, rad / sqrt(m).
    lateral_slip : float
        Sideways error, m / sqrt(m).
    floor : (float, float)
        Noise of every increment, however small: metres (each of x, y) and radians.
    bias_std : float
        Prior standard deviation of the heading drift b, rad / m; 0: not learnt.
    bias_walk : float
        How far b may wander, rad / m per sqrt(m) driven.
    scale_std : float
        Prior standard deviation of the scale correction c, fraction; 0: not learnt.
    scale_walk : float
        How far c may wander, fraction per sqrt(m) driven.
    """

    slip: float = SLIP
    turn_slip: float = TURN_SLIP
    drift: float = DRIFT
    lateral_slip: float = 0.0
    floor: tuple[float, float] = (0.0, 0.0)
    bias_std: float = BIAS_STD
    bias_walk: float = BIAS_WALK
    scale_std: float = SCALE_STD
    scale_walk: float = 0.0

    def __post_init__(self) -> None:
        for name in (
            "slip",
            "turn_slip",
            "drift",
            "lateral_slip",
            "bias_std",
            "bias_walk",
            "scale_std",
            "scale_walk",
        ):
            object.__setattr__(self, name, check_number(getattr(self, name), name, low=0.0))
        floor = tuple(check_number(v, "floor", low=0.0) for v in self.floor)
        if len(floor) != 2:
            raise ValueError(f"The parameter `floor` must be (metres, radians), got {self.floor}")
        object.__setattr__(self, "floor", floor)

    def scaled(self, factor: float) -> MotionNoise:
        """The same noise with the random walk's standard deviations (``slip``, ``turn_slip``,
        ``drift``) multiplied by ``factor``."""
        return replace(
            self,
            slip=self.slip * factor,
            turn_slip=self.turn_slip * factor,
            drift=self.drift * factor,
        )

    def fixed(self) -> MotionNoise:
        """The same noise with the drift and scale not learnt (their priors 0)."""
        return replace(self, bias_std=0.0, scale_std=0.0)


SURVEY_NOISE = MotionNoise(lateral_slip=LATERAL_SLIP, floor=FLOOR)
"""The survey's odometry noise: the tracker's, with a sideways slip and a floor per increment,
so that the graph's odometry factors stay well conditioned between frames that barely move."""


def step(poses, d, dturn) -> np.ndarray:
    """Poses moved by one increment each.

    Parameters
    ----------
    poses : array_like, shape (..., 3)
        x, y (metres), heading (radians).
    d : float or array_like
        Forward distance, metres, signed; broadcast against ``poses[..., 0]``.
    dturn : float or array_like
        Turn, radians, counter-clockwise.

    Returns
    -------
    ndarray, shape (..., 3)
        The moved poses, headings wrapped to [-pi, pi).
    """
    poses = np.asarray(poses, dtype=float)
    mid = poses[..., 2] + np.asarray(dturn) / 2
    out = np.empty(np.broadcast_shapes(poses.shape, np.shape(mid) + (3,)))
    out[..., 0] = poses[..., 0] + d * np.cos(mid)
    out[..., 1] = poses[..., 1] + d * np.sin(mid)
    out[..., 2] = wrap_angle(poses[..., 2] + dturn)
    return out


def step_jacobians(pose, d, dturn) -> tuple[np.ndarray, np.ndarray]:
    """Jacobians of :func:`step`: by the pose and by the increment (d, dturn).

    Parameters
    ----------
    pose : array_like, shape (..., 3) or (3,)
        x, y (metres), heading (radians); only the heading enters.
    d, dturn : float or array_like
        The increment, metres and radians, broadcast against the headings.

    Returns
    -------
    by_pose : ndarray, shape (..., 3, 3)
    by_increment : ndarray, shape (..., 3, 2)
        Of (x, y, heading) by (d, dturn).
    """
    heading = np.asarray(pose, dtype=float)[..., 2]
    d = np.asarray(d, dtype=float)
    mid = heading + np.asarray(dturn, dtype=float) / 2
    c, s = np.cos(mid), np.sin(mid)
    shape = np.broadcast_shapes(c.shape, d.shape)
    f = np.zeros(shape + (3, 3))
    f[..., 0, 0] = f[..., 1, 1] = f[..., 2, 2] = 1.0
    f[..., 0, 2] = -d * s
    f[..., 1, 2] = d * c
    g = np.zeros(shape + (3, 2))
    g[..., 0, 0], g[..., 0, 1] = c, -d * s / 2
    g[..., 1, 0], g[..., 1, 1] = s, d * c / 2
    g[..., 2, 1] = 1.0
    return f, g


def correct(d, dturn, bias, scale):
    """The increments corrected for the odometry's steady errors: d' = (1 + c) d and
    dturn' = dturn - b |d| (metres, radians; ``bias`` b in rad / m, ``scale`` c a fraction)."""
    return (1.0 + scale) * d, dturn - bias * np.abs(d)


def increment_covariance(
    d, dturn, noise: MotionNoise, *, heading=0.0, bias=0.0, scale=0.0
) -> np.ndarray:
    """Covariances of the poses the increments reach, from their random errors.

    Parameters
    ----------
    d, dturn : float or array_like, shape (K,)
        The increments as the odometry reports them, metres and radians.
    noise : MotionNoise
    heading : float or array_like, keyword only
        The heading at each increment's start, radians: 0 gives the covariance in the frame of
        the pose before it.
    bias, scale : float, keyword only
        The odometry's heading drift (rad / m) and scale correction (fraction) in use: the
        increment moves the pose as corrected (:func:`correct`).

    Returns
    -------
    ndarray, shape (K, 3, 3) or (3, 3)
        Of (x, y, heading): m^2, m rad, rad^2.
    """
    d = np.asarray(d, dtype=float)
    dturn = np.asarray(dturn, dtype=float)
    ad = np.abs(d)
    moved, turn = correct(d, dturn, bias, scale)
    heading = np.asarray(heading, dtype=float)
    _, g = step_jacobians(heading[..., None] * [0.0, 0.0, 1.0], moved, turn)
    g[..., :, 0] *= 1.0 + scale
    q = np.zeros(np.shape(ad) + (2, 2))
    q[..., 0, 0] = noise.slip**2 * ad
    q[..., 1, 1] = noise.turn_slip**2 * np.abs(dturn) + noise.drift**2 * ad
    cov = g @ q @ np.swapaxes(g, -1, -2)
    if noise.lateral_slip:
        mid = heading + turn / 2
        side = np.stack([-np.sin(mid), np.cos(mid), np.zeros_like(mid)], axis=-1)
        cov += (noise.lateral_slip**2 * ad)[..., None, None] * (
            side[..., :, None] * side[..., None, :]
        )
    cov[..., 0, 0] += noise.floor[0] ** 2
    cov[..., 1, 1] += noise.floor[0] ** 2
    cov[..., 2, 2] += noise.floor[1] ** 2
    return cov


def wander_covariance(seconds: float) -> np.ndarray:
    """The covariance (3 x 3: m^2, rad^2) a pose gains in ``seconds`` without odometry
    (:data:`WANDER`)."""
    return np.diag(np.square(WANDER)) * seconds


def integrate(start, d, dturn) -> np.ndarray:
    """The poses reached from ``start`` by a sequence of increments, in order.

    Parameters
    ----------
    start : array_like, shape (3,)
        x, y (metres), heading (radians).
    d, dturn : array_like, shape (N,)
        Forward distances (metres, signed) and turns (radians).

    Returns
    -------
    ndarray, shape (N + 1, 3)
        ``start`` and the pose after each increment; headings unwrapped (continuous).
    """
    x0, y0, h0 = (float(v) for v in np.asarray(start, dtype=float).reshape(3))
    d = np.asarray(d, dtype=float)
    dturn = np.asarray(dturn, dtype=float)
    theta = h0 + np.concatenate([[0.0], np.cumsum(dturn)])
    mid = theta[:-1] + dturn / 2
    x = x0 + np.concatenate([[0.0], np.cumsum(d * np.cos(mid))])
    y = y0 + np.concatenate([[0.0], np.cumsum(d * np.sin(mid))])
    return np.column_stack([x, y, theta])


def increments(poses, forward=None) -> tuple[np.ndarray, np.ndarray]:
    """The increments between consecutive poses of a path: the inverse of :func:`integrate`.

    Parameters
    ----------
    poses : array_like, shape (N, 3)
        x, y (metres), heading (radians).
    forward : array_like of bool, shape (N,), optional
        Whether the vehicle drives forwards at each pose; without it, the sign of each step
        comes from its direction against the mid heading.

    Returns
    -------
    d : ndarray, shape (N - 1,)
        Forward distances, metres: the step's length along the mid heading (negative in
        reverse).
    dturn : ndarray, shape (N - 1,)
        Turns, radians, wrapped.
    """
    poses = np.asarray(poses, dtype=float)
    delta = np.diff(poses[:, :2], axis=0)
    dturn = wrap_angle(np.diff(poses[:, 2]))
    if forward is None:
        mid = poses[:-1, 2] + dturn / 2
        d = delta[:, 0] * np.cos(mid) + delta[:, 1] * np.sin(mid)
    else:
        sign = np.where(np.asarray(forward, dtype=bool)[1:], 1.0, -1.0)
        d = np.hypot(delta[:, 0], delta[:, 1]) * sign
    return d, dturn


def compose(pose, delta) -> np.ndarray:
    """``pose`` followed by ``delta`` given in its own frame (x forward, y left), SE(2).

    Parameters
    ----------
    pose, delta : array_like, shape (..., 3)
        x, y (metres), heading (radians).

    Returns
    -------
    ndarray, shape (..., 3)
    """
    pose = np.asarray(pose, dtype=float)
    delta = np.asarray(delta, dtype=float)
    c, s = np.cos(pose[..., 2]), np.sin(pose[..., 2])
    out = np.empty(np.broadcast_shapes(pose.shape, delta.shape))
    out[..., 0] = pose[..., 0] + c * delta[..., 0] - s * delta[..., 1]
    out[..., 1] = pose[..., 1] + s * delta[..., 0] + c * delta[..., 1]
    out[..., 2] = wrap_angle(pose[..., 2] + delta[..., 2])
    return out


def relative(pose_from, pose_to) -> np.ndarray:
    """``pose_to`` in the frame of ``pose_from``: the inverse of :func:`compose`."""
    a = np.asarray(pose_from, dtype=float)
    b = np.asarray(pose_to, dtype=float)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    dx, dy = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = c * dx + s * dy
    out[..., 1] = -s * dx + c * dy
    out[..., 2] = wrap_angle(b[..., 2] - a[..., 2])
    return out


class Odometry(NamedTuple):
    """Odometry poses in time order, in the odometry's own frame.

    Attributes
    ----------
    stamp : ndarray of float
        Seconds, strictly increasing.
    x, y : ndarray of float
        Position, metres.
    heading : ndarray of float
        Heading, radians counter-clockwise from +x.
    """

    stamp: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray


class OdometryTrack:
    """Odometry poses sampled in time, as increments between any two stamps.

    Parameters
    ----------
    odometry
        An object with arrays ``stamp`` (seconds, increasing), ``x``, ``y`` (metres) and
        ``heading`` (radians) in the odometry's own frame, such as :class:`Odometry`.
    """

    def __init__(self, odometry) -> None:
        self.stamp = np.asarray(odometry.stamp, dtype=float)
        self.x = np.asarray(odometry.x, dtype=float)
        self.y = np.asarray(odometry.y, dtype=float)
        self.heading = np.unwrap(np.asarray(odometry.heading, dtype=float))
        if len(self.stamp) == 0:
            raise ValueError("The parameter `odometry` holds no samples")

    @property
    def span(self) -> tuple[float, float]:
        """The first and last stamp, seconds."""
        return float(self.stamp[0]), float(self.stamp[-1])

    def between(self, t0: float, t1: float) -> tuple[float, float]:
        """(d metres, dturn radians) from ``t0`` to ``t1``, interpolated linearly in the
        samples and clamped to their span: the forward distance along the mid heading."""
        ts = np.array([t0, t1], dtype=float)
        x = np.interp(ts, self.stamp, self.x)
        y = np.interp(ts, self.stamp, self.y)
        h = np.interp(ts, self.stamp, self.heading)
        dturn = float(h[1] - h[0])
        mid = h[0] + dturn / 2
        d = (x[1] - x[0]) * math.cos(mid) + (y[1] - y[0]) * math.sin(mid)
        return float(d), dturn


STAMP_SLACK = 0.1
"""How far a frame's stamp may lie outside the odometry's samples, seconds."""


def frame_increments(stamps, odometry) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The frames' stamps and the odometry's increments between consecutive frames.

    Parameters
    ----------
    stamps : array_like, shape (N,)
        Frame stamps, seconds, increasing.
    odometry : OdometryTrack, odometry samples, or array_like of shape (N - 1, 2)
        An :class:`OdometryTrack`; an object with arrays ``stamp``,
        ``x``, ``y``, ``heading`` (seconds, metres, radians), such as
        :class:`~vislandmark.sources.bags.Odometry`; or the increments themselves, one row
        (d metres, dturn radians) per pair of consecutive frames.

    Returns
    -------
    stamps : ndarray, shape (N,)
    d : ndarray, shape (N - 1,)
        Forward distances, metres, signed.
    dturn : ndarray, shape (N - 1,)
        Turns, radians.

    Raises
    ------
    ValueError
        The stamps are not finite and increasing, the increments are of the wrong shape or not
        finite, or a frame lies more than :data:`STAMP_SLACK` outside the odometry's samples.
    """
    try:
        stamps = np.asarray(stamps, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(
            f"The parameter `stamps` must be an array of seconds, got {stamps!r}"
        ) from None
    if stamps.ndim != 1 or stamps.size < 1:
        raise ValueError(
            f"The parameter `stamps` must be a 1-D array of seconds, got shape {stamps.shape}"
        )
    if not np.all(np.isfinite(stamps)) or np.any(np.diff(stamps) <= 0):
        raise ValueError("The parameter `stamps` must be finite and strictly increasing (seconds)")
    if isinstance(odometry, OdometryTrack) or hasattr(odometry, "stamp"):
        track = odometry if isinstance(odometry, OdometryTrack) else OdometryTrack(odometry)
        t0, t1 = track.span
        if stamps[0] < t0 - STAMP_SLACK or stamps[-1] > t1 + STAMP_SLACK:
            raise ValueError(
                f"The parameter `odometry` covers {t0:.3f}..{t1:.3f} s, but the frames run "
                f"{stamps[0]:.3f}..{stamps[-1]:.3f} s: every frame needs odometry around it"
            )
        steps = np.array(
            [track.between(a, b) for a, b in zip(stamps[:-1], stamps[1:])], dtype=float
        ).reshape(-1, 2)
    else:
        try:
            steps = np.asarray(odometry, dtype=float)
        except (TypeError, ValueError):
            raise TypeError(
                "The parameter `odometry` must be an OdometryTrack, odometry samples or an "
                f"(N - 1, 2) array of increments, got {type(odometry).__name__}"
            ) from None
        if steps.shape != (stamps.size - 1, 2):
            raise ValueError(
                f"The parameter `odometry` must hold one increment (d, dturn) per pair of "
                f"frames, shape ({stamps.size - 1}, 2), got {steps.shape}"
            )
    if not np.all(np.isfinite(steps)):
        raise ValueError("The parameter `odometry` gives increments that are not finite")
    return stamps, steps[:, 0].copy(), steps[:, 1].copy()


def relative_motion(d, dturn, bias: float, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """The relative poses the increments give once corrected, and their derivatives.

    Parameters
    ----------
    d, dturn : ndarray, shape (K,)
        Metres and radians, as the odometry reports them.
    bias : float
        The heading drift b, rad / m.
    scale : float
        The distance scale correction c, fraction.

    Returns
    -------
    relative : ndarray, shape (K, 3)
        (x, y, heading) of each next pose in the frame of the one before: metres, radians.
    jacobian : ndarray, shape (K, 3, 2)
        d relative / d (b, c).
    """
    d = np.asarray(d, dtype=float)
    ad = np.abs(d)
    k = 1.0 + scale
    turn = np.asarray(dturn, dtype=float) - bias * ad
    c, s = np.cos(turn / 2), np.sin(turn / 2)
    relative = np.stack([k * d * c, k * d * s, turn], axis=-1)
    jac = np.zeros(d.shape + (3, 2))
    jac[..., 0, 0] = k * d * ad * s / 2
    jac[..., 1, 0] = -k * d * ad * c / 2
    jac[..., 2, 0] = -ad
    jac[..., 0, 1] = d * c
    jac[..., 1, 1] = d * s
    return relative, jac


def propagate(pose, d, dturn, bias: float, scale: float, *, backwards: bool = False) -> np.ndarray:
    """The poses reached from ``pose`` by the corrected increments, in order.

    Parameters
    ----------
    pose : array_like, shape (3,)
        x, y (metres), heading (radians).
    d, dturn : ndarray, shape (K,)
        The increments in driving order; with ``backwards`` the poses are reached going back
        from ``pose``, which then stands after the last increment.
    bias, scale : float
        As for :func:`relative_motion`.

    Returns
    -------
    ndarray, shape (K, 3)
        The poses after each increment (with ``backwards``, before each, in driving order).
    """
    relative, _ = relative_motion(d, dturn, bias, scale)
    x, y, h = (float(v) for v in pose)
    turns = relative[:, 2]
    if backwards:
        before = h - np.cumsum(turns[::-1])[::-1]
    else:
        before = h + np.concatenate([[0.0], np.cumsum(turns)[:-1]])
    cb, sb = np.cos(before), np.sin(before)
    dx = cb * relative[:, 0] - sb * relative[:, 1]
    dy = sb * relative[:, 0] + cb * relative[:, 1]
    if backwards:
        return np.column_stack(
            [x - np.cumsum(dx[::-1])[::-1], y - np.cumsum(dy[::-1])[::-1], before]
        )
    return np.column_stack([x + np.cumsum(dx), y + np.cumsum(dy), before + turns])
