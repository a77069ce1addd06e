"""The protection radius of a claimed pose: how far from it the true position may be, with a
stated risk (the horizontal protection level of GNSS integrity monitoring).

The tracker's belief is a Gaussian mixture over (x, y): its hypotheses, each a mean, a
covariance and a probability. A claim is one of them, at ``x0``. Beside this fault-free mode,
one undetected fault (one wrong pairing, one false find) would have moved the claimed solution;
the solution with that pairing left out (a sub-solution, at ``x_k`` with covariance ``P_k``) is
then the fault-free one. Following the solution-separation idea of Advanced RAIM (Blanch et
al., "Advanced RAIM user algorithm description", ION GNSS 2012; Blanch, Walter, Enge, "RAIM
with optimal integrity and continuity allocations under multiple failures", IEEE TAES 46(3),
2010) the radius is the largest of one radius per mode:

    R = max( R_0, max_k ( |x0 - x_k| + K(r_k) sigma_k ) )

where the integrity risk ``r`` is split evenly among the N + 1 modes, r_k = r / (N + 1) (each
fault taken as certain to have occurred: a conservative allocation), ``sigma_k^2`` is the
largest eigenvalue of ``P_k`` (metres^2) and K(q) = sqrt(-2 ln q): for a two-dimensional
Gaussian of covariance sigma^2 I, P(|e| > K(q) sigma) = q exactly, and a covariance under
sigma^2 I gives less. ``R_0`` is the fault-free mode's: the smallest R with

    sum_j w_j exp( -max(R - |x0 - m_j|, 0)^2 / (2 sigma_j^2) ) <= r_0

over the mixture's components j (mean ``m_j``, probability ``w_j``, ``sigma_j^2`` the largest
eigenvalue of its covariance): each term bounds the component's chance of falling farther than
R from x0, so a component more probable than r_0 always lies inside the radius. Every
quantity is in metres; the radius is too.
"""

from __future__ import annotations

import math

import numpy as np

from .._validate import check_int, check_number
from .filter import Measurements
from .sightings import paired_measurements

__all__ = [
    "DEFAULT_RISK",
    "claim_radius",
    "covering_covariance",
    "gaussian_radius",
    "left_out_solutions",
    "protection_radius",
]

DEFAULT_RISK = 1e-3
"""The integrity risk when none is given: the chance that the truth lies beyond the radius."""

GRID = 100
"""Radii tried at once in each round of the fault-free radius's search."""

REFINEMENTS = 3
"""Rounds of that search, each within the last one's step: the radius to a millionth of its
bracket (under a micrometre for a bracket of a metre)."""


def _spread(covariances: np.ndarray) -> np.ndarray:
    """The largest eigenvalue of each 2 x 2 covariance, metres^2."""
    return np.linalg.eigvalsh(covariances)[:, -1]


def _k(risk: float) -> float:
    """K(risk) = sqrt(-2 ln risk): the radius, in sigmas, beyond which a two-dimensional
    Gaussian of covariance sigma^2 I lies with probability ``risk``."""
    return math.sqrt(-2.0 * math.log(risk))


def _check_risk(risk) -> float:
    """The integrity risk as a float, refused outside (0, 1)."""
    risk = check_number(risk, "risk")
    if not 0.0 < risk < 1.0:
        raise ValueError(f"The parameter `risk` must be a probability in (0, 1), got {risk}")
    return risk


def _positions(values, name: str, count: int | None = None) -> np.ndarray:
    """An (N, 2) array of positions from (N, 2) or (N, 3) (x, y, heading) values."""
    a = np.asarray(values, dtype=float)
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] not in (2, 3) or not np.all(np.isfinite(a)):
        raise ValueError(
            f"The parameter `{name}` must be finite rows of x, y (metres) or x, y, heading, got "
            f"shape {a.shape}"
        )
    if count is not None and len(a) != count:
        raise ValueError(f"The parameter `{name}` must hold {count} rows, got {len(a)}")
    return a[:, :2]


def _covariances(values, name: str, count: int) -> np.ndarray:
    """An (N, 2, 2) array of position covariances from (N, 2, 2) or (N, 3, 3) values."""
    a = np.asarray(values, dtype=float)
    if a.ndim == 2:
        a = a[None]
    if a.ndim != 3 or a.shape[1:] not in ((2, 2), (3, 3)) or not np.all(np.isfinite(a)):
        raise ValueError(
            f"The parameter `{name}` must be finite 2 x 2 (or 3 x 3 pose) covariances, got "
            f"shape {a.shape}"
        )
    if len(a) != count:
        raise ValueError(f"The parameter `{name}` must hold {count} covariances, got {len(a)}")
    a = a[:, :2, :2]
    a = 0.5 * (a + np.transpose(a, (0, 2, 1)))
    if np.any(np.linalg.eigvalsh(a)[:, 0] < -1e-12 * np.maximum(np.trace(a, axis1=1, axis2=2), 1)):
        raise ValueError(f"The parameter `{name}` must be positive semi-definite")
    return a


def gaussian_radius(offset: float, covariance, risk: float) -> float:
    """The radius around a point within which a Gaussian lies with probability 1 - ``risk``.

    Parameters
    ----------
    offset : float
        Distance from the point to the Gaussian's mean, metres.
    covariance : array_like, shape (2, 2)
        Its covariance, metres^2.
    risk : float
        The probability allowed outside, in (0, 1).

    Returns
    -------
    float
        offset + K(risk) sigma, metres, with sigma^2 the covariance's largest eigenvalue and
        K(risk) = sqrt(-2 ln risk) (exact for a round Gaussian centred on the point).
    """
    offset = check_number(offset, "offset", low=0.0)
    risk = _check_risk(risk)
    cov = _covariances(covariance, "covariance", 1)
    return offset + _k(risk) * math.sqrt(max(float(_spread(cov)[0]), 0.0))


def _mixture_radius(offsets: np.ndarray, spreads: np.ndarray, weights: np.ndarray, risk: float):
    """The smallest R whose bound on the mixture's mass beyond R is at most ``risk``, to
    within a millionth of its bracket: :data:`REFINEMENTS` rounds of :data:`GRID` radii each."""
    sig = np.sqrt(np.maximum(spreads, 0.0))
    safe = np.where(sig > 0, sig, 1.0)

    def beyond(radii: np.ndarray) -> np.ndarray:
        gap = np.maximum(radii[:, None] - offsets[None, :], 0.0)
        tail = np.where(sig > 0, np.exp(-0.5 * (gap / safe) ** 2), 0.0)
        tail = np.where((sig == 0) & (gap <= 0), 1.0, tail)
        return tail @ weights

    lo = 0.0
    hi = float(np.max(offsets + _k(risk) * sig)) + 1e-12
    if beyond(np.array([lo]))[0] <= risk:
        return 0.0
    for _ in range(REFINEMENTS):
        radii = np.linspace(lo, hi, GRID + 1)
        inside = np.flatnonzero(beyond(radii) <= risk)
        first = int(inside[0]) if len(inside) else GRID
        lo, hi = float(radii[max(first - 1, 0)]), float(radii[first])
    return hi


def protection_radius(
    means,
    covariances,
    probabilities,
    *,
    claimed: int = 0,
    sub_means=None,
    sub_covariances=None,
    risk: float = DEFAULT_RISK,
) -> float:
    """The radius around the claimed position within which the truth lies with probability
    1 - ``risk``, over the hypotheses' mixture and one undetected fault.

    See the module's notes for the formula: the largest of the fault-free mode's radius (the
    mixture) and each fault mode's separation plus K(r_k) sigma_k, the risk split evenly
    among the modes.

    Parameters
    ----------
    means : array_like, shape (H, 2) or (H, 3)
        The hypotheses' positions x, y, metres (a third column, the heading, is ignored).
    covariances : array_like, shape (H, 2, 2) or (H, 3, 3)
        Their covariances, metres^2 (a pose's 3 x 3: its position block is used).
    probabilities : array_like, shape (H,)
        Their probabilities, not negative; normalised to sum to 1.
    claimed : int, keyword only
        Which hypothesis is claimed (its mean is x0); default the first.
    sub_means : array_like, shape (K, 2) or (K, 3), keyword only
        The claimed solution with each of its pairings left out, metres; None: no fault mode.
    sub_covariances : array_like, shape (K, 2, 2) or (K, 3, 3), keyword only
        Their covariances, metres^2.
    risk : float, keyword only
        The integrity risk, in (0, 1): the chance allowed that the truth is beyond the radius.

    Returns
    -------
    float
        The protection radius, metres.

    Raises
    ------
    ValueError
        Shapes that do not agree, non-finite values, negative probabilities or none positive,
        a covariance that is not positive semi-definite, a risk outside (0, 1), sub-solutions
        without their covariances (or the reverse).
    """
    m = _positions(means, "means")
    n = len(m)
    if n == 0:
        raise ValueError("The parameter `means` must hold at least one hypothesis")
    c = _covariances(covariances, "covariances", n)
    w = np.asarray(probabilities, dtype=float).reshape(-1)
    if len(w) != n or not np.all(np.isfinite(w)) or np.any(w < 0) or w.sum() <= 0:
        raise ValueError(
            f"The parameter `probabilities` must be {n} finite non-negative numbers, not all zero"
        )
    w = w / w.sum()
    claimed = check_int(claimed, "claimed", low=0, high=n - 1)
    risk = _check_risk(risk)
    if (sub_means is None) != (sub_covariances is None):
        raise ValueError("The parameters `sub_means` and `sub_covariances` go together")
    x0 = m[claimed]
    if sub_means is None or len(np.atleast_1d(sub_means)) == 0:
        subs, sub_c = np.zeros((0, 2)), np.zeros((0, 2, 2))
    else:
        subs = _positions(sub_means, "sub_means")
        sub_c = _covariances(sub_covariances, "sub_covariances", len(subs))
    share = risk / (len(subs) + 1)
    radius = _mixture_radius(np.linalg.norm(m - x0, axis=1), _spread(c), w, share)
    if len(subs):
        separation = np.linalg.norm(subs - x0, axis=1)
        faults = separation + _k(share) * np.sqrt(np.maximum(_spread(sub_c), 0.0))
        radius = max(radius, float(faults.max()))
    return float(radius)


def left_out_solutions(mean, covariance, **measured) -> tuple[np.ndarray, np.ndarray]:
    """The sub-solutions of a pose fitted to its sightings: each with one mark's sightings
    left out (its bearing and, where used, its elevation and range), to first order about the
    fit.

    With the fit's information P0^-1 and mark k's rows H_k (Jacobian at the fit), R_k (their
    noise, with the mark's own uncertainty) and residuals r_k at the fit,

        P_k = (P0^-1 - H_k' R_k^-1 H_k)^-1,   x_k = x0 - P_k H_k' R_k^-1 r_k

    Parameters
    ----------
    mean : array_like, shape (3,)
        The fit: x, y (metres), heading (radians).
    covariance : array_like, shape (3, 3)
        Its covariance.
    **measured
        The sightings as :meth:`~vislandmark.tracking.PoseFilter.update_many` takes them
        (``bearings``, ``marks_xy``, ``sigma``, ``elevations``, ...; one per mark;
        :func:`~vislandmark.tracking.sightings.paired_measurements`).

    Returns
    -------
    means : ndarray, shape (K', 3)
    covariances : ndarray, shape (K', 3, 3)
        One per mark whose removal leaves the pose determined (K' <= K).
    """
    x0 = np.asarray(mean, dtype=float).reshape(3)
    p0 = np.asarray(covariance, dtype=float).reshape(3, 3)
    rows = Measurements.of(**measured)
    pred, h_all, r_all = rows.at(x0)
    res_all = rows.residual(pred)
    info0 = np.linalg.inv(p0)
    means, covs = [], []
    for k in range(len(rows.marks)):
        mine = np.flatnonzero(rows.owner == k)
        h, res = h_all[mine], res_all[mine]
        r_inv = np.linalg.inv(r_all[np.ix_(mine, mine)])
        left = info0 - h.T @ r_inv @ h
        if np.linalg.eigvalsh(0.5 * (left + left.T))[0] <= 1e-12 * np.trace(info0):
            continue
        p_k = np.linalg.inv(left)
        means.append(x0 - p_k @ h.T @ r_inv @ res)
        covs.append(0.5 * (p_k + p_k.T))
    return np.array(means).reshape(-1, 3), np.array(covs).reshape(-1, 3, 3)


def covering_covariance(covariance, radius: float, risk: float = DEFAULT_RISK) -> np.ndarray:
    """A pose covariance widened so that its position's circle of probability 1 - ``risk``
    holds the protection radius: P + c I on the position block, c the least that makes its
    smallest eigenvalue at least (radius / K(risk))^2 (for what is published beside a claim,
    so that no reader of the covariance alone trusts it more than the radius allows).

    Parameters
    ----------
    covariance : array_like, shape (3, 3)
        Of x, y (m^2) and heading (rad^2).
    radius : float
        The protection radius, metres.
    risk : float
        The integrity risk it was computed for.

    Returns
    -------
    ndarray, shape (3, 3)
    """
    cov = np.array(covariance, dtype=float).reshape(3, 3)
    radius = check_number(radius, "radius", low=0.0)
    floor = (radius / _k(_check_risk(risk))) ** 2
    smallest = float(np.linalg.eigvalsh(cov[:2, :2])[0])
    cov[:2, :2] += np.eye(2) * max(floor - smallest, 0.0)
    return cov


def claim_radius(mixture, fit, sightings, index, camera, model, risk: float) -> float:
    """The protection radius of a tracker's claim, metres: its hypotheses' mixture and, for
    each mark the frame's association pairs, the fit with that mark left out.

    Parameters
    ----------
    mixture : (means (H, 3), covariances (H, 3, 3), probabilities (H,))
        The hypotheses, the claimed one first.
    fit : (mean (3,), covariance (3, 3), pairs, shared (3, 3))
        The claimed hypothesis's pose, its filter's covariance, the frame's (detection, mark)
        pairs, and the covariance of the sightings' shared errors
        (:mod:`~vislandmark.tracking.consider`), added to every sub-solution's.
    sightings : Sightings
    index : MarkIndex
    camera : Camera
    model : AssociationModel
    risk : float
    """
    mean, cov, pairs, shared = fit
    subs = np.zeros((0, 3)), np.zeros((0, 3, 3))
    if pairs:
        measured = paired_measurements(pairs, sightings, index, camera, model)
        subs = left_out_solutions(mean, cov, **measured)
        subs = subs[0], subs[1] + np.asarray(shared, dtype=float)
    means, covariances, probabilities = mixture
    return protection_radius(
        means, covariances, probabilities, sub_means=subs[0], sub_covariances=subs[1], risk=risk
    )
