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
mark's rays are said not to meet (the tolerance is the larger of this and 3 sigma): the poses
the rays are cast from are estimates too."""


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
    """

    xy: np.ndarray | None
    parallax: float
    rms: float
    used: np.ndarray
    reason: str = ""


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
    range to p (the rays' angular misses, to first order), by two reweighted linear solves.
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
        (the larger of 3 ``sigma`` and :data:`MEET_TOLERANCE`, root mean square).
    """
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
    used = np.ones(len(phi), dtype=bool)
    spread = parallax(phi)
    if len(phi) < min_rays:
        return Triangulation(None, spread, math.nan, used, _few_reason(min_rays))
    if spread < max(min_parallax, 1e-9):
        return Triangulation(None, spread, math.nan, used, _parallax_reason(spread, min_parallax))
    u = np.column_stack([np.cos(phi), np.sin(phi)])
    n = np.column_stack([-u[:, 1], u[:, 0]])
    xy = None
    for _ in range(3):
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
            return Triangulation(
                None,
                parallax(phi[used]),
                math.nan,
                used,
                f"its rays do not meet: {int((~used).sum())} of {len(phi)} point away from "
                f"their meeting point or reach it beyond {max_range:g} m",
            )
    spread = parallax(phi[used])
    if xy is None or spread < max(min_parallax, 1e-9):
        return Triangulation(None, spread, math.nan, used, _parallax_reason(spread, min_parallax))
    rel = xy - o[used]
    miss = wrap_angle(np.arctan2(rel[:, 1], rel[:, 0]) - phi[used])
    rms = float(np.sqrt(np.mean(miss**2)))
    tolerance = max(3 * sigma, MEET_TOLERANCE)
    if rms > tolerance:
        return Triangulation(
            None,
            spread,
            rms,
            used,
            f"its rays do not meet: they miss their meeting point by {math.degrees(rms):.2f}° "
            f"(rms; tolerance {math.degrees(tolerance):.2f}°)",
        )
    return Triangulation(xy, spread, rms, used)


def _meet(origins: np.ndarray, normals: np.ndarray) -> np.ndarray | None:
    """The point nearest in angle to lines through ``origins`` with ``normals``, or None."""
    weights = np.ones(len(origins))
    xy = None
    for _ in range(3):
        a = normals * weights[:, None]
        lhs = a.T @ normals
        rhs = a.T @ np.einsum("ij,ij->i", normals, origins)
        if np.linalg.cond(lhs) > 1e12:
            return None
        xy = np.linalg.solve(lhs, rhs)
        ranges2 = np.sum((xy - origins) ** 2, axis=1)
        weights = 1.0 / np.maximum(ranges2, 1e-6)
    return xy


def _few_reason(min_rays: int) -> str:
    return f"seen in fewer than {min_rays} frames"


def _parallax_reason(spread: float, min_parallax: float) -> str:
    return f"parallax {math.degrees(spread):.1f}° under {math.degrees(min_parallax):.1f}°"
