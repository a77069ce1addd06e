"""Whose sightings the followed detections are: a known mark, or a new one, told by type.

The front-end decides, per followed mark, which physical mark it is: a mark of the known map
(:class:`KnownKey`, its id) or a new mark (:class:`NewKey`, one for each group of followed
marks that are one mark). :func:`keyed_sightings` turns the followed detections into the
survey's :class:`~vislandmark.mapping.sightings.Sighting` s, naming each new mark ``N1``,
``N2``, ... in the order it is first seen, never with an id the known map holds; a known
mark keeps its id however it is spelled. Where two detections of one frame are put on one mark
(two followed marks keyed to one known mark, or grouped as one new mark, seen together once),
one is kept and the other dropped, as a :class:`DroppedSighting`: a conflict resolved, not a
contradiction handed to the graph.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from ..tracking.sightings import Sightings
from .following import FollowedFrame
from .reasons import DropReason
from .sightings import Sighting

NEW_PREFIX = "N"
"""Ids of the marks a survey places: N1, N2, ... (a known id is never reused)."""


@dataclass(frozen=True)
class KnownKey:
    """A mark of the known map.

    Attributes
    ----------
    id : str
        Its id in the map.
    """

    id: str


@dataclass(frozen=True)
class NewKey:
    """A new mark: the followed marks grouped as one physical mark.

    Attributes
    ----------
    first : int
        The followed id that started the group.
    """

    first: int


MarkKey = KnownKey | NewKey
"""Which mark a followed mark is."""


class DroppedSighting(NamedTuple):
    """A detection left out because another of its frame was put on the same mark.

    Attributes
    ----------
    frame : int
    mark : str
        The mark both were put on.
    detection : int
        The detection's index in its frame (the recognizer's order, best first).
    kept : int
        The index of the detection kept instead.
    reason : DropReason
    """

    frame: int
    mark: str
    detection: int
    kept: int
    reason: DropReason = DropReason.CONFLICT


def detection_range(sightings: Sightings, index: int) -> tuple[float, float]:
    """The range to one of a frame's detections and its std, as the survey's sighting carries
    them: the one place where the detections' ranges enter the survey.

    Parameters
    ----------
    sightings : Sightings
        The frame's measurements; their ``range`` and ``range_sigma`` (horizontal, metres, NaN
        where not measured).
    index : int
        The detection's index in the frame.

    Returns
    -------
    range_m, range_sigma_m : float
        Metres; (NaN, NaN) when not measured.
    """
    return float(sightings.range[index]), float(sightings.range_sigma[index])


def keyed_sightings(
    followed: list[FollowedFrame], keys: dict[int, MarkKey], taken
) -> tuple[list[Sighting], dict[NewKey, str], list[DroppedSighting]]:
    """The sightings of every followed detection that has a key, under its mark's id.

    Where two detections of one frame would be one mark, the one whose followed mark was seen
    in more frames is kept (a fragment that meets the mark's main track in a frame is the one
    in doubt), and of equals the recognizer's better one (the lower index); the other is
    dropped.

    Parameters
    ----------
    followed : list of FollowedFrame
    keys : dict of int to MarkKey
        Per followed id, its mark; detections of followed ids without one are left out.
    taken : collection of str
        The known map's ids, which no new mark is named.

    Returns
    -------
    sightings : list of Sighting
        In frame order, and by detection within a frame; one per mark and frame.
    names : dict of NewKey to str
        The id each new mark was given.
    dropped : list of DroppedSighting
        The detections left out for a conflict, in frame order.
    """
    names: dict[NewKey, str] = {}
    count = 0
    length: dict[int, int] = {}
    for kept, _ in followed:
        for _, tid in kept:
            length[tid] = length.get(tid, 0) + 1
    out, dropped = [], []
    for frame, (kept, obs) in enumerate(followed):
        marks: dict[int, str] = {}
        for i, tid in kept:
            key = keys.get(tid)
            if key is None:
                continue
            if isinstance(key, NewKey) and key not in names:
                count += 1
                while f"{NEW_PREFIX}{count}" in taken:
                    count += 1
                names[key] = f"{NEW_PREFIX}{count}"
            marks[i] = key.id if isinstance(key, KnownKey) else names[key]
        chosen: dict[str, int] = {}
        for i, _ in sorted(kept, key=lambda it: (-length[it[1]], it[0])):
            if i not in marks:
                continue
            if marks[i] in chosen:
                dropped.append(DroppedSighting(frame, marks[i], i, chosen[marks[i]]))
            else:
                chosen[marks[i]] = i
        for mark, i in sorted(chosen.items(), key=lambda item: item[1]):
            e = float(obs.elevation[i])
            out.append(
                Sighting(
                    frame,
                    mark,
                    obs.targets[i],
                    float(obs.bearing[i]),
                    e if math.isfinite(e) else None,
                    *detection_range(obs, i),
                )
            )
    return out, names, dropped
