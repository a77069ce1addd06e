"""Which physical mark each followed mark is, by where its rays meet.

A followed mark ends where the follower loses it (out of view, or unseen for a few frames): one
physical mark seen again after a gap, or on the way back, is two followed marks or more.
From the drive's poses, each followed mark's rays are cast on the floor: one whose rays meet
near a known mark of its target is that mark; followed marks of one target whose rays meet at
one place and that are never seen in one frame together are one new mark (a loop closed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..pose import MarkMap
from .following import FollowedFrame
from .keys import KnownKey, MarkKey, NewKey
from .triangulation import MIN_PARALLAX, triangulate

MERGE_DISTANCE = 0.25
"""Followed marks of one target whose rays meet within this (metres) are one mark, when they
were never seen in one frame together."""

GROUP_PARALLAX = math.radians(1.0)
"""Least parallax of the rays of followed marks grouped as one mark, radians: a mark passed
several times, each pass too short for a placement's parallax, is one mark when the passes'
rays meet together (the placement then asks its own parallax of all of them)."""


@dataclass
class _Rays:
    """The rays of every followed mark, the frames it was seen in, its target and, when its
    rays meet, the point they meet at."""

    rays: dict[int, list]
    frames_of: dict[int, set]
    target_of: dict[int, str]
    points: dict[int, np.ndarray]


def group_followed(
    followed: list[FollowedFrame],
    poses: np.ndarray,
    known: MarkMap,
    sigma: float,
    fixed: dict[int, KnownKey],
) -> dict[int, MarkKey]:
    """The mark of every followed mark.

    Its known mark in ``fixed``, or the one known mark of its target near where its rays meet
    (within :data:`MERGE_DISTANCE`, and not seen in one frame with it under another followed
    id); else a new mark, one for followed marks of one target never seen in one frame
    together whose rays, all together, meet at one point (the closest such group; where both
    have a point of their own, within :data:`MERGE_DISTANCE`; the rays of all of them meet with
    :data:`GROUP_PARALLAX` or more, so that passes each too short to place a mark make one; a
    followed mark without a point of its own joins a group only when its rays meet no other).

    Parameters
    ----------
    followed : list of FollowedFrame
    poses : ndarray, shape (N, 3)
        Each frame's pose: x, y (metres), heading (radians).
    known : MarkMap
    sigma : float
        Bearing noise, radians.
    fixed : dict of int to KnownKey
        Followed ids already known to be known marks.

    Returns
    -------
    dict of int to MarkKey
        Per followed id.
    """
    rays = _cast(followed, poses, sigma)
    keys: dict[int, MarkKey] = {tid: fixed[tid] for tid in rays.rays if tid in fixed}
    _near_known(rays, known, keys)
    for group in _loops(rays, keys, sigma):
        for tid in group:
            keys[tid] = NewKey(group[0])
    return keys


def _cast(followed: list[FollowedFrame], poses: np.ndarray, sigma: float) -> _Rays:
    """Every followed mark's rays from ``poses``, and where they meet."""
    rays: dict[int, list] = {}
    frames_of: dict[int, set] = {}
    target_of: dict[int, str] = {}
    for k, (kept, obs) in enumerate(followed):
        for i, tid in kept:
            rays.setdefault(tid, []).append((poses[k, :2], poses[k, 2] + obs.bearing[i]))
            frames_of.setdefault(tid, set()).add(k)
            target_of[tid] = obs.targets[i]
    points = {}
    for tid, r in rays.items():
        fix = _meet(r, sigma)
        if fix.xy is not None:
            points[tid] = fix.xy
    return _Rays(rays, frames_of, target_of, points)


def _meet(rays: list, sigma: float, min_parallax: float = MIN_PARALLAX):
    """The triangulation of rays given as (origin, direction) pairs."""
    return triangulate(
        np.array([o for o, _ in rays]),
        np.array([a for _, a in rays]),
        sigma=sigma,
        min_parallax=min_parallax,
    )


def _near_known(rays: _Rays, known: MarkMap, keys: dict[int, MarkKey]) -> None:
    """Key, in place, each followed mark whose rays meet near exactly one known mark of its
    target that no followed mark already keyed to it was seen with in one frame."""
    seen_as: dict[str, set] = {}
    for tid, key in keys.items():
        seen_as.setdefault(key.id, set()).update(rays.frames_of[tid])
    for tid, xy in rays.points.items():
        if tid in keys:
            continue
        near = [
            m
            for m in known.marks
            if m.target == rays.target_of[tid]
            and math.hypot(m.x - xy[0], m.y - xy[1]) < MERGE_DISTANCE
        ]
        if len(near) == 1 and not seen_as.get(near[0].id, set()) & rays.frames_of[tid]:
            keys[tid] = KnownKey(near[0].id)
            seen_as.setdefault(near[0].id, set()).update(rays.frames_of[tid])


def _loops(rays: _Rays, keys: dict[int, MarkKey], sigma: float) -> list[list[int]]:
    """The followed marks not keyed, in groups that are one mark, in order of first sight."""
    groups: list[list[int]] = []
    frames_of, points = rays.frames_of, rays.points
    for tid in sorted(rays.rays, key=lambda t: min(frames_of[t])):
        if tid in keys:
            continue
        best, best_rms, fitting = None, math.inf, 0
        same = [g for g in groups if rays.target_of[g[0]] == rays.target_of[tid]]
        for g in same:
            if any(frames_of[t] & frames_of[tid] for t in g):
                continue
            if tid in points:
                apart = [np.hypot(*(points[t] - points[tid])) for t in g if t in points]
                if apart and min(apart) > MERGE_DISTANCE:
                    continue
            fix = _meet([r for t in (*g, tid) for r in rays.rays[t]], sigma, GROUP_PARALLAX)
            if fix.xy is not None:
                fitting += 1
                if fix.rms < best_rms:
                    best, best_rms = g, fix.rms
        if best is None or (tid not in points and fitting > 1):
            groups.append([tid])
        else:
            best.append(tid)
    return groups
