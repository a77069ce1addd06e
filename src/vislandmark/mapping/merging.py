"""New marks the solve placed at one place, never seen together: one physical mark, merged.

The rays' grouping (:mod:`~vislandmark.mapping.grouping`) casts them from the first poses,
before the graph corrects the drive; two new marks it kept apart may land within a few
centimetres of each other once the graph has solved every pose. Two such marks of one target
that no frame sees together are one mark followed twice: their sightings are given one id and
the graph solved again.
"""

from __future__ import annotations

import dataclasses
import math

from .result import SurveyResult
from .sightings import Sighting

PLACED_MERGE = 0.10
"""Placed marks of one target within this (metres) after the solve, never seen together, are
one mark: the graph is solved again with them merged."""


def merge_placed(result: SurveyResult, sightings: list[Sighting]) -> list[Sighting] | None:
    """The sightings with placed marks merged that the solve put within :data:`PLACED_MERGE` of
    each other and that were never seen in one frame together; None when none are.

    Parameters
    ----------
    result : SurveyResult
        The solve of ``sightings``.
    sightings : list of Sighting

    Returns
    -------
    list of Sighting or None
        Each merged mark's sightings under the id of the first of its marks in the result.
    """
    placed = [m for m in result.marks if not m.known]
    frames: dict[str, set] = {}
    for s in sightings:
        frames.setdefault(s.mark, set()).add(s.frame)
    rename: dict[str, str] = {}
    for a_i, a in enumerate(placed):
        for b in placed[a_i + 1 :]:
            if a.target != b.target or b.id in rename:
                continue
            close = math.hypot(a.x - b.x, a.y - b.y) < PLACED_MERGE
            if close and not frames.get(a.id, set()) & frames.get(b.id, set()):
                rename[b.id] = rename.get(a.id, a.id)
    if not rename:
        return None
    return [dataclasses.replace(s, mark=rename.get(s.mark, s.mark)) for s in sightings]
