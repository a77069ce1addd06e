"""Measured distances to marks, for the resection: one from a mark's size, or a range to
each mark from data that come as bearings and ranges, with their noise."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .._validate import check_int, check_number

DISTANCE_SIGMA_FRACTION = 0.05
"""Default noise of a measured distance, as a fraction of the distance (5 %)."""


class Distances(NamedTuple):
    """Measured distances: to the marks ``index`` (of the bearings given), metres, and their
    noise, metres."""

    index: tuple[int, ...]
    value: tuple[float, ...]
    sigma: tuple[float, ...]

    def within(self, active: list[int]) -> Distances | None:
        """The distances to the marks ``active``, indexed into it; None when none is."""
        kept = [k for k, i in enumerate(self.index) if i in active]
        if not kept:
            return None
        return Distances(
            tuple(active.index(self.index[k]) for k in kept),
            tuple(self.value[k] for k in kept),
            tuple(self.sigma[k] for k in kept),
        )


def distance_noise(distance: float, distance_sigma: float | None) -> float:
    """A distance's noise, metres: ``distance_sigma``, by default a fraction of the distance."""
    if distance_sigma is None:
        distance_sigma = DISTANCE_SIGMA_FRACTION * distance
    return check_number(distance_sigma, "distance_sigma")


def distance_measurement(distance, index, distance_sigma, count: int) -> Distances:
    """:func:`resect`'s distance to mark ``index`` of ``count``, checked."""
    index = check_int(index, "distance_index", low=0, high=count - 1)
    distance = check_number(distance, "distance", low=0.0)
    distance_sigma = distance_noise(distance, distance_sigma)
    if distance <= 0 or distance_sigma <= 0:
        raise ValueError("The parameters `distance` and `distance_sigma` must be positive")
    return Distances((index,), (distance,), (distance_sigma,))


def range_measurements(ranges, range_sigma, count: int) -> Distances | None:
    """:func:`resect`'s ranges (one a mark, NaN where none is measured), checked, with their
    noise ``range_sigma`` (one fraction, or one a mark) times each range; None when none is
    measured."""
    try:
        values = np.asarray(ranges, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise TypeError(
            "The parameter `ranges` must be numbers, metres (NaN: not measured)"
        ) from None
    if len(values) != count:
        raise ValueError(
            f"The parameter `ranges` must hold {count} values (one a mark), got {len(values)}"
        )
    measured = np.flatnonzero(np.isfinite(values))
    fraction = _fractions(range_sigma, count)[measured]
    if np.any(values[measured] <= 0):
        raise ValueError("The parameter `ranges` must be positive where measured (metres)")
    if not len(measured):
        return None
    return Distances(
        tuple(int(i) for i in measured),
        tuple(float(values[i]) for i in measured),
        tuple(float(f * values[i]) for f, i in zip(fraction, measured)),
    )


def _fractions(range_sigma, count: int) -> np.ndarray:
    """``range_sigma``, one fraction or one a mark (NaN where no range is), as ``count``
    fractions, checked to be positive."""
    if np.ndim(range_sigma) == 0:
        fraction = check_number(range_sigma, "range_sigma")
        if fraction <= 0:
            raise ValueError(
                f"The parameter `range_sigma` must be positive (a fraction), got {fraction}"
            )
        return np.full(count, fraction)
    try:
        fractions = np.asarray(range_sigma, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise TypeError("The parameter `range_sigma` must be numbers (fractions)") from None
    if len(fractions) != count:
        raise ValueError(
            f"The parameter `range_sigma` must be one fraction or {count} (one a mark), "
            f"got {len(fractions)}"
        )
    if np.any(fractions[np.isfinite(fractions)] <= 0):
        raise ValueError("The parameter `range_sigma` must be positive (fractions)")
    return fractions


def measured_distances(count: int, distance, ranges) -> Distances | None:
    """The distances a resection of ``count`` marks takes: ``distance`` (value, mark index,
    noise or None) or ``ranges`` (one a mark or None, relative noise), not both; None
    without either."""
    value, index, sigma = distance
    values, fraction = ranges
    if value is not None and values is not None:
        raise ValueError("The parameters `distance` and `ranges` exclude each other: give ranges")
    if value is not None:
        return distance_measurement(value, index, sigma, count)
    if values is not None:
        return range_measurements(values, fraction, count)
    return None
