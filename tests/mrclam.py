"""The MRCLAM excerpt (``tests/data/mrclam``, see its README) as the tracker takes it: each
event's sightings as detections of one and the same mark, a camera that turns their bearings
into pixels and back, the landmarks as a map of identical marks, and odometry made from the
truth with a known error.

The same functions read a full set of the dataset (a folder with ``landmarks.csv``,
``poses.csv`` and ``sightings.csv``) and split it into stretches where the true pose jumps.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from vislandmark import Camera, Mark, MarkMap

EXCERPT = Path(__file__).parent / "data" / "mrclam"
"""The excerpt kept with the tests: set 2, events 11508-12194."""

TARGET = "gray-squares-a"
"""The target every landmark is given once its id is dropped (any built-in target serves)."""

EVENT_S = 0.1
"""Seconds between consecutive events of one robot (the dataset's README: about 0.1 s)."""

JUMP_M = 0.3
"""A step of the true position longer than this (metres) between consecutive events starts a
new stretch: events of fewer than three sightings were dropped there, or another run begins."""

JUMP_TURN = math.radians(45.0)
"""Likewise a turn of the true heading larger than this, radians."""

ODOMETRY_LONG = 0.03
"""The made odometry reads distances this fraction long."""

ODOMETRY_DRIFT = math.radians(3.0)
"""Its heading drifts by this much per metre driven, radians (counter-clockwise)."""

HALF_FOV = math.radians(40.0)
"""Half the horizontal field of view of :func:`camera`: the dataset's bearings reach 34°."""


class Odometry(NamedTuple):
    """Odometry poses in time: stamp (s), x, y (m), heading (rad), in the odometry's frame."""

    stamp: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray


@dataclass(frozen=True)
class Sighted:
    """One landmark seen, as a detection: its target and its pixel (u, v), and, for the
    tracker given ranges, the range from the landmark's apparent size with its noise."""

    target: str
    center: tuple[float, float]
    range_m: float | None = None
    range_sigma_m: float | None = None


@dataclass(frozen=True)
class Stretch:
    """Consecutive events of one robot.

    Attributes
    ----------
    events : ndarray of int, shape (N,)
    truth : ndarray, shape (N, 3)
        True poses: x, y (metres), heading (radians).
    bearings : list of ndarray
        Per event, the bearings of its sightings, radians, left positive.
    landmarks : list of ndarray of int
        Per event, the landmark of each sighting (to measure only: the tracker is not told).
    ranges : list of ndarray
        Per event, each sighting's range from the landmark's apparent size, metres.
    """

    events: np.ndarray
    truth: np.ndarray
    bearings: list
    landmarks: list
    ranges: list

    def __len__(self) -> int:
        return len(self.events)

    @property
    def stamps(self) -> np.ndarray:
        """Seconds from the first event, :data:`EVENT_S` an event."""
        return (self.events - self.events[0]) * EVENT_S


def _rows(path: Path) -> np.ndarray:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))[1:]
    return np.array([[float(c) for c in r] for r in rows], dtype=float)


def landmarks(directory=EXCERPT) -> np.ndarray:
    """The landmarks: rows of id, x, y (metres)."""
    return _rows(Path(directory) / "landmarks.csv")


def mark_map(directory=EXCERPT, target: str = TARGET) -> MarkMap:
    """Every landmark as a mark of one ``target``, named by its id: identical marks."""
    marks = [Mark(f"L{int(i)}", target, float(x), float(y)) for i, x, y in landmarks(directory)]
    return MarkMap(marks, name="mrclam")


def read(directory=EXCERPT) -> Stretch:
    """All events of ``directory`` in order, as one stretch (split it with :func:`stretches`)."""
    poses = _rows(Path(directory) / "poses.csv")
    seen = _rows(Path(directory) / "sightings.csv")
    events = poses[:, 0].astype(int)
    order = np.argsort(seen[:, 0], kind="stable")
    seen = seen[order]
    cuts = np.searchsorted(seen[:, 0], np.concatenate([events, [events[-1] + 1]]))
    parts = [seen[a:b] for a, b in zip(cuts[:-1], cuts[1:])]
    return Stretch(
        events,
        poses[:, 1:4],
        [p[:, 3] for p in parts],
        [p[:, 1].astype(int) for p in parts],
        [p[:, 2] for p in parts],
    )


def stretches(whole: Stretch) -> list[Stretch]:
    """``whole`` split where the true pose jumps (:data:`JUMP_M`, :data:`JUMP_TURN`) or the
    events are not consecutive, longest first."""
    t = whole.truth
    step = np.hypot(np.diff(t[:, 0]), np.diff(t[:, 1]))
    turn = np.abs((np.diff(t[:, 2]) + math.pi) % (2 * math.pi) - math.pi)
    jump = (step > JUMP_M) | (turn > JUMP_TURN) | (np.diff(whole.events) != 1)
    cuts = np.concatenate([[0], np.flatnonzero(jump) + 1, [len(t)]])
    out = [
        Stretch(
            whole.events[a:b],
            t[a:b],
            whole.bearings[a:b],
            whole.landmarks[a:b],
            whole.ranges[a:b],
        )
        for a, b in zip(cuts[:-1], cuts[1:])
    ]
    return sorted(out, key=lambda s: -len(s))


def odometry(
    stretch: Stretch, *, long: float = ODOMETRY_LONG, drift: float = ODOMETRY_DRIFT
) -> Odometry:
    """Odometry made from the truth: each step's distance along the mid heading read ``long``
    too long and its turn off by ``drift`` radians per metre, integrated from the first true
    pose."""
    t = stretch.truth
    dx, dy = np.diff(t[:, 0]), np.diff(t[:, 1])
    turn = (np.diff(t[:, 2]) + math.pi) % (2 * math.pi) - math.pi
    mid = t[:-1, 2] + 0.5 * turn
    d = dx * np.cos(mid) + dy * np.sin(mid)
    d_read = (1.0 + long) * d
    turn_read = turn + drift * np.abs(d)
    heading = np.concatenate([[t[0, 2]], t[0, 2] + np.cumsum(turn_read)])
    mid_read = heading[:-1] + 0.5 * turn_read
    x = np.concatenate([[t[0, 0]], t[0, 0] + np.cumsum(d_read * np.cos(mid_read))])
    y = np.concatenate([[t[0, 1]], t[0, 1] + np.cumsum(d_read * np.sin(mid_read))])
    return Odometry(stretch.stamps.astype(float), x, y, heading)


def camera() -> Camera:
    """A pinhole camera of :data:`HALF_FOV` without distortion, 640 x 480 pixels."""
    fx = 320.0 / math.tan(HALF_FOV)
    return Camera(640, 480, fx, fx, 319.5, 239.5, name="mrclam")


RANGE_SIGMA = 0.05
"""The noise given with each range, a fraction of it: the dataset's range errors are 2.5 % at
the median and 7.5 % at p90 (its README)."""


def detections(
    stretch: Stretch,
    i: int,
    cam: Camera | None = None,
    target: str = TARGET,
    *,
    ranges: bool = False,
):
    """Event ``i``'s sightings as detections of ``target``: the pixel of each bearing on the
    image's middle row (u = cx - fx tan(bearing)); with ``ranges``, each with its range and
    :data:`RANGE_SIGMA` of it."""
    cam = camera() if cam is None else cam
    b = stretch.bearings[i]
    u = cam.cx - cam.fx * np.tan(b)
    if not ranges:
        return [Sighted(target, (float(ui), float(cam.cy))) for ui in u]
    return [
        Sighted(target, (float(ui), float(cam.cy)), float(r), RANGE_SIGMA * float(r))
        for ui, r in zip(u, stretch.ranges[i])
    ]
