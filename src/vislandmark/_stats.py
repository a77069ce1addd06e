"""The chi-square quantile of the residual test, without SciPy."""

from __future__ import annotations

import math
from functools import lru_cache

from ._validate import check_int, check_number


@lru_cache(maxsize=512)
def chi2_quantile(p: float, dof: int) -> float:
    """Quantile of the chi-square distribution with ``dof`` degrees of freedom (0 for dof <= 0).

    Bisection on the regularised lower incomplete gamma function P(dof / 2, x / 2), evaluated by
    its power series; accurate to 1e-10 relative.

    >>> round(chi2_quantile(0.99, 2), 4), round(chi2_quantile(0.999, 1), 3)
    (9.2103, 10.828)

    Raises
    ------
    ValueError
        ``p`` is not a finite probability in [0, 1) (the quantile of 1 is infinite).
    TypeError
        ``dof`` is not an integer.
    """
    p = check_number(p, "p", low=0.0, high=1.0)
    if p >= 1.0:
        raise ValueError("The parameter `p` must be below 1 (the quantile of 1 is infinite)")
    dof = check_int(dof, "dof")
    if dof <= 0:
        return 0.0
    lo, hi = 0.0, dof + 50.0 + 20.0 * math.sqrt(dof)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if chi2_cdf(mid, dof) < p:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-10 * hi:
            break
    return 0.5 * (lo + hi)


def chi2_cdf(x: float, dof: int) -> float:
    """P(dof / 2, x / 2): the chi-square distribution function at x (dof >= 1)."""
    a, z = dof / 2.0, x / 2.0
    if z <= 0:
        return 0.0
    term = total = 1.0
    k = 0
    while term > 1e-17 * total:
        k += 1
        term *= z / (a + k)
        total += term
    return min(1.0, math.exp(a * math.log(z) - z - math.lgamma(a + 1)) * total)
