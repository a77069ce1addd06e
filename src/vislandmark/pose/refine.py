"""The poses a verified association allows: fitted, and followed along a direction the
sightings leave open (:func:`refine`), for the tracker to start hypotheses from."""

from __future__ import annotations

import math

import numpy as np

from .association import AssociationModel
from .camera import Camera
from .geometry import Pose, predict_sightings, wrap_angle
from .index import MarkIndex
from .sightings import Sightings

BIRTH_STD = (2.0, math.radians(20.0))
"""Position (metres) and heading (radians) uncertainty a verified proposal is refined from: wide,
so that the pose born rests on the frame's sightings rather than on the proposal made of
some of them."""

BIRTH_MAX_STD = (0.35, math.radians(6.0))
"""The loosest pose (position root-trace std, metres; heading std, radians) a hypothesis is
born with."""

MAX_SAMPLES = 17
"""Most poses one loose association is followed as; a looser one is not followed."""

PIN = 0.5
"""How tightly each of those poses is pinned along the open direction, in units of
:data:`BIRTH_MAX_STD`."""

REFINE_ITERATIONS = 30
"""Most Levenberg-Marquardt steps of :func:`refine`."""

PIN_ITERATIONS = 4
"""Most steps that settle each pinned pose."""


def refine(
    pose,
    pairs,
    sightings: Sightings,
    index: MarkIndex,
    camera: Camera,
    model: AssociationModel,
    relative: dict | None = None,
) -> tuple[list[tuple[Pose, float]], str]:
    """The poses that best fit a verified association's sightings, from the proposal.

    Levenberg-Marquardt on the pairs' bearings and elevations (the marks' own uncertainty in
    their noise) and, for marks followed over the last frames (``relative``), their
    positions relative to the vehicle in place of their bearings, with a wide prior
    (:data:`BIRTH_STD`) about the proposal so that a direction the sightings leave open keeps
    that width rather than a guess.

    Where the sightings leave a direction undetermined beyond :data:`BIRTH_MAX_STD` (two
    marks seen alike from along a circle), one Gaussian would be a poor picture of the
    poses they allow, and a filter started from it would take its own linearisation for
    information: the direction is followed instead as a row of poses pinned one unit of
    :data:`BIRTH_MAX_STD` apart, as far both ways as the sightings pass their residual test
    (at most :data:`MAX_SAMPLES`), each weighted by its fit.

    Returns
    -------
    poses : list of (Pose, float)
        The poses and the log-weight of each relative to the best fit (0 for one pose).
    status : str
        ``"ok"``; ``"inconsistent"`` when the fit fails its residual test (chi-square at the
        gate's probability): the association does not hold; ``"loose"`` when following the
        open direction would take more than :data:`MAX_SAMPLES` poses.
    """
    relative = relative or {}
    dets = [d for d, _ in pairs]
    marks = np.array([m for _, m in pairs])
    tracked = np.array([d in relative for d in dets])
    z_b = sightings.bearing[dets]
    z_e = sightings.elevation[dets]
    heights = index.z[marks]
    use_e = np.isfinite(z_e) & np.isfinite(heights) & (camera.mount_height is not None)
    rel = [relative[d] for d in dets if d in relative]
    rel_z = np.array([r for r, _ in rel]).reshape(-1, 2)
    rel_w = [np.linalg.cholesky(np.linalg.inv(c)).T for _, c in rel]
    start = np.asarray(pose, dtype=float)
    prior_w = 1.0 / np.array([BIRTH_STD[0], BIRTH_STD[0], BIRTH_STD[1]])

    def residuals(x):
        b, e, hb, he, dz, _ = predict_sightings(
            x, index.xy[marks], np.where(use_e, heights, np.nan), camera.mount_height
        )
        rb = wrap_angle(z_b - b)[~tracked] / model.sigma
        re_ = (z_e[use_e] - e[use_e]) / model.sigma_elevation
        d = x - start
        d[2] = wrap_angle(d[2])
        parts = [rb, re_]
        jac = [hb[~tracked] / model.sigma, he[use_e] / model.sigma_elevation]
        c, s = math.cos(x[2]), math.sin(x[2])
        for (w, zr), m in zip(zip(rel_w, rel_z), marks[tracked]):
            dxy = index.xy[m] - x[:2]
            pred = np.array([c * dxy[0] + s * dxy[1], -s * dxy[0] + c * dxy[1]])
            jr = np.array([[-c, -s, pred[1]], [s, -c, -pred[0]]])
            parts.append(w @ (zr - pred))
            jac.append(w @ jr)
        parts.append(d * prior_w)
        jac.append(np.diag(prior_w))
        return np.concatenate(parts), np.vstack(jac)

    x, r, j = _levenberg_marquardt(start, residuals, REFINE_ITERATIONS)
    n_data = len(r) - 3
    data_cost = float(r[:n_data] @ r[:n_data])
    if n_data > 3 and data_cost > model.quantile(n_data - 3):
        return [], "inconsistent"
    cov = np.linalg.inv(j.T @ j)
    scale = np.array(
        [BIRTH_MAX_STD[0] / math.sqrt(2), BIRTH_MAX_STD[0] / math.sqrt(2), BIRTH_MAX_STD[1]]
    )
    eig, vec = np.linalg.eigh(cov / np.outer(scale, scale))
    if eig[-1] <= 1.0:
        return [(Pose(x[0], x[1], x[2], 0.5 * (cov + cov.T)), 0.0)], "ok"
    # The sightings leave one direction open: walk it both ways from the best fit, one unit
    # of BIRTH_MAX_STD a step, each pose pinned there and settled, while the sightings still
    # pass their residual test (the plausible stretch, however it curves).
    u = vec[:, -1] / scale
    gate = model.quantile(max(n_data - 3, 1))
    out = [(Pose(x[0], x[1], x[2], _pinned_cov(j, u)), 0.0)]
    for sign in (1, -1):
        here = x.copy()
        for k in range(1, MAX_SAMPLES // 2 + 1):
            step = sign * k

            def pinned(xx, step=step):
                rr, jj = residuals(xx)
                d = xx - x
                d[2] = wrap_angle(d[2])
                return np.append(rr, (u @ d - step) / PIN), np.vstack([jj, u / PIN])

            guess = here + sign * vec[:, -1] * scale
            here, rs, js = _levenberg_marquardt(guess, pinned, PIN_ITERATIONS)
            cost = float(rs[:n_data] @ rs[:n_data])
            if cost > gate + data_cost:
                break
            out.append(
                (Pose(here[0], here[1], here[2], _pinned_cov(js, None)), -0.5 * (cost - data_cost))
            )
        else:
            return [], "loose"
    return out, "ok"


def _pinned_cov(j, u) -> np.ndarray:
    """The covariance of a pinned pose (the pin's row already in ``j``), or of the best fit
    with the pin added along ``u``."""
    if u is not None:
        j = np.vstack([j, u / PIN])
    c = np.linalg.inv(j.T @ j)
    return 0.5 * (c + c.T)


def _levenberg_marquardt(start, residuals, iterations: int = 30):
    """(x, residuals, Jacobian) at the least-squares point of ``residuals`` from ``start``,
    after at most ``iterations`` steps."""
    x = np.asarray(start, dtype=float).copy()
    r, j = residuals(x)
    cost = float(r @ r)
    damping = 1e-3
    for _ in range(iterations):
        hess = j.T @ j
        step = np.linalg.solve(hess + damping * np.diag(np.diag(hess)), j.T @ r)
        trial = x + step
        trial[2] = wrap_angle(trial[2])
        r_new, j_new = residuals(trial)
        new_cost = float(r_new @ r_new)
        if new_cost < cost:
            x, r, j, cost = trial, r_new, j_new, new_cost
            damping = max(damping / 10, 1e-9)
            if np.max(np.abs(step)) < 1e-7:
                break
        else:
            damping *= 10
            if damping > 1e6:
                break
    return x, r, j
