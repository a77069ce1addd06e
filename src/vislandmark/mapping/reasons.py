"""Why a new mark is left out of the map, and why a detection is left out of the survey, as
codes.

Each mark the survey does not place carries one :class:`LeftOutReason` beside the sentence
that says it with its figures (:attr:`~vislandmark.mapping.LeftOut.reason`): the code is for
programs, the sentence for people. Each detection the front-end drops carries a
:class:`DropReason` (:class:`~vislandmark.mapping.keys.DroppedSighting`).
"""

from __future__ import annotations

import enum


class LeftOutReason(enum.Enum):
    """Why a new mark is not placed.

    Attributes
    ----------
    FEW_RAYS
        Seen in fewer frames than a placement needs.
    LOW_PARALLAX
        Its rays' directions spread less than the least parallax.
    RAYS_AWAY
        More than half of its rays point away from their meeting point or reach it beyond
        the greatest range.
    RAYS_MISS
        Its rays miss their meeting point by more than the tolerance.
    OUTLYING
        Placed, then too many of its sightings missed the solved estimate.
    LOW_PARALLAX_WITHOUT_OUTLIERS
        Placed, then too few rays or too little parallax were left without its outliers.
    NOT_PLACED
        Never triangulated.
    """

    FEW_RAYS = "few_rays"
    LOW_PARALLAX = "low_parallax"
    RAYS_AWAY = "rays_away"
    RAYS_MISS = "rays_miss"
    OUTLYING = "outlying"
    LOW_PARALLAX_WITHOUT_OUTLIERS = "low_parallax_without_outliers"
    NOT_PLACED = "not_placed"


class DropReason(enum.Enum):
    """Why a detection is left out of the survey's sightings.

    Attributes
    ----------
    CONFLICT
        Another detection of its frame was put on the same mark, and kept.
    """

    CONFLICT = "conflict"
