"""Marks followed from frame to frame, before and besides any map: the same object keeps its id.

Between two frames a mark's bearing moves by the vehicle's turn and by a parallax of a fraction
of a degree; :class:`Tracks` predicts each followed mark's bearing from the odometry's increment
and pairs it with the nearest detection of its target, one to one. A followed mark's rays from
the vehicle's successive poses (dead-reckoned by the odometry in its own frame) intersect at
the mark: once their parallax is wide enough, its position relative to the vehicle is known
without the map, which is what lets two marks and the odometry start the tracker, and the
survey place a mark.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from .geometry import wrap_angle
from .motion import step as motion_step

WINDOW = 40
"""Sightings kept per followed mark."""

MIN_PARALLAX = math.radians(4.0)
"""Smallest angle between a followed mark's rays for its range to be used, radians."""

FOLLOW_GATE = math.radians(2.0)
"""Bearing difference (beside 3 sigma and the turn's uncertainty) within which a detection
continues a followed mark, radians: it holds one frame's parallax (3 cm of travel seen from
1 m is 1.7°)."""

ODOMETRY_ERROR = 0.05
"""Relative error of the odometry over a followed mark's window (a fraction of the distance
driven): the baseline's error, which scales the triangulated position's by range/baseline."""

MAX_GAP = 5
"""Frames a followed mark may go unseen before it is dropped."""


@dataclass
class Track:
    """One mark followed across frames.

    Attributes
    ----------
    id : int
        Unique among the tracker's followed marks.
    target : str
    bearings : deque of float
        Its bearings, radians, oldest first.
    poses : deque of ndarray
        The dead-reckoned pose (odometry frame) at each bearing.
    last_frame : int
        The frame it was last seen in.
    """

    id: int
    target: str
    bearings: deque = field(default_factory=lambda: deque(maxlen=WINDOW))
    elevations: deque = field(default_factory=lambda: deque(maxlen=WINDOW))
    poses: deque = field(default_factory=lambda: deque(maxlen=WINDOW))
    last_frame: int = 0

    def rays(self) -> tuple[np.ndarray, np.ndarray]:
        """(origins (K, 2), world angles (K,)) of its rays in the odometry's frame."""
        p = np.array(self.poses)
        return p[:, :2], p[:, 2] + np.array(self.bearings)


class Tracks:
    """Detections followed from frame to frame by their bearings.

    Parameters
    ----------
    model : AssociationModel
        Its ``sigma`` (bearing noise) and ``max_range``.
    """

    def __init__(self, model) -> None:
        self.model = model
        self.local = np.zeros(3)
        self.frame = 0
        self.live: list[Track] = []
        self.current: list[int] = []
        self._next = 0
        self._odometry = True

    def step(self, sightings, increment) -> list[int]:
        """Follow one frame's detections; the id of each detection's followed mark.

        Parameters
        ----------
        sightings : Sightings
        increment : (float, float) or None
            The odometry's (d metres, dturn radians) since the last frame; None without
            odometry (the followed marks then give no range).
        """
        self.frame += 1
        if increment is None:
            self._odometry = False
            dturn = 0.0
            loose = math.radians(5.0)
        else:
            d, dturn = increment
            self.local = motion_step(self.local, d, dturn)
            loose = 0.0
        self.live = [t for t in self.live if self.frame - t.last_frame <= MAX_GAP]
        n = len(sightings)
        out = [-1] * n
        taken: set[int] = set()
        pairs = []
        for k, t in enumerate(self.live):
            predicted = self._predict(t, dturn)
            for i in range(n):
                if sightings.targets[i] != t.target:
                    continue
                diff = abs(float(wrap_angle(sightings.bearing[i] - predicted)))
                if diff <= FOLLOW_GATE + 3 * self.model.sigma + loose:
                    pairs.append((diff, i, k))
        pairs.sort()
        used: set[int] = set()
        for _, i, k in pairs:
            if i in used or k in taken:
                continue
            used.add(i)
            taken.add(k)
            out[i] = self.live[k].id
            self._add(self.live[k], sightings, i)
        for i in range(n):
            if out[i] < 0:
                t = Track(self._next, sightings.targets[i])
                self._next += 1
                self._add(t, sightings, i)
                self.live.append(t)
                out[i] = t.id
        self.current = out
        return out

    def _add(self, t: Track, sightings, i: int) -> None:
        t.bearings.append(float(sightings.bearing[i]))
        t.elevations.append(float(sightings.elevation[i]))
        t.poses.append(self.local.copy())
        t.last_frame = self.frame

    @staticmethod
    def _predict(t: Track, dturn: float) -> float:
        """The followed mark's bearing now: its last, turned with the vehicle (the parallax of
        one frame's travel is within :data:`FOLLOW_GATE`)."""
        return t.bearings[-1] - dturn

    def relative(self, sightings) -> dict:
        """Detection index -> (position (2,) in the vehicle frame, metres; covariance (2, 2))
        of this frame's detections whose followed mark has rays of parallax at least
        :data:`MIN_PARALLAX`."""
        if not self._odometry:
            return {}
        by_id = {t.id: t for t in self.live}
        out = {}
        for i, tid in enumerate(self.current):
            t = by_id.get(tid)
            if t is None or len(t.bearings) < 2:
                continue
            fix = _triangulate(*t.rays(), self.model.sigma)
            if fix is None:
                continue
            m, cov, parallax = fix
            if parallax < MIN_PARALLAX:
                continue
            c, s = math.cos(self.local[2]), math.sin(self.local[2])
            rot = np.array([[c, s], [-s, c]])
            rel = rot @ (m - self.local[:2])
            rng = math.hypot(*rel)
            if not 0 < rng <= self.model.max_range:
                continue
            origins = np.array(t.poses)[:, :2]
            travelled = float(np.sum(np.hypot(*np.diff(origins, axis=0).T)))
            odometry = (ODOMETRY_ERROR * travelled) ** 2 * (1 + (rng / max(travelled, 1e-3)) ** 2)
            out[i] = (rel, rot @ cov @ rot.T + odometry * np.eye(2))
        return out


def _triangulate(origins: np.ndarray, angles: np.ndarray, sigma: float):
    """The point nearest a bundle of rays: (point (2,), covariance (2, 2), parallax radians),
    or None when the rays are parallel or the point lies behind one of them.

    Weighted least squares on the rays' normals, each weighted by its range (the bearing
    noise ``sigma`` across a ray at range rho is rho sigma metres), relinearised once.
    """
    if len(angles) < 2:
        return None
    spread = wrap_angle(angles - angles[0])
    parallax = float(spread.max() - spread.min())
    if parallax < 1e-4:
        return None
    normals = np.column_stack([-np.sin(angles), np.cos(angles)])
    w = np.ones(len(angles))
    point = None
    for _ in range(2):
        a = np.einsum("k,ki,kj->ij", w, normals, normals)
        rhs = np.einsum("k,ki,k->i", w, normals, np.einsum("ki,ki->k", normals, origins))
        if abs(np.linalg.det(a)) < 1e-12:
            return None
        point = np.linalg.solve(a, rhs)
        rho = np.hypot(*(point - origins).T)
        w = 1.0 / np.maximum(rho * sigma, 1e-6) ** 2
    along = np.einsum(
        "ki,ki->k", point - origins, np.column_stack([np.cos(angles), np.sin(angles)])
    )
    if np.any(along <= 0):
        return None
    a = np.einsum("k,ki,kj->ij", w, normals, normals)
    return point, np.linalg.inv(a), parallax
