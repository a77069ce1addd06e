"""A new mark's first position: where its rays meet, and whether they do.

Each sighting is a ray on the floor from the camera's position at that frame, in the direction
heading + bearing. The rays of one mark meet at its position when the poses and the bearings
are right; the spread of their directions (the *parallax*) says how well the meeting point is
fixed along the rays: a mark seen from one direction only has no range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validate import check_int, check_number
from ..pose import DEFAULT_SIGMA
from ..pose.geometry import wrap_angle
from .reasons import LeftOutReason

MIN_PARALLAX = math.radians(5.0)
"""Least parallax (the largest angle between a mark's rays) to place a new mark, radians.

At 5° and the default bearing noise of 0.5° the range along the rays is known to about a tenth
of itself from two rays, which is where a linear estimate and its covariance still hold; below
it the error along the rays is not Gaussian and the mark is left out. The survey's accuracy
aims speak of marks seen from 10° or more; those between 5° and 10° are placed with their
(larger) std, and the summary says which."""

MIN_RAYS = 3
"""Fewest rays to place a new mark: two always meet, a third tells whether they meet at a mark."""

MAX_RANGE = 10.0
"""Farthest a ray may reach its meeting point, metres: twice the recognisers' range."""

MEET_TOLERANCE = math.radians(1.0)
"""Least root-mean-square angle by which rays may miss their meeting point, radians, before a
mark's rays are said not to meet (the tolerance is the larger of this and :data:`MEET_SIGMAS`
sigma): the poses the rays are cast from are estimates too."""

MEET_SIGMAS = 3.0
"""The bearing noise's share of the tolerance of rays that meet, in sigmas."""

PARALLEL = 1e-9
"""Rays whose directions spread less than this (radians) are parallel: they meet nowhere,
whatever the least parallax asked."""

ROUNDS = 3
"""Rounds of the solve: of refusing the rays that point away or reach too far, and of
reweighting the linear solve by the rays' ranges."""

MAX_CONDITION = 1e12
"""The condition number of the linear solve beyond which the rays are taken to meet nowhere."""

CANCELLED = 1e-6
"""The length of the mean unit vector below which the viewing directions cancel out."""

MIN_RANGE = 1e-3
"""The least range a ray's weight is computed from, metres: a ray through its meeting point
does not weigh without bound."""


@dataclass(frozen=True)
class Triangulation:
    """Where a mark's rays meet.

    Attributes
    ----------
    xy : ndarray, shape (2,), or None
        The meeting point, metres; None when refused.
    parallax : float
        The largest angle between the rays used, radians.
    rms : float
        Root-mean-square angle by which the rays used miss ``xy``, radians (NaN when refused
        before they were met).
    used : ndarray of bool, shape (N,)
        The rays used: those in front of the point and within range.
    reason : str
        Empty when placed; otherwise why not, e.g. ``"parallax 3.2° under 5.0°"``.
    code : LeftOutReason or None
        None when placed; otherwise ``reason`` as a code.
    """

    xy: np.ndarray | None
    parallax: float
    rms: float
    used: np.ndarray
    reason: str = ""
    code: LeftOutReason | None = None


def meet_tolerance(sigma: float) -> float:
    """The root-mean-square angle by which rays may miss their meeting point, radians: the
    larger of :data:`MEET_SIGMAS` ``sigma`` and :data:`MEET_TOLERANCE`."""
    return max(MEET_SIGMAS * sigma, MEET_TOLERANCE)


def viewing_direction(point, origins) -> float | None:
    """The mean direction from a point back to where it was seen from, radians.

    The circular mean of the directions from ``point`` to each of ``origins``, each sighting
    weighing one: a mark's mean viewing direction, which for a wall mark seen from in front is
    its normal, the ``facing`` of the map file. None when the directions cancel out (seen from
    all round).

    Parameters
    ----------
    point : array_like, shape (2,)
        Metres.
    origins : array_like, shape (N, 2)
        The camera's floor positions it was seen from, metres.

    Returns
    -------
    float or None
        Radians counter-clockwise from +x, in (-pi, pi].

    Examples
    --------
    >>> round(math.degrees(viewing_direction([0.0, 4.0], [[-1.0, 1.0], [1.0, 1.0]])), 6)
    -90.0
    """
    rel = np.asarray(origins, dtype=float).reshape(-1, 2) - np.asarray(point, dtype=float)
    rho = np.hypot(rel[:, 0], rel[:, 1])
    rel = rel[rho > 0] / rho[rho > 0, None]
    if len(rel) == 0:
        return None
    mean = rel.mean(axis=0)
    if math.hypot(*mean) < CANCELLED:
        return None
    return math.atan2(mean[1], mean[0])


def parallax(directions) -> float:
    """The largest angle between rays of the given directions, radians, in [0, pi].

    Parameters
    ----------
    directions : array_like, shape (N,)
        Radians, counter-clockwise from +x; any number of turns.

    Examples
    --------
    >>> round(math.degrees(parallax(np.radians([350.0, 10.0, 5.0]))), 6)
    20.0
    """
    phi = np.asarray(directions, dtype=float).ravel()
    if phi.size < 2:
        return 0.0
    phi = np.sort(np.mod(phi, 2 * math.pi))
    gaps = np.diff(np.concatenate([phi, [phi[0] + 2 * math.pi]]))
    return float(min(2 * math.pi - gaps.max(), math.pi))


def triangulate(
    origins,
    directions,
    *,
    sigma: float = DEFAULT_SIGMA,
    min_parallax: float = MIN_PARALLAX,
    max_range: float = MAX_RANGE,
    min_rays: int = MIN_RAYS,
) -> Triangulation:
    """The point where rays on the floor meet, least squares in angle, or why they do not.

    The point minimises sum_i ((n_i . (p - o_i)) / r_i)^2, n_i the normal of ray i and r_i its
    range to p (the rays' angular misses, to first order), by reweighted linear solves.
    Rays that point away from the point (behind the camera) or reach it beyond ``max_range``
    are refused, and the point found again from the rest.

    Parameters
    ----------
    origins : array_like, shape (N, 2)
        The camera's floor position for each ray, metres.
    directions : array_like, shape (N,)
        The rays' directions, radians counter-clockwise from +x (heading + bearing).
    sigma : float
        The bearings' noise, radians.
    min_parallax : float
        Least parallax of the rays used, radians.
    max_range : float
        Farthest range, metres.
    min_rays : int
        Fewest rays used, >= 2.

    Returns
    -------
    Triangulation
        ``reason`` is empty when placed, else one of: the parallax under ``min_parallax``;
        fewer than ``min_rays`` rays; more than half of the rays behind the camera or out of range
        (rays that do not meet); the rays missing their point by more than the tolerance
        (:func:`meet_tolerance`, root mean square). ``code`` says which.
    """
    o, phi, sigma, min_parallax, max_range, min_rays = _checked(
        origins, directions, sigma, min_parallax, max_range, min_rays
    )
    used = np.ones(len(phi), dtype=bool)
    spread = parallax(phi)
    if len(phi) < min_rays:
        return _refused(
            spread, used, LeftOutReason.FEW_RAYS, f"seen in fewer than {min_rays} frames"
        )
    if spread < max(min_parallax, PARALLEL):
        return _refused(spread, used, *_low_parallax(spread, min_parallax))
    xy, used, refusal = _in_front(o, phi, max_range, min_rays)
    if refusal is not None:
        return refusal
    spread = parallax(phi[used])
    if xy is None or spread < max(min_parallax, PARALLEL):
        return _refused(spread, used, *_low_parallax(spread, min_parallax))
    rel = xy - o[used]
    miss = wrap_angle(np.arctan2(rel[:, 1], rel[:, 0]) - phi[used])
    rms = float(np.sqrt(np.mean(miss**2)))
    tolerance = meet_tolerance(sigma)
    if rms > tolerance:
        return Triangulation(
            None,
            spread,
            rms,
            used,
            f"its rays do not meet: they miss their meeting point by {math.degrees(rms):.2f}° "
            f"(rms; tolerance {math.degrees(tolerance):.2f}°)",
            LeftOutReason.RAYS_MISS,
        )
    return Triangulation(xy, spread, rms, used)


def _checked(origins, directions, sigma, min_parallax, max_range, min_rays):
    """The rays as arrays ((N, 2) origins, (N,) directions) and the options, checked."""
    o = np.asarray(origins, dtype=float).reshape(-1, 2)
    phi = np.asarray(directions, dtype=float).ravel()
    if len(o) != len(phi):
        raise ValueError(
            f"The parameters `origins` and `directions` must hold as many rays, got "
            f"{len(o)} and {len(phi)}"
        )
    if not (np.all(np.isfinite(o)) and np.all(np.isfinite(phi))):
        raise ValueError("The parameters `origins` and `directions` must be finite")
    sigma = check_number(sigma, "sigma", low=0.0)
    min_parallax = check_number(min_parallax, "min_parallax", low=0.0)
    max_range = check_number(max_range, "max_range", low=0.0)
    min_rays = check_int(min_rays, "min_rays", low=2)
    return o, phi, sigma, min_parallax, max_range, min_rays


def _in_front(o: np.ndarray, phi: np.ndarray, max_range: float, min_rays: int):
    """The rays' meeting point once the rays that point away from it or reach it beyond
    ``max_range`` are refused (:data:`ROUNDS` rounds at most): (xy or None, the rays used,
    None), or (None, the rays used, the refusal) when too few rays are left."""
    u = np.column_stack([np.cos(phi), np.sin(phi)])
    n = np.column_stack([-u[:, 1], u[:, 0]])
    used = np.ones(len(phi), dtype=bool)
    xy = None
    for _ in range(ROUNDS):
        xy = _meet(o[used], n[used])
        if xy is None:
            break
        rel = xy - o
        depth = np.einsum("ij,ij->i", rel, u)
        bad = used & ((depth <= 0) | (np.hypot(rel[:, 0], rel[:, 1]) > max_range))
        if not bad.any():
            break
        used &= ~bad
        if used.sum() * 2 < len(phi) or used.sum() < min_rays:
            return (
                None,
                used,
                _refused(
                    parallax(phi[used]),
                    used,
                    LeftOutReason.RAYS_AWAY,
                    f"its rays do not meet: {int((~used).sum())} of {len(phi)} point away from "
                    f"their meeting point or reach it beyond {max_range:g} m",
                ),
            )
    return xy, used, None


def _meet(origins: np.ndarray, normals: np.ndarray) -> np.ndarray | None:
    """The point nearest in angle to lines through ``origins`` with ``normals``, or None."""
    weights = np.ones(len(origins))
    xy = None
    for _ in range(ROUNDS):
        a = normals * weights[:, None]
        lhs = a.T @ normals
        rhs = a.T @ np.einsum("ij,ij->i", normals, origins)
        if np.linalg.cond(lhs) > MAX_CONDITION:
            return None
        xy = np.linalg.solve(lhs, rhs)
        ranges2 = np.sum((xy - origins) ** 2, axis=1)
        weights = 1.0 / np.maximum(ranges2, MIN_RANGE**2)
    return xy


def _refused(spread: float, used: np.ndarray, code: LeftOutReason, reason: str) -> Triangulation:
    """The refusal of rays of parallax ``spread`` that were not met."""
    return Triangulation(None, spread, math.nan, used, reason, code)


def _low_parallax(spread: float, min_parallax: float) -> tuple[LeftOutReason, str]:
    return (
        LeftOutReason.LOW_PARALLAX,
        f"parallax {math.degrees(spread):.1f}° under {math.degrees(min_parallax):.1f}°",
    )
