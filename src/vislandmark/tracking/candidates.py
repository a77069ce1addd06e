"""The marks each pose hypothesis predicts in view, and the pairings that fit alone.

For every hypothesis of a frame at once (arrays over hypotheses and marks), a mark near the
pose is predicted as a bearing and, with heights, an elevation
(:func:`~vislandmark.pose.geometry.predict_sightings`), and as a range for a detection that
measured one (:func:`~vislandmark.pose.geometry.predict_ranges`); a detection of its target is
compatible with it when the squared Mahalanobis distance of the innovation, with the pose's
covariance, the measurement noise and the mark's own uncertainty, is within the gate. Each
mark also gets its chance of being detected, for the score of the marks that were not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..pose.camera import Camera
from ..pose.geometry import (
    predict_ranges,
    predict_sightings,
    range_noise,
    sighting_noise,
    wrap_angle,
)
from ..pose.index import MarkIndex
from .sightings import Sightings, mark_ranges

MIN_RANGE = 0.05
"""Marks nearer the camera than this (metres) are not predicted in view."""

CELL_SHARE = 0.5
"""Hypotheses within this fraction of the maximum range share one query of the index."""


@dataclass(frozen=True)
class FrameCandidates:
    """The candidates of one frame for H hypotheses.

    Attributes
    ----------
    marks : ndarray of int, shape (K,)
        Marks near any hypothesis (indexes into the :class:`MarkIndex`).
    bearing, elevation : ndarray, shape (H, K)
        Predicted, radians (elevation NaN where unknown).
    detect : ndarray, shape (H, K)
        The chance each mark is detected from each hypothesis (0 out of view).
    pair_h, pair_i, pair_k : ndarray of int, shape (P,)
        The compatible pairings: hypothesis, detection, mark (index into ``marks``); sorted
        by hypothesis, detection and distance.
    dim : ndarray of int, shape (P,)
        Rows of each pairing: its bearing, and its elevation and its range where measured.
    ranged : ndarray of int, shape (P,)
        1 where a pairing's rows hold a range.
    d2 : ndarray, shape (P,)
        Squared Mahalanobis distance of each pairing alone.
    a, b, m : ndarray, shape (P,), (P, 3), (P, 6)
        Information terms nu' R^-1 nu, H' R^-1 nu and H' R^-1 H (lower triangle: 00, 10, 11,
        20, 21, 22) of each pairing.
    h0 : ndarray, shape (P, 3)
        The Jacobian of each pairing's bearing.
    logdet_r : ndarray, shape (P,)
        log det of each pairing's measurement covariance.
    tried : tuple of ndarray
        (hypothesis, detection, mark, d2) of every pairing with a mark of its target in view,
        within the gate or not, for the reasons.
    starts : ndarray of int, shape (H + 1,)
        Pairings of hypothesis h are ``starts[h]:starts[h + 1]``.
    """

    marks: np.ndarray
    bearing: np.ndarray
    elevation: np.ndarray
    detect: np.ndarray
    pair_h: np.ndarray
    pair_i: np.ndarray
    pair_k: np.ndarray
    dim: np.ndarray
    ranged: np.ndarray
    d2: np.ndarray
    a: np.ndarray
    b: np.ndarray
    m: np.ndarray
    h0: np.ndarray
    logdet_r: np.ndarray
    tried: tuple
    starts: np.ndarray

    def nearest(self, h: int, detection: int) -> tuple[int, float] | None:
        """(mark index, d2) of the mark of its target in view nearest a detection from
        hypothesis ``h``, or None."""
        th, ti, tk, td = self.tried
        mine = np.flatnonzero((th == h) & (ti == detection))
        if len(mine) == 0:
            return None
        k = mine[np.argmin(td[mine])]
        return int(self.marks[tk[k]]), float(td[k])

    def fits(self, h: int, detection: int) -> list[int]:
        """Mark indexes compatible alone with a detection from hypothesis ``h``."""
        sl = slice(self.starts[h], self.starts[h + 1])
        mine = self.pair_i[sl] == detection
        return self.marks[self.pair_k[sl][mine]].tolist()


def frame_candidates(
    sightings: Sightings,
    index: MarkIndex,
    means: np.ndarray,
    covs: np.ndarray,
    camera: Camera,
    model,
    recognized: frozenset | None = None,
) -> FrameCandidates:
    """The candidates of a frame for hypotheses (``means`` (H, 3), ``covs`` (H, 3, 3)).

    Parameters
    ----------
    sightings : Sightings
    index : MarkIndex
    means : ndarray, shape (H, 3)
        x, y (metres), heading (radians) of each hypothesis.
    covs : ndarray, shape (H, 3, 3)
        Their covariances.
    camera : Camera
    model : AssociationModel
    recognized : frozenset of str, optional
        The targets the recognizer looks for (only their marks can be missed); default the
        sightings' targets.
    """
    means = np.asarray(means, dtype=float).reshape(-1, 3)
    covs = np.asarray(covs, dtype=float).reshape(-1, 3, 3)
    n_h = len(means)
    if recognized is None:
        recognized = frozenset(sightings.targets)
    pos_std = np.sqrt(np.maximum(covs[:, 0, 0] + covs[:, 1, 1], 0.0))
    near = _near_all(index, means, model.max_range + 3 * pos_std, model.max_range)
    looked = index.mask_of(recognized) | index.mask_of(sightings.targets)
    near = near[looked[index.target[near]]]
    if len(near) == 0:
        return _empty(n_h, near)
    b, e, hb, he, dz, rho = predict_sightings(
        means, index.xy[near], index.z[near], camera.mount_height
    )
    faces = index.facing_from(near, means[:, :1], means[:, 1:2])
    spread = np.sqrt(pos_std[:, None] ** 2 / (rho * rho) + covs[:, 2, 2, None] + model.sigma**2)
    off = np.abs(wrap_angle(b - camera.pan))
    keep = faces & (off <= camera.fov[0] / 2 + 3 * spread) & (rho > MIN_RANGE)
    detect = detection_chance(camera, index, near, b, e, rho, model, recognized) * keep
    r_bb, r_ee, r_be = sighting_noise(
        hb,
        he,
        dz,
        model.sigma,
        model.sigma_elevation,
        index.cov[near] if index.has_cov else None,
        index.z_std[near],
    )
    innovation_cov = _innovation_covariances(hb, he, covs, (r_bb, r_ee, r_be))
    ranged = _Ranges(sightings, index, near, means, covs)
    tried, sel, has_e, nu_b, nu_e = _gate(
        sightings, index, near, keep, b, e, innovation_cov, ranged, model
    )
    th, ti, tk, d2 = tried
    if len(th) == 0:
        return _empty(n_h, near, b, e, detect)
    ph, pi, pk = th[sel], ti[sel], tk[sel]
    info = _pair_information(
        (ph, pi, pk), has_e[sel], (nu_b[sel], nu_e[sel]), (hb, he), (r_bb, r_ee, r_be), ranged
    )
    return FrameCandidates(
        marks=near,
        bearing=b,
        elevation=e,
        detect=detect,
        pair_h=ph,
        pair_i=pi,
        pair_k=pk,
        d2=d2[sel],
        h0=hb[ph, pk],
        tried=tried,
        starts=np.searchsorted(ph, np.arange(n_h + 1)),
        **info,
    )


def _pair_information(pairs, has_e, nu, jacobians, noise, ranged) -> dict:
    """The information terms of the pairings within the gate ((hypothesis, detection, mark)
    arrays): their bearing and elevation rows, and range rows where measured, as
    :class:`FrameCandidates` holds them (``dim``, ``ranged``, ``a``, ``b``, ``m``,
    ``logdet_r``)."""
    ph, pi, pk = pairs
    hb, he = jacobians
    r = tuple(term[ph, pk] for term in noise)
    a, bvec, m, det_r = _information(hb[ph, pk], he[ph, pk], r, has_e, *nu)
    logdet_r = np.log(np.where(has_e, det_r, r[0]))
    has_r = np.zeros(len(ph), dtype=np.int64)
    if ranged.any:
        a, bvec, m, logdet_r, has_r = ranged.information(ph, pi, pk, a, bvec, m, logdet_r)
    dim = np.where(has_e, 2, 1) + has_r
    return {"dim": dim, "ranged": has_r, "a": a, "b": bvec, "m": m, "logdet_r": logdet_r}


def _gate(sightings, index, near, keep, b, e, innovation_cov, ranged, model):
    """Every pairing of a detection with a mark of its target in view from a hypothesis, its
    squared Mahalanobis distance alone (a measured range's added as an independent row), and
    those within the gate.

    Returns
    -------
    tried : tuple of ndarray
        (hypothesis, detection, mark index into ``near``, d2) of every such pairing.
    sel : ndarray of int
        The pairings within the gate (indexes into ``tried``), sorted by hypothesis,
        detection and distance.
    has_e, nu_b, nu_e : ndarray
        Per pairing: whether it has an elevation, and its innovations (radians).
    """
    s_bb, s_ee, s_be = innovation_cov
    codes = index.codes_of(sightings.targets)
    match = codes[:, None] == index.target[near][None, :]
    th, ti, tk = np.nonzero(match[None, :, :] & keep[:, None, :])
    has_e = np.isfinite(sightings.elevation[ti]) & np.isfinite(e[th, tk])
    nu_b = wrap_angle(sightings.bearing[ti] - b[th, tk])
    nu_e = np.where(has_e, sightings.elevation[ti] - np.where(has_e, e[th, tk], 0.0), 0.0)
    sb, se = s_bb[th, tk], s_ee[th, tk]
    sx = np.where(has_e, s_be[th, tk], 0.0)
    d2 = np.where(
        has_e,
        (se * nu_b**2 - 2 * sx * nu_b * nu_e + sb * nu_e**2) / (sb * se - sx * sx),
        nu_b**2 / sb,
    )
    dim = np.where(has_e, 2, 1)
    if ranged.any:
        d2_r, has_r = ranged.distance(th, ti, tk)
        d2, dim = d2 + d2_r, dim + has_r
    ok = d2 <= np.array([0.0] + [model.quantile(k) for k in (1, 2, 3)])[dim]
    sel = np.flatnonzero(ok)
    sel = sel[np.lexsort((d2[sel], ti[sel], th[sel]))]
    return (th, ti, tk, d2), sel, has_e, nu_b, nu_e


class _Ranges:
    """The range rows of a frame's pairings: the detections' measured ranges against the
    ranges each hypothesis predicts to the marks ``near``."""

    def __init__(self, sightings, index, near, means, covs) -> None:
        self.any = bool(np.isfinite(sightings.range).any())
        if not self.any:
            return
        self.sightings, self.index, self.near = sightings, index, near
        self.rho, self.h = predict_ranges(means, index.xy[near])
        self.cov = index.cov[near] if index.has_cov else None
        self.spread = np.einsum("hki,hij,hkj->hk", self.h, covs, self.h)

    def _rows(self, th, ti, tk):
        measured, sigma = mark_ranges(self.sightings, self.index, ti, self.near[tk])
        has_r = np.isfinite(measured)
        nu = np.where(has_r, np.nan_to_num(measured) - self.rho[th, tk], 0.0)
        h = self.h[th, tk]
        sigma = np.nan_to_num(sigma, nan=1.0)
        r = range_noise(h, sigma, None if self.cov is None else self.cov[tk])
        return has_r, nu, h, r

    def distance(self, th, ti, tk) -> tuple[np.ndarray, np.ndarray]:
        """Each pairing's squared normalised range innovation (0 without a range) and
        whether it has one."""
        has_r, nu, _, r = self._rows(th, ti, tk)
        s = self.spread[th, tk] + r
        return np.where(has_r, nu * nu / s, 0.0), has_r.astype(np.int64)

    def information(self, ph, pi, pk, a, bvec, m, logdet_r):
        """The pairings' information terms with their range rows added."""
        has_r, nu, h, r = self._rows(ph, pi, pk)
        w = np.where(has_r, 1.0 / r, 0.0)
        lower = ([0, 1, 1, 2, 2, 2], [0, 0, 1, 0, 1, 2])
        outer = h[:, :, None] * h[:, None, :]
        a = a + w * nu * nu
        bvec = bvec + h * (w * nu)[:, None]
        m = m + w[:, None] * outer[:, lower[0], lower[1]]
        logdet_r = logdet_r + np.where(has_r, np.log(r), 0.0)
        return a, bvec, m, logdet_r, has_r.astype(np.int64)


def _innovation_covariances(hb, he, covs, r) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """S = H P H' + R of each mark's bearing and elevation from each hypothesis: (s_bb, s_ee,
    s_be), each (H, K), from the Jacobians (H, K, 3), the covariances (H, 3, 3) and R's
    three terms."""
    pb = np.einsum("hki,hij->hkj", hb, covs)
    pe = np.einsum("hki,hij->hkj", he, covs)
    s_bb = np.einsum("hki,hki->hk", pb, hb) + r[0]
    s_ee = np.einsum("hki,hki->hk", pe, he) + r[1]
    s_be = np.einsum("hki,hki->hk", pb, he) + r[2]
    return s_bb, s_ee, s_be


def _information(hb, he, r, has_e, nu_b, nu_e):
    """Each pairing's information terms: nu' R^-1 nu, H' R^-1 nu (P, 3), H' R^-1 H's lower
    triangle (P, 6: 00, 10, 11, 20, 21, 22), and det R (R's bearing term alone where the
    pairing has no elevation)."""
    rb = r[0]
    re_ = np.where(has_e, r[1], 1.0)
    rx = np.where(has_e, r[2], 0.0)
    det_r = rb * re_ - rx * rx
    i00, i11, i01 = re_ / det_r, np.where(has_e, rb / det_r, 0.0), np.where(has_e, -rx / det_r, 0.0)
    he = np.where(has_e[:, None], he, 0.0)
    wb = i00 * nu_b + i01 * nu_e
    we = i01 * nu_b + i11 * nu_e
    a = nu_b * wb + nu_e * we
    bvec = hb * wb[:, None] + he * we[:, None]
    lower = ([0, 1, 1, 2, 2, 2], [0, 0, 1, 0, 1, 2])
    m = (
        i00[:, None, None] * hb[:, :, None] * hb[:, None, :]
        + i01[:, None, None] * (hb[:, :, None] * he[:, None, :] + he[:, :, None] * hb[:, None, :])
        + i11[:, None, None] * he[:, :, None] * he[:, None, :]
    )
    return a, bvec, m[:, lower[0], lower[1]], det_r


def detection_chance(camera, index, near, b, e, rho, model, recognized) -> np.ndarray:
    """The chance each candidate is detected: recognised, in range, in view (halved in the
    image's border strip), zero out of view. The arrays ``b``, ``e``, ``rho`` (bearing,
    elevation, range of the marks ``near``) may have a leading axis of poses."""
    pd = model.detection_probability * index.mask_of(recognized)[index.target[near]]
    far = (model.max_range - rho) / max(model.max_range - model.visible_range, 1e-9)
    pd = pd * np.clip(far, 0.0, 1.0)
    off = np.abs(wrap_angle(b - camera.pan))
    hfov = camera.fov[0] / 2
    inner = off <= hfov * (1 - 2 * model.edge_margin)
    if camera.mount_height is not None:
        known = np.isfinite(e)
        up = np.abs(np.where(known, e, camera.tilt) - camera.tilt)
        vfov = camera.fov[1] / 2
        inner &= up <= vfov * (1 - 2 * model.edge_margin)
        off = np.where(up > vfov, np.inf, off)
    return np.where(inner, pd, np.where(off <= hfov, pd / 2, 0.0))


def _near_all(index: MarkIndex, means, radii, max_range) -> np.ndarray:
    """The marks within ``radii[h]`` of any hypothesis, one index query per group of
    hypotheses within :data:`CELL_SHARE` of the range of each other."""
    if len(means) == 1:
        return index.near(means[0, 0], means[0, 1], float(radii[0]))
    cell = CELL_SHARE * max_range
    keys = np.floor(means[:, :2] / cell).astype(np.int64)
    found = []
    for key in np.unique(keys, axis=0):
        group = (keys == key).all(axis=1)
        centre = means[group, :2].mean(axis=0)
        reach = float(np.max(np.hypot(*(means[group, :2] - centre).T) + radii[group]))
        found.append(index.near(centre[0], centre[1], reach))
    return np.unique(np.concatenate(found))


def _empty(n_h, near, b=None, e=None, detect=None) -> FrameCandidates:
    k = len(near)
    z = np.zeros(0, dtype=np.int64)
    return FrameCandidates(
        marks=np.asarray(near, dtype=np.int64),
        bearing=np.zeros((n_h, k)) if b is None else b,
        elevation=np.zeros((n_h, k)) if e is None else e,
        detect=np.zeros((n_h, k)) if detect is None else detect,
        pair_h=z,
        pair_i=z,
        pair_k=z,
        dim=z,
        ranged=z,
        d2=np.zeros(0),
        a=np.zeros(0),
        b=np.zeros((0, 3)),
        m=np.zeros((0, 6)),
        h0=np.zeros((0, 3)),
        logdet_r=np.zeros(0),
        tried=(z, z, z, np.zeros(0)),
        starts=np.zeros(n_h + 1, dtype=np.int64),
    )
