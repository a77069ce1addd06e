"""Where the drive starts on the map when no start pose is given: from the known marks.

The odometry gives the poses of a short stretch of the drive relative to its first frame; the
bearings to known marks seen along it fix where that stretch lies on the map. For each
heading of the stretch's first pose (every 2°) the position follows from a linear least-squares
solve (each ray must pass through its mark); the best few are refined by Gauss-Newton on all
three, and the stretch is taken only when exactly one pose fits the bearings within the
tolerance. Two known marks seen from a stretch that moves, or three at once, are enough.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..pose.geometry import DegenerateGeometry, wrap_angle
from ..tracking.motion import compose, relative

ALIGN_DISTANCE = 1.5
"""Longest stretch of driving whose odometry is trusted to place the start, metres."""

HEADING_STEP = math.radians(2.0)
"""Step of the headings tried for the stretch's first pose, radians."""

DISTINCT = math.radians(5.0)
"""Two fitting start poses whose headings differ by more than this are two answers, radians."""

DISTINCT_XY = 0.1
"""Two fitting start poses whose positions are farther apart than this are two answers,
metres."""

MAX_TRIES = 50
"""Most stretches tried before giving up."""

STRIDE = ALIGN_DISTANCE / 4
"""Metres driven between the starts of two stretches tried."""

REFINED = 8
"""The headings, best first, whose start poses are refined by Gauss-Newton."""

REFINE_STEPS = 10
"""Most Gauss-Newton steps of a refinement."""

DIFFERENCE_STEP = 1e-6
"""The step of the numerical derivatives of the refinement, metres or radians."""

CONVERGED = 1e-10
"""A refinement stops when no step moves the pose by more than this, metres or radians."""


@dataclass(frozen=True)
class Anchor:
    """A stretch of the drive placed on the map.

    Attributes
    ----------
    lo, hi : int
        Its first and last frame.
    poses : ndarray, shape (hi - lo + 1, 3)
        Its frames' poses on the map: metres, radians.
    rms : float
        Root-mean-square bearing residual of the known marks' sightings, radians.
    """

    lo: int
    hi: int
    poses: np.ndarray
    rms: float


def anchor(dead_reckoning, driven, frames, marks_xy, bearings, tolerance: float) -> Anchor:
    """The first stretch of the drive whose known-mark sightings fix its place on the map.

    Parameters
    ----------
    dead_reckoning : ndarray, shape (N, 3)
        Every frame's pose from the odometry alone, in its own frame.
    driven : ndarray, shape (N,)
        Metres driven (either way) from the first frame to each.
    frames : ndarray of int, shape (S,)
        The frame of each sighting of a known mark.
    marks_xy : ndarray, shape (S, 2)
        Where each sighting's mark stands, metres.
    bearings : ndarray, shape (S,)
        Radians.
    tolerance : float
        Largest root-mean-square bearing residual of a fit, radians.

    Returns
    -------
    Anchor

    Raises
    ------
    DegenerateGeometry
        No stretch of at most :data:`ALIGN_DISTANCE` metres sees two known marks in a way that
        fixes one pose.
    """
    order = np.argsort(frames, kind="stable")
    frames, marks_xy, bearings = frames[order], marks_xy[order], bearings[order]
    tried, why = 0, "no known mark was seen"
    next_start = -math.inf
    for f0 in np.unique(frames):
        if driven[f0] < next_start:
            continue
        end = np.searchsorted(driven, driven[f0] + ALIGN_DISTANCE, side="right") - 1
        sel = (frames >= f0) & (frames <= end)
        if len(np.unique(marks_xy[sel], axis=0)) < 2 or sel.sum() < 3:
            why = "no stretch of the drive sees two known marks"
            continue
        tried += 1
        next_start = driven[f0] + STRIDE
        local = relative(dead_reckoning[f0], dead_reckoning[frames[sel]])
        fits = _fits(local, marks_xy[sel], bearings[sel], tolerance)
        if len(fits) == 1:
            start, rms = fits[0]
            poses = compose(start, relative(dead_reckoning[f0], dead_reckoning[f0 : end + 1]))
            return Anchor(int(f0), int(end), poses, rms)
        why = (
            "the known marks' bearings fit no start pose"
            if not fits
            else f"the known marks' bearings fit {len(fits)} start poses equally"
        )
        if tried >= MAX_TRIES:
            break
    raise DegenerateGeometry(
        f"the drive's place on the map is not fixed without a prior: {why} within "
        f"{ALIGN_DISTANCE:g} m of driving; give a prior pose or more known marks"
    )


def _fits(local, marks_xy, bearings, tolerance) -> list[tuple[np.ndarray, float]]:
    """The distinct start poses whose predicted bearings fit within ``tolerance`` (rms)."""
    thetas = np.arange(0.0, 2 * math.pi, HEADING_STEP)
    rms = np.array(
        [_rms(_position(t, local, marks_xy, bearings), local, marks_xy, bearings) for t in thetas]
    )
    fits: list[tuple[np.ndarray, float]] = []
    for k in np.argsort(rms)[:REFINED]:
        start = _refine(_position(thetas[k], local, marks_xy, bearings), local, marks_xy, bearings)
        err = _rms(start, local, marks_xy, bearings)
        if err > tolerance:
            continue
        if all(
            abs(wrap_angle(start[2] - s[2])) > DISTINCT
            or np.hypot(*(start[:2] - s[:2])) > DISTINCT_XY
            for s, _ in fits
        ):
            fits.append((start, err))
    return fits


def _position(theta, local, marks_xy, bearings) -> np.ndarray:
    """The start pose of heading ``theta`` whose rays pass nearest their marks."""
    c, s = math.cos(theta), math.sin(theta)
    offset = np.column_stack([c * local[:, 0] - s * local[:, 1], s * local[:, 0] + c * local[:, 1]])
    phi = theta + local[:, 2] + bearings
    n = np.column_stack([-np.sin(phi), np.cos(phi)])
    rhs = np.einsum("ij,ij->i", n, marks_xy - offset)
    xy, *_ = np.linalg.lstsq(n, rhs, rcond=None)
    return np.array([xy[0], xy[1], theta])


def _residuals(start, local, marks_xy, bearings) -> np.ndarray:
    poses = compose(start, local)
    rel = marks_xy - poses[:, :2]
    return wrap_angle(np.arctan2(rel[:, 1], rel[:, 0]) - poses[:, 2] - bearings)


def _rms(start, local, marks_xy, bearings) -> float:
    return float(np.sqrt(np.mean(_residuals(start, local, marks_xy, bearings) ** 2)))


def _refine(start, local, marks_xy, bearings) -> np.ndarray:
    """Gauss-Newton on the start pose (numerical derivatives), a few steps."""
    x = np.array(start, dtype=float)
    for _ in range(REFINE_STEPS):
        r = _residuals(x, local, marks_xy, bearings)
        jac = np.empty((len(r), 3))
        for k in range(3):
            dx = np.zeros(3)
            dx[k] = DIFFERENCE_STEP
            jac[:, k] = (_residuals(x + dx, local, marks_xy, bearings) - r) / DIFFERENCE_STEP
        step, *_ = np.linalg.lstsq(jac, -r, rcond=None)
        x += step
        if np.max(np.abs(step)) < CONVERGED:
            break
    x[2] = wrap_angle(x[2])
    return x
