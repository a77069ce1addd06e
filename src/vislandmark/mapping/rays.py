"""What a followed mark's rays predict for the next frame: its bearing and elevation there.

A mark followed across frames leaves one ray per frame, cast from the vehicle's dead-reckoned
pose (the follower's own frame, started at the first frame). Where its rays spread by
:data:`PREDICT_PARALLAX` or more they meet at a point, with a covariance from the bearing
noise, and the next frame's bearing and elevation follow from that point and the next pose,
with their std (:func:`predict_point`). Until then the mark lies somewhere along its last ray,
and the next bearing is one of those of the ray's points: :func:`predict_ray` samples the ray
in inverse depth, each point with a prior cost (the range a mark is recognised at), as
bearing-only SLAM initialises a landmark (Civera, Davison & Montiel 2008). The elevation, when
measured, follows along the ray from the last one: the mark's height above the camera is its
range times the tangent of the elevation, so that a mark at another height is told apart.
"""

from __future__ import annotations

import math

import numpy as np

from ..pose.geometry import wrap_angle
from .triangulation import MAX_RANGE, parallax

PREDICT_PARALLAX = math.radians(1.0)
"""Least parallax of a followed mark's rays from which its point, not its last ray, predicts
its next bearing, radians."""

NEAREST = 0.5
"""The nearest range a ray's points are sampled at, metres."""

TYPICAL_INVERSE_DEPTH = 1.0 / 3.0
"""The inverse depth (1 / metres) a mark is first taken to be at: 3 m, the middle of the
recognisers' range."""

INVERSE_DEPTH_STD = 0.4
"""The std of that prior, 1 / metres: ranges from about 0.9 m to infinity lie within two."""

RAY_SAMPLES = 24
"""Points sampled along a ray, evenly in inverse depth from infinity to :data:`NEAREST`."""

FAR = 1e6
"""The range of the ray's point at infinity, metres."""

LEAST_RANGE = 1e-3
"""The least range a ray's weight or a prediction is computed from, metres."""


def meet_point(origins, directions, sigma: float):
    """The point nearest in angle to the rays, and its covariance; None when they spread by
    less than :data:`PREDICT_PARALLAX`, meet behind the last ray or beyond
    :data:`~vislandmark.mapping.triangulation.MAX_RANGE`.

    Parameters
    ----------
    origins : ndarray, shape (M, 2)
        Metres.
    directions : ndarray, shape (M,)
        Radians, counter-clockwise from +x.
    sigma : float
        The bearings' noise, radians.

    Returns
    -------
    (ndarray of shape (2,), ndarray of shape (2, 2)) or None
        Metres and m^2.
    """
    if len(directions) < 2 or parallax(directions) < PREDICT_PARALLAX:
        return None
    normals = np.column_stack([-np.sin(directions), np.cos(directions)])
    weights = np.ones(len(directions))
    xy = info = None
    for _ in range(3):
        a = normals * weights[:, None]
        info = a.T @ normals
        if np.linalg.cond(info) > 1e12:
            return None
        xy = np.linalg.solve(info, a.T @ np.einsum("ij,ij->i", normals, origins))
        weights = 1.0 / np.maximum(np.sum((xy - origins) ** 2, axis=1), LEAST_RANGE**2)
    rel = xy - origins[-1]
    ahead = rel @ np.array([math.cos(directions[-1]), math.sin(directions[-1])])
    if ahead <= 0 or math.hypot(*rel) > MAX_RANGE:
        return None
    return xy, sigma**2 * np.linalg.inv(info)


def predict_point(xy, covariance, last_origin, last_elevation, pose, sigma: float):
    """The bearing and elevation a met point predicts from ``pose``, with their std.

    Parameters
    ----------
    xy, covariance : ndarray
        The point (metres) and its covariance (m^2), from :func:`meet_point`.
    last_origin : ndarray, shape (2,)
        Where its last ray was cast from, metres.
    last_elevation : float
        That ray's elevation, radians above the camera's horizontal plane; NaN when not
        measured.
    pose : ndarray, shape (3,)
        The next frame's pose: metres, radians.
    sigma : float
        The bearings' (and elevations') noise, radians.

    Returns
    -------
    bearing, bearing_std, elevation, elevation_std : float
        Radians; the elevation NaN when not measured.
    """
    rel = xy - pose[:2]
    rho = max(math.hypot(*rel), LEAST_RANGE)
    bearing = math.atan2(rel[1], rel[0]) - pose[2]
    gradient = np.array([-rel[1], rel[0]]) / rho**2
    bearing_std = math.sqrt(gradient @ covariance @ gradient + sigma**2)
    elevation = elevation_std = math.nan
    if math.isfinite(last_elevation):
        last_rho = max(math.hypot(*(xy - last_origin)), LEAST_RANGE)
        elevation = math.atan2(last_rho * math.tan(last_elevation), rho)
        unit = rel / rho
        relative = min(math.sqrt(unit @ covariance @ unit) / rho, 1.0)
        elevation_std = math.hypot(math.sqrt(2.0) * sigma, (elevation - last_elevation) * relative)
    return bearing, bearing_std, elevation, elevation_std


def predict_ray(origin, direction, last_elevation, pose):
    """The bearings and elevations of :data:`RAY_SAMPLES` points along a ray seen from
    ``pose``, and each point's prior cost.

    Parameters
    ----------
    origin : ndarray, shape (2,)
        Metres.
    direction : float
        Radians, counter-clockwise from +x.
    last_elevation : float
        The ray's elevation, radians; NaN when not measured.
    pose : ndarray, shape (3,)
        Metres, radians.

    Returns
    -------
    bearing, elevation, prior : ndarray, shape (RAY_SAMPLES,)
        Radians (elevations NaN when not measured); the prior cost, in squared sigmas of the
        inverse depth (:data:`TYPICAL_INVERSE_DEPTH`, :data:`INVERSE_DEPTH_STD`).
    """
    inverse = np.linspace(0.0, 1.0 / NEAREST, RAY_SAMPLES)
    ranges = np.where(inverse > 0, 1.0 / np.maximum(inverse, 1.0 / FAR), FAR)
    points = origin + ranges[:, None] * np.array([math.cos(direction), math.sin(direction)])
    rel = points - pose[:2]
    rho = np.maximum(np.hypot(rel[:, 0], rel[:, 1]), LEAST_RANGE)
    bearing = wrap_angle(np.arctan2(rel[:, 1], rel[:, 0]) - pose[2])
    elevation = np.arctan2(ranges * math.tan(last_elevation), rho)
    prior = ((inverse - TYPICAL_INVERSE_DEPTH) / INVERSE_DEPTH_STD) ** 2
    return bearing, elevation, prior
