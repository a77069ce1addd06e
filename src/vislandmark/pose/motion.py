"""The vehicle's motion between frames: the odometry increment model (thesis §7.2).

One model moves every pose in the package: the filter's prediction, the tracker's hypotheses
and the simulated drive's odometry. An increment is a signed forward distance d (metres,
negative in reverse) and a turn dtheta (radians, counter-clockwise), applied at the mid heading:

    x' = x + d cos(heading + dtheta / 2),  y' = y + d sin(heading + dtheta / 2),
    heading' = heading + dtheta

:class:`Odometry` holds sampled odometry poses (as :func:`vislandmark.sources.read_odometry`
reads them from a bag or a CSV), and :class:`OdometryTrack` turns them into the increment
between two stamps.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .geometry import wrap_angle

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


def step_jacobians(pose, d: float, dturn: float) -> tuple[np.ndarray, np.ndarray]:
    """Jacobians of :func:`step` at one pose: by the pose (3 x 3) and by (d, dturn) (3 x 2)."""
    mid = float(pose[2]) + dturn / 2
    c, s = math.cos(mid), math.sin(mid)
    f = np.array([[1.0, 0.0, -d * s], [0.0, 1.0, d * c], [0.0, 0.0, 1.0]])
    g = np.array([[c, -d * s / 2], [s, d * c / 2], [0.0, 1.0]])
    return f, g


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
