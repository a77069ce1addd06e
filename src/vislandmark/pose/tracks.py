"""Marks followed from frame to frame, before and besides any map: the same object keeps its id.

Between two frames a mark's bearing moves by the vehicle's turn and by a parallax of a fraction
of a degree; :class:`Tracks` predicts each followed mark's bearing from the odometry's increment
and pairs it with the nearest detection of its target, one to one. A followed mark keeps the
rays it was seen along from the vehicle's successive poses (dead-reckoned by the odometry in
its own frame), which is what the survey places a new mark from.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from ..tracking.motion import step as motion_step
from .geometry import wrap_angle

WINDOW = 40
"""Sightings kept per followed mark."""

FOLLOW_GATE = math.radians(2.0)
"""Bearing difference (beside 3 sigma and the turn's uncertainty) within which a detection
continues a followed mark, radians: it holds one frame's parallax (3 cm of travel seen from
1 m is 1.7°)."""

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
