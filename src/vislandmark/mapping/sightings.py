"""The survey's input: what a drive saw, one sighting per detection used.

A :class:`Sighting` says that in frame ``frame`` the detection of target ``target`` was the
physical mark ``mark`` (a known map id, or the key of a new mark followed across frames), at
``bearing`` radians (vehicle frame, left positive, :meth:`~vislandmark.pose.Camera.bearings`)
and, when the camera's ``mount_height`` is known, at ``elevation`` radians above the floor's
plane (:meth:`~vislandmark.pose.Camera.elevations`); and, when the detection measures it (a
target of known size), at ``range_m`` metres from the camera on the floor, with std
``range_sigma_m``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validate import check_int, check_number
from ..pose import MarkMap

KNOWN_MARK_STD = 1e-4
"""The std, metres, of a known mark's position when its map gives none: such a mark is taken
as exact, held in place by a prior this tight (the graph's variables need a prior, not a
constraint), and the drive's map is joined to it by the placed marks' covariance alone."""


@dataclass(frozen=True)
class Sighting:
    """One detection of one physical mark in one frame.

    Parameters
    ----------
    frame : int
        Index of the frame, from 0, into the survey's stamps.
    mark : str
        The physical mark: an id of the known map, or the key the front-end gave a new mark it
        followed across frames (the id it is written under).
    target : str
        The target that recognised it.
    bearing : float
        Radians, vehicle frame, counter-clockwise (left) positive, pan included.
    elevation : float or None
        Radians above the floor's plane, upward positive; None when not measured.
    range_m : float
        The horizontal distance from the camera to the mark, metres (the sighting model's
        range, :func:`~vislandmark.pose.geometry.predict_ranges`); NaN when not measured.
    range_sigma_m : float
        Its std, metres (positive when ``range_m`` is given); NaN when not measured.
    """

    frame: int
    mark: str
    target: str
    bearing: float
    elevation: float | None = None
    range_m: float = math.nan
    range_sigma_m: float = math.nan

    def __post_init__(self) -> None:
        object.__setattr__(self, "frame", check_int(self.frame, "frame", low=0))
        for key in ("mark", "target"):
            value = getattr(self, key)
            if not isinstance(value, str) or not value:
                raise TypeError(f"The parameter `{key}` must be a non-empty string, got {value!r}")
        object.__setattr__(self, "bearing", check_number(self.bearing, "bearing"))
        if self.elevation is not None:
            elevation = check_number(self.elevation, "elevation")
            if abs(elevation) >= math.pi / 2:
                raise ValueError(
                    f"The parameter `elevation` must lie within (-90°, 90°) (radians), "
                    f"got {elevation!r}"
                )
            object.__setattr__(self, "elevation", elevation)
        self._check_range()

    def _check_range(self) -> None:
        """Refuse a range that is not positive, or one without a positive std."""
        r, sigma = float(self.range_m), float(self.range_sigma_m)
        if math.isnan(r):
            object.__setattr__(self, "range_m", math.nan)
            object.__setattr__(self, "range_sigma_m", math.nan)
            return
        if not (math.isfinite(r) and r > 0):
            raise ValueError(f"The parameter `range_m` must be positive metres or NaN, got {r!r}")
        if not (math.isfinite(sigma) and sigma > 0):
            raise ValueError(
                f"The parameter `range_sigma_m` must be positive metres with a range, got {sigma!r}"
            )
        object.__setattr__(self, "range_m", r)
        object.__setattr__(self, "range_sigma_m", sigma)


@dataclass(frozen=True)
class Track:
    """The sightings of one physical mark, in frame order.

    Attributes
    ----------
    mark : str
        Its key.
    target : str
    known : bool
        Whether the mark is on the known map.
    index : ndarray of int
        Positions of its sightings in the list given to the survey.
    frames : ndarray of int
    bearings : ndarray of float
        Radians.
    elevations : ndarray of float
        Radians; NaN where not measured.
    ranges, range_sigmas : ndarray of float
        Metres, horizontal (on the floor); NaN where not measured.
    """

    mark: str
    target: str
    known: bool
    index: np.ndarray
    frames: np.ndarray
    bearings: np.ndarray
    elevations: np.ndarray
    ranges: np.ndarray
    range_sigmas: np.ndarray

    def within(self, lo: int, hi: int) -> np.ndarray:
        """Mask of the sightings in frames ``lo`` to ``hi`` (inclusive)."""
        return (self.frames >= lo) & (self.frames <= hi)


def tracks_of(sightings, frames: int, known: MarkMap | None) -> list[Track]:
    """The sightings grouped by mark, each group checked.

    Parameters
    ----------
    sightings : sequence of Sighting
    frames : int
        How many frames the drive has.
    known : MarkMap or None
        The marks already surveyed.

    Returns
    -------
    list of Track
        Known marks first, in map order, then new marks in the order of their first sighting.

    Raises
    ------
    TypeError
        An entry is not a Sighting.
    ValueError
        A sighting's frame is beyond the drive, its target is not the known mark's, one new
        mark is given two targets, or two sightings put one mark in one frame.
    """
    if isinstance(sightings, Sighting) or not hasattr(sightings, "__iter__"):
        raise TypeError(
            f"The parameter `sightings` must be a sequence of Sighting, got {sightings!r}"
        )
    sightings = list(sightings)
    known_ids = {m.id: m for m in known.marks} if known is not None else {}
    groups: dict[str, list[int]] = {}
    for i, s in enumerate(sightings):
        if not isinstance(s, Sighting):
            raise TypeError(f"The parameter `sightings[{i}]` must be a Sighting, got {s!r}")
        if s.frame >= frames:
            raise ValueError(
                f"The parameter `sightings[{i}]` is in frame {s.frame}, but the drive has "
                f"{frames} frames (stamps)"
            )
        groups.setdefault(s.mark, []).append(i)
    tracks = []
    for key, index in groups.items():
        first = sightings[index[0]]
        expected = known_ids[key].target if key in known_ids else first.target
        for i in index:
            if sightings[i].target != expected:
                what = "the known mark" if key in known_ids else f"sightings[{index[0]}] of"
                raise ValueError(
                    f"The parameter `sightings[{i}]` gives mark {key!r} the target "
                    f"{sightings[i].target!r}, but {what} {key!r} is of {expected!r}"
                )
        index = sorted(index, key=lambda i: sightings[i].frame)
        frames_of = np.array([sightings[i].frame for i in index], dtype=np.int64)
        repeated = np.flatnonzero(np.diff(frames_of) == 0)
        if repeated.size:
            a, b = index[repeated[0]], index[repeated[0] + 1]
            raise ValueError(
                f"The parameters `sightings[{a}]` and `sightings[{b}]` both put mark {key!r} "
                f"in frame {sightings[a].frame}: one detection per mark and frame"
            )
        elevations = [sightings[i].elevation for i in index]
        tracks.append(
            Track(
                key,
                expected,
                key in known_ids,
                np.array(index, dtype=np.int64),
                frames_of,
                np.array([sightings[i].bearing for i in index], dtype=float),
                np.array([np.nan if e is None else e for e in elevations], dtype=float),
                np.array([sightings[i].range_m for i in index], dtype=float),
                np.array([sightings[i].range_sigma_m for i in index], dtype=float),
            )
        )
    order = {m.id: n for n, m in enumerate(known.marks)} if known is not None else {}
    tracks.sort(key=lambda t: (not t.known, order.get(t.mark, 0), int(t.frames[0])))
    return tracks
