"""The criteria an identifier's edges are matched by (thesis §5.1, eq. 5-8), named once.

The matcher (:mod:`.match` and its kernel) tests the primary edge by direction and contrast;
each further edge by where it lies (the second edge's distance from the primary, a later edge's
ratio of eq. 5-8), then its direction, contrast and level; a whole find last by ``exclusive``.
:func:`~vislandmark.recognition.explain.explain` reports the first of them that fails, by the
same names, windows and closed ranges, so that the two cannot drift apart.
"""

from __future__ import annotations

from enum import Enum

import numpy as np

from ..targets import EdgeSpec
from .bounds import distance_window, ratio_window


class Criterion(str, Enum):
    """One criterion of the matcher; its value is its name in explanations and JSON.

    ``DISTANCE``: the second edge's distance l1 from the primary, pixels (``distance``);
    ``RATIO``: a later edge's distance l, l1·Rmin − Px < l < l1·Rmax + Px (``ratio``, ``slack``);
    ``DIRECTION``: rising or falling along the scan; ``CONTRAST``: ΔB, log levels;
    ``LEVEL``: the edge's level minus the primary's, log levels; ``EXCLUSIVE``: no other edge
    between a find's outermost edges.
    """

    DISTANCE = "distance"
    RATIO = "ratio"
    DIRECTION = "direction"
    CONTRAST = "contrast"
    LEVEL = "level"
    EXCLUSIVE = "exclusive"

    def __str__(self) -> str:
        return self.value

    @property
    def code(self) -> int:
        """Its index in :data:`CRITERIA`, for arrays of criteria."""
        return CRITERIA.index(self)


CRITERIA: tuple[Criterion, ...] = tuple(Criterion)
"""Every criterion, in the order of the enumeration."""


def within(values: np.ndarray, low, high) -> np.ndarray:
    """Whether each value lies in the closed range [low, high], as contrast and level must."""
    return (values >= low) & (values <= high)


def outside(values: np.ndarray, low, high) -> np.ndarray:
    """How far each value lies outside the closed range [low, high] (0 inside)."""
    values = np.asarray(values, float)
    return np.maximum(low - values, 0.0) + np.maximum(values - high, 0.0)


def place_window(spec: EdgeSpec, k: int, l1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(near, far): the whole pixels from the primary edge, along the edge's side, where the
    identifier's k-th edge may lie (k >= 1): the ``distance`` window of the second edge, or
    eq. 5-8's for each l1 (the second edge's distance) of a later edge."""
    l1 = np.asarray(l1)
    if k == 1:
        near, far = distance_window(spec.distance)
        return np.full(l1.shape, near), np.full(l1.shape, far)
    return ratio_window(l1, spec.ratio[0], spec.ratio[1], spec.slack)


def edge_checks(
    spec: EdgeSpec,
    k: int,
    along: np.ndarray,
    l1: np.ndarray,
    direction: np.ndarray,
    contrast: np.ndarray,
    level: np.ndarray,
) -> list[tuple[Criterion, np.ndarray, np.ndarray, np.ndarray | float]]:
    """The matcher's tests of candidates for an identifier's k-th edge (k >= 1), in its order.

    Parameters
    ----------
    spec : EdgeSpec
        The k-th edge of the identifier.
    k : int
        Its index (1: the second edge).
    along : ndarray of int
        Each candidate's pixels from the primary edge along the edge's side (negative: on the
        other side).
    l1 : ndarray of int
        The second edge's distance from the primary, pixels (for k >= 2).
    direction, contrast, level : ndarray
        Each candidate's direction (+1 / −1), ΔB and level minus the primary's, log levels.

    Returns
    -------
    list of (Criterion, excess, measured, width)
        Per criterion: how far each candidate lies outside what is allowed (0: it passes),
        what was measured (pixels, l / l1, direction, log levels) and the allowed width.
    """
    near, far = place_window(spec, k, l1)
    if k == 1:
        place, measured = Criterion.DISTANCE, along.astype(float)
    else:
        place, measured = Criterion.RATIO, along / np.maximum(l1, 1)
    checks = [
        (place, outside(along, near, far), measured, far - near),
        (Criterion.DIRECTION, (direction != spec.direction) * 1.0, direction * 1.0, 1.0),
        (Criterion.CONTRAST, outside(contrast, *spec.contrast), contrast, _width(spec.contrast)),
    ]
    if spec.level is not None:
        checks.append((Criterion.LEVEL, outside(level, *spec.level), level, _width(spec.level)))
    return checks


def primary_checks(
    spec: EdgeSpec, direction: np.ndarray, contrast: np.ndarray
) -> list[tuple[Criterion, np.ndarray, np.ndarray, float]]:
    """The matcher's tests of candidates for the primary edge, in its order, as
    :func:`edge_checks` gives them."""
    return [
        (Criterion.DIRECTION, (direction != spec.direction) * 1.0, direction * 1.0, 1.0),
        (Criterion.CONTRAST, outside(contrast, *spec.contrast), contrast, _width(spec.contrast)),
    ]


def _width(allowed) -> float:
    return max(float(allowed[1]) - float(allowed[0]), 1.0)
