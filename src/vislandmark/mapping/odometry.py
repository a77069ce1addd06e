"""The odometry between the survey's frames, and its errors as the survey's graph models them.

Between frames i and i + 1 the odometry reports an increment (d metres forward, signed;
dturn radians counter-clockwise), the model of :mod:`vislandmark.pose.motion`. A badly
calibrated vehicle's odometry errs steadily, and the survey estimates both errors with the map:
the heading drift b (radians per metre driven, either way) and the distance scale correction c
(a fraction: -0.03 for odometry that reads 3 % long), so that the true increment is

    d' = (1 + c) d,   dturn' = dturn - b |d|

and the pose of frame i + 1 in the frame of pose i is (d' cos(dturn'/2), d' sin(dturn'/2),
dturn'). What is left is random, a walk whose variance grows with the distance and the turn:

    var(d) = slip^2 |d|,  var(dturn) = turn_slip^2 |dturn| + drift^2 |d|,
    var(sideways) = LATERAL_SLIP^2 |d|

plus :data:`STILL` per frame, so that a vehicle standing still may be jostled a little.
"""

from __future__ import annotations

import numpy as np

from .._validate import check_number
from ..pose.motion import DRIFT, SLIP, TURN_SLIP, OdometryTrack

LATERAL_SLIP = 0.005
"""Random sideways error, m / sqrt(m): 5 mm after 1 m."""

STILL = (1e-4, 1e-4)
"""Noise of every frame's increment, however small: metres (each of x, y) and radians."""

STAMP_SLACK = 0.1
"""How far a frame's stamp may lie outside the odometry's samples, seconds."""


def frame_increments(stamps, odometry) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The frames' stamps and the odometry's increments between consecutive frames.

    Parameters
    ----------
    stamps : array_like, shape (N,)
        Frame stamps, seconds, increasing.
    odometry : OdometryTrack, odometry samples, or array_like of shape (N - 1, 2)
        An :class:`~vislandmark.pose.motion.OdometryTrack`; an object with arrays ``stamp``,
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


def increment_covariances(
    d, dturn, *, slip: float = SLIP, turn_slip: float = TURN_SLIP, drift: float = DRIFT
) -> np.ndarray:
    """Covariances of the relative poses the increments predict, in the first pose's frame.

    Parameters
    ----------
    d, dturn : ndarray, shape (K,)
        Metres and radians.
    slip, turn_slip, drift : float
        m / sqrt(m), rad / sqrt(rad), rad / sqrt(m) (see the module's notes).

    Returns
    -------
    ndarray, shape (K, 3, 3)
        Of (x, y, heading): m^2, m rad, rad^2.
    """
    slip = check_number(slip, "slip", low=0.0)
    turn_slip = check_number(turn_slip, "turn_slip", low=0.0)
    drift = check_number(drift, "drift", low=0.0)
    d = np.asarray(d, dtype=float)
    dturn = np.asarray(dturn, dtype=float)
    ad = np.abs(d)
    c, s = np.cos(dturn / 2), np.sin(dturn / 2)
    g = np.zeros(d.shape + (3, 2))
    g[..., 0, 0], g[..., 0, 1] = c, -d * s / 2
    g[..., 1, 0], g[..., 1, 1] = s, d * c / 2
    g[..., 2, 1] = 1.0
    q = np.zeros(d.shape + (2, 2))
    q[..., 0, 0] = slip**2 * ad
    q[..., 1, 1] = turn_slip**2 * np.abs(dturn) + drift**2 * ad
    cov = g @ q @ np.swapaxes(g, -1, -2)
    side = np.stack([-s, c, np.zeros_like(c)], axis=-1)
    cov += (LATERAL_SLIP**2 * ad)[..., None, None] * side[..., :, None] * side[..., None, :]
    cov[..., 0, 0] += STILL[0] ** 2
    cov[..., 1, 1] += STILL[0] ** 2
    cov[..., 2, 2] += STILL[1] ** 2
    return cov


def predict(d, dturn, bias: float, scale: float) -> tuple[np.ndarray, np.ndarray]:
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
        As for :func:`predict`.

    Returns
    -------
    ndarray, shape (K, 3)
        The poses after each increment (with ``backwards``, before each, in driving order).
    """
    relative, _ = predict(d, dturn, bias, scale)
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
