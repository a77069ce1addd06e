"""Detections followed from frame to frame, before and besides any map: one object, one id.

Between two frames a mark's bearing moves by the vehicle's turn and by its parallax, which
depends on how far the mark is. :class:`Follower` dead-reckons the vehicle by the odometry,
keeps each followed mark's rays, and predicts where each mark will be seen in the next frame
from them (:mod:`~vislandmark.mapping.rays`): from the point they meet at once they spread
enough, else from the points along the last ray. A detection of the mark's target continues
the followed mark whose prediction it fits best, within a chi-square gate on the bearing (and
the elevation, when measured), one to one; so a mark is followed at 5 frames/s as at 25,
however far it moves in the image between two frames. :func:`follow` runs it over a drive
and makes detections that are one object (two targets firing on one card) one followed mark,
of one target.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .._stats import chi2_quantile
from ..pose.geometry import wrap_angle
from ..tracking.motion import step as motion_step
from ..tracking.sightings import Sightings
from .rays import RAY_SAMPLES, meet_point, predict_point, predict_ray

GATE = chi2_quantile(0.999, 2)
"""The gate on a pairing's cost: its bearing's and elevation's squared misses in sigmas, plus
the prior cost of the range it implies when the mark is not yet met (chi-square, 2 dof)."""

SLACK = math.radians(0.5)
"""Added, in quadrature, to every predicted bearing's std, radians: the odometry's turn error
between frames and a detection's centre moving on the card."""

TURN_UNKNOWN = math.radians(5.0)
"""What the bearing's std widens by when the turn since the last frame is not measured (no
odometry), radians."""

MAX_GAP = 5
"""A followed mark last seen this many frames ago is still followed, one seen longer ago is
dropped: it may be missed in up to ``MAX_GAP - 1`` frames in a row."""

RAYS_KEPT = 40
"""The most recent rays a followed mark keeps to predict from."""

PREFERRED_SHARE = 0.5
"""An object keeps a preferred target (the known map's) when seen as it in at least this
share of the frames of its most seen target: a rare misreading as a known target does not make
an object of another target a candidate for a known mark."""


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
    origins : list of ndarray
        Where each of its rays was cast from: the follower's dead-reckoned positions, metres.
    directions : list of float
        Each ray's direction, heading + bearing, radians.
    elevations : list of float
        Each ray's elevation, radians; NaN when not measured.
    """

    id: int
    target: str
    bearing: float = 0.0
    last_frame: int = 0
    origins: list = field(default_factory=list)
    directions: list = field(default_factory=list)
    elevations: list = field(default_factory=list)


class Follower:
    """Detections followed from frame to frame by their predicted bearings and elevations.

    Parameters
    ----------
    sigma : float
        Bearing (and elevation) noise, radians.
    """

    def __init__(self, sigma: float) -> None:
        self.sigma = sigma
        self.frame = 0
        self.pose = np.zeros(3)
        self.live: list[FollowedMark] = []
        self._next = 0

    def step(self, sightings: Sightings, increment) -> list[int]:
        """Follow one frame's detections; the id of each detection's followed mark.

        Parameters
        ----------
        sightings : Sightings
        increment : (float, float) or None
            The odometry's (d metres, dturn radians) since the last frame; None without
            odometry (the bearing's std is then :data:`TURN_UNKNOWN` wider).
        """
        self.frame += 1
        loose = TURN_UNKNOWN if increment is None else 0.0
        if increment is not None:
            self.pose = motion_step(self.pose, float(increment[0]), float(increment[1]))
        self.live = [t for t in self.live if self.frame - t.last_frame <= MAX_GAP]
        n = len(sightings)
        cost = self._costs(sightings, loose)
        out = [-1] * n
        used: set[int] = set()
        taken: set[int] = set()
        order = np.argsort(cost, axis=None)
        for flat in order[: int(np.count_nonzero(cost <= GATE))]:
            k, i = divmod(int(flat), n)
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

    def _costs(self, sightings: Sightings, loose: float) -> np.ndarray:
        """(live marks, detections): each pairing's cost against the mark's predictions, the
        least over the points of its ray; inf for another target."""
        k, n = len(self.live), len(sightings)
        if k == 0 or n == 0:
            return np.full((k, n), np.inf)
        bearing = np.empty((k, RAY_SAMPLES))
        bearing_std = np.empty((k, RAY_SAMPLES))
        elevation = np.empty((k, RAY_SAMPLES))
        elevation_std = np.full((k, RAY_SAMPLES), math.sqrt(2.0) * self.sigma)
        prior = np.zeros((k, RAY_SAMPLES))
        for row, t in enumerate(self.live):
            origins, directions = np.array(t.origins), np.array(t.directions)
            met = meet_point(origins, directions, self.sigma)
            if met is not None:
                b, sb, e, se = predict_point(
                    *met, origins[-1], t.elevations[-1], self.pose, self.sigma
                )
                bearing[row], bearing_std[row], elevation[row] = b, sb, e
                elevation_std[row] = se
            else:
                bearing[row], elevation[row], prior[row] = predict_ray(
                    origins[-1], directions[-1], t.elevations[-1], self.pose
                )
                bearing_std[row] = math.sqrt(2.0) * self.sigma
        bearing_std = np.sqrt(bearing_std**2 + SLACK**2 + loose**2)
        miss_b = wrap_angle(sightings.bearing[None, None, :] - bearing[:, :, None])
        miss_e = sightings.elevation[None, None, :] - elevation[:, :, None]
        miss_e = np.where(np.isfinite(miss_e), miss_e / elevation_std[:, :, None], 0.0)
        total = (miss_b / bearing_std[:, :, None]) ** 2 + miss_e**2 + prior[:, :, None]
        cost = total.min(axis=1)
        targets = np.array(sightings.targets, dtype=object)
        mine = np.array([t.target for t in self.live], dtype=object)
        return np.where(mine[:, None] == targets[None, :], cost, np.inf)

    def _add(self, t: FollowedMark, sightings: Sightings, i: int) -> None:
        """The followed mark seen again: its bearing now, this frame, its ray."""
        t.bearing = float(sightings.bearing[i])
        t.last_frame = self.frame
        t.origins.append(self.pose[:2].copy())
        t.directions.append(float(self.pose[2] + t.bearing))
        t.elevations.append(float(sightings.elevation[i]))
        if len(t.directions) > RAYS_KEPT:
            del t.origins[0], t.directions[0], t.elevations[0]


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


def follow(seen, steps, sigma: float, recognized, preferred, *, sizes=None) -> list[FollowedFrame]:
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
    sizes : mapping, keyword only
        Target name -> (width, height), metres: the detections' ranges from their apparent
        size (:meth:`~vislandmark.tracking.Sightings.from_detections`).

    Returns
    -------
    list of FollowedFrame
        One per frame; each kept detection's followed id is its object's.
    """
    follower = Follower(sigma)
    objects = _Objects()
    frames = []
    for k, (cam, detections) in enumerate(seen):
        obs = Sightings.from_detections(detections, cam, sizes=sizes)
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
    """Per object, the target it keeps: a preferred one seen in at least
    :data:`PREFERRED_SHARE` of the most seen one's frames first, then the most often seen."""
    counts: dict[int, dict[str, int]] = {}
    for mine, ids, obs in frames:
        for i in mine:
            c = counts.setdefault(objects.root(ids[i]), {})
            c[obs.targets[i]] = c.get(obs.targets[i], 0) + 1
    out = {}
    for g, c in counts.items():
        most = max(c.values())
        out[g] = max(c, key=lambda t: (t in preferred and c[t] >= PREFERRED_SHARE * most, c[t]))
    return out
