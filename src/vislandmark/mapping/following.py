"""Detections followed from frame to frame, before and besides any map: one object, one id.

Between two frames a mark's bearing moves by the vehicle's turn and by a parallax of a fraction
of a degree; :class:`Follower` predicts each followed mark's bearing from the odometry's
increment and pairs it with the nearest detection of its target, one to one.
:func:`follow` runs it over a drive and makes detections that are one object (two targets
firing on one card) one followed mark, of one target.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from ..pose.geometry import wrap_angle
from ..tracking.sightings import Sightings

FOLLOW_GATE = math.radians(2.0)
"""Bearing difference (beside :data:`GATE_SIGMAS` sigma and the turn's uncertainty) within
which a detection continues a followed mark, radians: it holds one frame's parallax (3 cm of
travel seen from 1 m is 1.7°)."""

GATE_SIGMAS = 3.0
"""The bearing noise's share of the gate, in sigmas."""

TURN_UNKNOWN = math.radians(5.0)
"""What the gate widens by when the turn since the last frame is not measured (no odometry),
radians."""

MAX_GAP = 5
"""A followed mark last seen this many frames ago is still followed, one seen longer ago is
dropped: it may be missed in up to ``MAX_GAP - 1`` frames in a row."""


@dataclass
class FollowedMark:
    """One mark followed across frames.

    Attributes
    ----------
    id : int
        Unique among the follower's marks.
    target : str
    bearing : float
        Its last bearing, radians.
    last_frame : int
        The frame it was last seen in (the follower's count).
    """

    id: int
    target: str
    bearing: float = 0.0
    last_frame: int = 0


class Follower:
    """Detections followed from frame to frame by their bearings.

    Parameters
    ----------
    sigma : float
        Bearing noise, radians.
    """

    def __init__(self, sigma: float) -> None:
        self.sigma = sigma
        self.frame = 0
        self.live: list[FollowedMark] = []
        self._next = 0

    def step(self, sightings: Sightings, increment) -> list[int]:
        """Follow one frame's detections; the id of each detection's followed mark.

        Parameters
        ----------
        sightings : Sightings
        increment : (float, float) or None
            The odometry's (d metres, dturn radians) since the last frame; None without
            odometry (the gate is then :data:`TURN_UNKNOWN` wider).
        """
        self.frame += 1
        dturn, loose = (0.0, TURN_UNKNOWN) if increment is None else (increment[1], 0.0)
        self.live = [t for t in self.live if self.frame - t.last_frame <= MAX_GAP]
        n = len(sightings)
        gate = FOLLOW_GATE + GATE_SIGMAS * self.sigma + loose
        pairs = []
        for k, t in enumerate(self.live):
            predicted = t.bearing - dturn
            for i in range(n):
                if sightings.targets[i] != t.target:
                    continue
                diff = abs(float(wrap_angle(sightings.bearing[i] - predicted)))
                if diff <= gate:
                    pairs.append((diff, i, k))
        pairs.sort()
        out = [-1] * n
        used: set[int] = set()
        taken: set[int] = set()
        for _, i, k in pairs:
            if i in used or k in taken:
                continue
            used.add(i)
            taken.add(k)
            out[i] = self.live[k].id
            self._add(self.live[k], sightings, i)
        for i in range(n):
            if out[i] < 0:
                t = FollowedMark(self._next, sightings.targets[i])
                self._next += 1
                self._add(t, sightings, i)
                self.live.append(t)
                out[i] = t.id
        return out

    def _add(self, t: FollowedMark, sightings: Sightings, i: int) -> None:
        """The followed mark seen again: its bearing now, this frame."""
        t.bearing = float(sightings.bearing[i])
        t.last_frame = self.frame


class FollowedFrame(NamedTuple):
    """One frame of a followed drive.

    Attributes
    ----------
    kept : list of (int, int)
        (detection index, followed id) of each detection kept, by detection index: one per
        followed mark.
    sightings : Sightings
        The frame's measurements.
    """

    kept: list[tuple[int, int]]
    sightings: Sightings


class _Objects:
    """Followed ids joined into objects (union-find): each object is named by one of its ids."""

    def __init__(self) -> None:
        self.parent: dict[int, int] = {}

    def root(self, t: int) -> int:
        """The id that names the object ``t`` is part of."""
        while self.parent.setdefault(t, t) != t:
            t = self.parent[t]
        return t

    def join(self, a: int, b: int) -> None:
        """``b``'s object becomes part of ``a``'s."""
        self.parent[self.root(b)] = self.root(a)


def follow(seen, steps, sigma: float, recognized, preferred) -> list[FollowedFrame]:
    """Every detection of a recognised target followed from frame to frame, one per object.

    Detections that are one object (two targets firing on one card) join their followed
    marks into one object, which keeps one target: one of ``preferred`` (the known map's)
    when it has one, else the one it was seen as most often; its other detections are left
    out.

    Parameters
    ----------
    seen : sequence of (Camera, sequence of Detection)
        Per frame, the camera fitted to it and its detections.
    steps : ndarray, shape (N - 1, 2)
        The odometry's (d metres, dturn radians) between frames.
    sigma : float
        Bearing noise, radians.
    recognized : collection of str
        The targets followed; detections of others are left out.
    preferred : collection of str
        The targets an object keeps before any other.

    Returns
    -------
    list of FollowedFrame
        One per frame; each kept detection's followed id is its object's.
    """
    follower = Follower(sigma)
    objects = _Objects()
    frames = []
    for k, (cam, detections) in enumerate(seen):
        obs = Sightings.from_detections(detections, cam)
        ids = follower.step(obs, (0.0, 0.0) if k == 0 else tuple(steps[k - 1]))
        mine = [i for i in range(len(obs)) if obs.targets[i] in recognized]
        for a in mine:
            for b in mine:
                if a < b and obs.conflicts[a, b]:
                    objects.join(ids[a], ids[b])
        frames.append((mine, ids, obs))
    target = _targets(frames, objects, preferred)
    out = []
    for mine, ids, obs in frames:
        kept: dict[int, int] = {}
        for i in mine:
            g = objects.root(ids[i])
            if obs.targets[i] == target[g] and g not in kept:
                kept[g] = i
        out.append(FollowedFrame(sorted((i, g) for g, i in kept.items()), obs))
    return out


def _targets(frames, objects: _Objects, preferred) -> dict[int, str]:
    """Per object, the target it keeps: a preferred one first, then the most often seen."""
    counts: dict[int, dict[str, int]] = {}
    for mine, ids, obs in frames:
        for i in mine:
            c = counts.setdefault(objects.root(ids[i]), {})
            c[obs.targets[i]] = c.get(obs.targets[i], 0) + 1
    return {g: max(c, key=lambda t: (t in preferred, c[t])) for g, c in counts.items()}
