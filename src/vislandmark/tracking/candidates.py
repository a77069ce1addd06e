"""The marks each pose hypothesis predicts in view, and the pairings that fit alone.

For every hypothesis of a frame at once (arrays over hypotheses and marks), a mark near the
pose is predicted as a bearing and, with heights, an elevation
(:func:`~vislandmark.pose.geometry.predict_sightings`); a detection of its target is
compatible with it when the squared Mahalanobis distance of the innovation, with the pose's
covariance, the measurement noise and the mark's own uncertainty, is within the gate. Each
mark also gets its chance of being detected, for the score of the marks that were not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..pose.camera import Camera
from ..pose.geometry import predict_sightings, wrap_angle
from ..pose.index import MarkIndex
from .sightings import Sightings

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
        1 (bearing) or 2 (and elevation).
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
    r_bb = np.full(b.shape, model.sigma**2)
    r_ee = model.sigma_elevation**2 + (dz * index.z_std[near]) ** 2
    r_be = np.zeros(b.shape)
    if index.has_cov:
        mc = index.cov[near]
        jb, je = -hb[..., :2], -he[..., :2]
        r_bb = r_bb + np.einsum("hki,kij,hkj->hk", jb, mc, jb)
        r_ee = r_ee + np.einsum("hki,kij,hkj->hk", je, mc, je)
        r_be = np.einsum("hki,kij,hkj->hk", jb, mc, je)
    pb = np.einsum("hki,hij->hkj", hb, covs)
    pe = np.einsum("hki,hij->hkj", he, covs)
    s_bb = np.einsum("hki,hki->hk", pb, hb) + r_bb
    s_ee = np.einsum("hki,hki->hk", pe, he) + r_ee
    s_be = np.einsum("hki,hki->hk", pb, he) + r_be
    codes = index.codes_of(sightings.targets)
    match = codes[:, None] == index.target[near][None, :]
    th, ti, tk = np.nonzero(match[None, :, :] & keep[:, None, :])
    if len(th) == 0:
        return _empty(n_h, near, b, e, detect)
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
    ok = d2 <= np.where(has_e, model.quantile(2), model.quantile(1))
    sel = np.flatnonzero(ok)
    sel = sel[np.lexsort((d2[sel], ti[sel], th[sel]))]
    ph, pi, pk, pe_ = th[sel], ti[sel], tk[sel], has_e[sel]
    rb = r_bb[ph, pk]
    re_ = np.where(pe_, r_ee[ph, pk], 1.0)
    rx = np.where(pe_, r_be[ph, pk], 0.0)
    det_r = rb * re_ - rx * rx
    i00, i11, i01 = re_ / det_r, np.where(pe_, rb / det_r, 0.0), np.where(pe_, -rx / det_r, 0.0)
    hb_p = hb[ph, pk]
    he_p = np.where(pe_[:, None], he[ph, pk], 0.0)
    nb, ne = nu_b[sel], nu_e[sel]
    wb = i00 * nb + i01 * ne
    we = i01 * nb + i11 * ne
    a = nb * wb + ne * we
    bvec = hb_p * wb[:, None] + he_p * we[:, None]
    lower = ([0, 1, 1, 2, 2, 2], [0, 0, 1, 0, 1, 2])
    mfull = (
        i00[:, None, None] * hb_p[:, :, None] * hb_p[:, None, :]
        + i01[:, None, None]
        * (hb_p[:, :, None] * he_p[:, None, :] + he_p[:, :, None] * hb_p[:, None, :])
        + i11[:, None, None] * he_p[:, :, None] * he_p[:, None, :]
    )
    starts = np.searchsorted(ph, np.arange(n_h + 1))
    return FrameCandidates(
        marks=near,
        bearing=b,
        elevation=e,
        detect=detect,
        pair_h=ph,
        pair_i=pi,
        pair_k=pk,
        dim=np.where(pe_, 2, 1),
        d2=d2[sel],
        a=a,
        b=bvec,
        m=mfull[:, lower[0], lower[1]],
        h0=hb_p,
        logdet_r=np.log(np.where(pe_, det_r, rb)),
        tried=(th, ti, tk, d2),
        starts=starts,
    )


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
        d2=np.zeros(0),
        a=np.zeros(0),
        b=np.zeros((0, 3)),
        m=np.zeros((0, 6)),
        h0=np.zeros((0, 3)),
        logdet_r=np.zeros(0),
        tried=(z, z, z, np.zeros(0)),
        starts=np.zeros(n_h + 1, dtype=np.int64),
    )
