"""The pose from fewer marks than bearings alone need: two or more marks with their ranges
(:func:`range_fixes`), or one mark with its range and the heading known (:func:`heading_fix`).

The ranges are those of a mark's apparent size (:mod:`vislandmark.pose.apparent`); which mark
each detection is, among the map's marks of its target, is tried every way (at most
:data:`MAX_ASSIGNMENTS`), and every assignment whose fit passes the residual test and sees
each mark from in front is returned: one is a fix, several are as many poses that fit.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np

from .._validate import check_number
from .geometry import DEFAULT_SIGMA, DegenerateGeometry, InconsistentBearings, Pose
from .marks import Mark
from .solvers import resect

MAX_ASSIGNMENTS = 10_000
"""Most assignments of detections to marks :func:`range_fixes` tries."""


def range_fixes(
    bearings, candidates: Sequence[Sequence[tuple[Mark, float, float]]], *, sigma=DEFAULT_SIGMA
) -> list[tuple[Pose, tuple[Mark, ...]]]:
    """Every pose that two or more bearings with their ranges fit, one for each assignment of
    the detections to distinct marks.

    Parameters
    ----------
    bearings : array_like, shape (N,)
        Radians, vehicle frame.
    candidates : sequence of sequences of (Mark, float, float)
        For each detection, the marks it may be (its target's), each with the range the
        detection measures to it (metres: the mark's size may differ from its target's) and
        that range's noise as a fraction of it.
    sigma : float, keyword only
        Bearing noise, radians.

    Returns
    -------
    list of (Pose, tuple of Mark)
        Each fit that passes :func:`~vislandmark.pose.resect`'s residual test with no bearing
        dropped and faces every mark, with the marks of its assignment; best (lowest chi2)
        first.

    Raises
    ------
    ValueError
        Fewer than two detections, or more than :data:`MAX_ASSIGNMENTS` assignments.
    """
    b = np.asarray(bearings, dtype=float).reshape(-1)
    if len(b) < 2 or len(candidates) != len(b):
        raise ValueError("range_fixes takes two or more bearings, each with its candidates")
    count = math.prod(len(c) for c in candidates)
    if count > MAX_ASSIGNMENTS:
        raise ValueError(f"{count} assignments of detections to marks, more than {MAX_ASSIGNMENTS}")
    fits = []
    for chosen in itertools.product(*candidates):
        marks = tuple(m for m, _, _ in chosen)
        if len({m.id for m in marks}) < len(marks):
            continue
        ranges = [r for _, r, _ in chosen]
        fractions = [f for _, _, f in chosen]
        try:
            pose = resect(b, list(marks), sigma, ranges=ranges, range_sigma=fractions)
        except (DegenerateGeometry, InconsistentBearings):
            continue
        if not pose.rejected and all(m.faces(pose.x, pose.y) for m in marks):
            fits.append((pose, marks))
    return sorted(fits, key=lambda f: f[0].chi2)


def heading_fix(
    bearing: float,
    rng: float,
    range_sigma: float,
    mark: Mark,
    heading: float,
    heading_std: float,
    *,
    sigma: float = DEFAULT_SIGMA,
) -> Pose:
    """The pose from one mark's bearing and range with the heading known.

    The vehicle lies at range rho from the mark, against the direction psi = heading + beta:

        (x, y) = (x_m, y_m) - rho (cos psi, sin psi)

    and its covariance is J diag(sigma_rho^2, sigma^2, sigma_h^2) J^T (plus the mark's own
    position covariance), J the derivatives by (rho, beta, heading).

    Parameters
    ----------
    bearing : float
        Radians, vehicle frame.
    rng : float
        Horizontal range to the mark, metres, positive.
    range_sigma : float
        Its noise, metres, positive.
    mark : Mark
    heading, heading_std : float
        The known heading and its standard deviation, radians (std positive).
    sigma : float, keyword only
        Bearing noise, radians.

    Returns
    -------
    Pose
        ``dof`` 0: nothing checks it.
    """
    rng = check_number(rng, "range", low=1e-9)
    range_sigma = check_number(range_sigma, "range_sigma", low=1e-12)
    heading_std = check_number(heading_std, "heading_std", low=1e-12)
    psi = check_number(heading, "heading") + check_number(bearing, "bearing")
    c, s = math.cos(psi), math.sin(psi)
    jac = np.array([[-c, rng * s, rng * s], [-s, -rng * c, -rng * c], [0.0, 0.0, 1.0]])
    cov = jac @ np.diag([range_sigma**2, sigma**2, heading_std**2]) @ jac.T
    if mark.covariance is not None:
        cov[:2, :2] += mark.covariance
    return Pose(mark.x - rng * c, mark.y - rng * s, heading, cov)
