"""Bounds for statistical tests that a consistent estimator passes at least 99 % of the time."""

from __future__ import annotations

import math

CHI2_3_95 = 7.815
"""The 95 % point of chi-square with 3 degrees of freedom (a pose's NEES)."""


def binomial_floor(n: int, p: float = 0.95, risk: float = 0.01) -> int:
    """The least count of n independent trials, each a success with probability ``p``, that
    a test may demand while failing a correct estimator with probability at most ``risk``:
    the largest k with P(X < k) <= risk, X ~ Binomial(n, p)."""
    below = 0.0
    for k in range(n + 1):
        term = math.comb(n, k) * p**k * (1 - p) ** (n - k)
        if below + term > risk:
            return k
        below += term
    return n


def inside_share_ok(nees, p: float = 0.95, quantile: float = CHI2_3_95) -> bool:
    """Whether enough of the NEES values lie inside the ``p`` quantile for a consistent
    filter (:func:`binomial_floor`)."""
    values = list(nees)
    inside = sum(v <= quantile for v in values)
    return inside >= binomial_floor(len(values), p)
