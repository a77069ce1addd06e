"""Whose sightings the followed detections are: a known mark, or a new one, told by type.

The front-end decides, per followed mark, which physical mark it is: a mark of the known map
(:class:`KnownKey`, its id) or a new mark (:class:`NewKey`, one for each group of followed
marks that are one mark). :func:`keyed_sightings` turns the followed detections into the
survey's :class:`~vislandmark.mapping.sightings.Sighting` s, naming each new mark ``N1``,
``N2``, ... in the order it is first seen, never with an id the known map holds; a known
mark keeps its id however it is spelled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .following import FollowedFrame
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


def keyed_sightings(
    followed: list[FollowedFrame], keys: dict[int, MarkKey], taken
) -> tuple[list[Sighting], dict[NewKey, str]]:
    """The sightings of every followed detection that has a key, under its mark's id.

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
        In frame order, and by detection within a frame.
    names : dict of NewKey to str
        The id each new mark was given.
    """
    names: dict[NewKey, str] = {}
    count = 0
    out = []
    for frame, (kept, obs) in enumerate(followed):
        for i, tid in kept:
            key = keys.get(tid)
            if key is None:
                continue
            if isinstance(key, KnownKey):
                mark = key.id
            else:
                if key not in names:
                    count += 1
                    while f"{NEW_PREFIX}{count}" in taken:
                        count += 1
                    names[key] = f"{NEW_PREFIX}{count}"
                mark = names[key]
            e = float(obs.elevation[i])
            out.append(
                Sighting(
                    frame,
                    mark,
                    obs.targets[i],
                    float(obs.bearing[i]),
                    e if math.isfinite(e) else None,
                )
            )
    return out, names
