"""Poses to start or relocalise from: hypothesise from a few sightings, verify against the rest.

Without a pose estimate, the marks a frame shows could be any marks of their targets. Rather
than trying every assignment, small sets of sightings propose poses in closed form, and each
proposal is verified by associating the whole frame from it
(:func:`~vislandmark.tracking.association.joint_associations`):

- three detections and three marks of their targets that can be in view together: ToTal's
  closed form (:func:`~vislandmark.pose.solvers.total_many`), for every such triple at once;
- two detections with elevations, when the camera's mount height and the marks' heights are
  known: each elevation gives its mark's range, so the two marks' positions relative to the
  vehicle are known, and their pair on the map (at the same separation) gives the pose;

Pairs and triples of marks come from the map's index (marks within :data:`AssociationModel.
visible_range` of each other), so the cost grows with the marks near each other, not with
permutations of the map.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..pose.camera import Camera
from ..pose.geometry import Pose, predict_bearings, wrap_angle
from ..pose.index import MarkIndex
from ..pose.solvers import total_many
from .association import AssociationModel
from .candidates import detection_chance
from .filter import Measurements, PoseFilter
from .score import false_log_density, miss_score, pairing_gain
from .sightings import Sightings, mark_ranges, paired_measurements

MAX_PROPOSALS = 400
"""Most proposals one frame verifies; beyond, the frame is too ambiguous to start from."""

BIRTH_STD = (2.0, math.radians(20.0))
"""Position (metres) and heading (radians) uncertainty a verified proposal is refined from: wide,
so that the pose born rests on the frame's sightings rather than on the proposal made of
some of them."""

MIN_RANGE = 0.3
"""Ranges below this (metres) are refused in proposals."""

SCREEN_MARGIN = math.log(1e3)
"""Proposals screened this far below the best are not verified."""

SCREEN_STD = (0.1, math.radians(1.5))
"""Position (metres) and heading (radians) uncertainty of a proposal in :func:`screen`: a
proposal solves some of the frame's sightings exactly, so it is off by their noise, and a
looser one would pair two detections with one mark."""


SAME_PROPOSAL = (0.05, math.radians(1.0))
"""Proposals within this of each other (metres, radians: one grid cell) are one."""

SEPARATION_SLACK = 0.05
"""What the distance between two marks ranged by their elevations may differ from the map's
beyond three of its standard deviations, metres (the marks' own placement)."""

PAIR_TURN_STD = math.radians(10.0)
"""The largest heading uncertainty, radians, of a pose registered on two ranged marks: the
two ranges' noise over the marks' separation. Two marks close together, far off, turn the pair
by tens of degrees within their ranges' noise and put the vehicle metres away."""

MAX_DETECTION_TRIPLES = 10
"""Most triples of detections a frame proposes poses from (all of them up to five
detections); of more, the most spread."""

CELL_REACH = 1.75
"""The marks screened for a cell of proposals lie within this many ``max_range`` of its
centre: the cell's half-diagonal (0.71) and the range itself, rounded up."""


class TooAmbiguous(ValueError):
    """More poses fit a frame than can be followed."""


@dataclass(frozen=True)
class Verified:
    """A proposal that the whole frame supports.

    Attributes
    ----------
    pose : ndarray, shape (3,)
        The proposal.
    pairs : tuple of (int, int)
        (detection, mark index) of its likeliest association.
    score : float
        Its screened score (:func:`screen`).
    weakest : float
        What its least likely pairing adds to the score: without that pairing (the detection
        false), the association scores this much less.
    """

    pose: np.ndarray
    pairs: tuple[tuple[int, int], ...]
    score: float
    weakest: float


def propose(
    sightings: Sightings,
    index: MarkIndex,
    camera: Camera,
    model: AssociationModel,
) -> np.ndarray:
    """Poses proposed by the frame's triples, elevation pairs and pairs of measured ranges.

    Parameters
    ----------
    sightings : Sightings
    index : MarkIndex
    camera : Camera
    model : AssociationModel

    Returns
    -------
    ndarray, shape (P, 3)
        x, y (metres), heading (radians) of each proposal.
    """
    out = [np.zeros((0, 3))]
    on_map = [i for i, t in enumerate(sightings.targets) if index.target_code(t) >= 0]
    if len(on_map) >= 3:
        out += _triples(sightings, index, on_map, model)
    if camera.mount_height is not None and len(on_map) >= 2:
        out += _elevation_pairs(sightings, index, on_map, camera.mount_height, model)
    ranged = [i for i in on_map if np.isfinite(sightings.range[i])]
    if len(ranged) >= 2:
        out += _range_pairs(sightings, index, ranged, model)
    return np.concatenate(out)


def verify(
    proposals: np.ndarray,
    sightings: Sightings,
    index: MarkIndex,
    camera: Camera,
    model: AssociationModel,
    recognized: frozenset | None = None,
    *,
    min_pairs: int = 2,
    limit: int = 16,
) -> list[Verified]:
    """The proposals the whole frame supports, one per distinct association, best first.

    Proposals at one pose (within 5 cm and 1°) count once; all are scored together by
    :func:`screen`, each detection paired with its likeliest mark; those within
    :data:`SCREEN_MARGIN` of the best that pair at least ``min_pairs`` detections (one mark
    per detection, one detection per mark, one of each object) are kept, one per
    association.

    Raises
    ------
    TooAmbiguous
        More than ``limit`` associations are kept: following only some could leave the true
        one out.
    """
    poses = np.asarray(proposals, dtype=float).reshape(-1, 3)
    if not len(poses):
        return []
    cell_xy, cell_turn = SAME_PROPOSAL
    key = np.column_stack([np.round(poses[:, :2] / cell_xy), np.round(poses[:, 2] / cell_turn)])
    _, first = np.unique(key, axis=0, return_index=True)
    poses = poses[np.sort(first)]
    scores, marks, gains = screen(poses, sightings, index, camera, model, recognized)
    order = np.argsort(-scores)
    order = order[scores[order] >= scores[order[0]] - SCREEN_MARGIN]
    best: dict[tuple, Verified] = {}
    for k in order:
        pairs = _greedy_pairs(marks[k], gains[k], sightings.conflicts)
        if len(pairs) < min_pairs or pairs in best:
            continue
        weakest = float(min(gains[k][d] for d, _ in pairs))
        best[pairs] = Verified(poses[k], pairs, float(scores[k]), weakest)
        if len(best) > limit:
            raise TooAmbiguous(f"more than {limit} poses fit the frame")
    return sorted(best.values(), key=lambda v: -v.score)


def refine(
    pose,
    pairs,
    sightings: Sightings,
    index: MarkIndex,
    camera: Camera,
    model: AssociationModel,
) -> Pose | None:
    """The pose that best fits a verified association's sightings, from the proposal.

    The iterated update of :meth:`PoseFilter.update_many` (Gauss-Newton with step halving on
    the pairs' bearings, elevations and ranges) from a wide prior (:data:`BIRTH_STD`) about the
    proposal, so that a direction the sightings leave open keeps that width rather than a
    guess.

    Returns
    -------
    Pose or None
        With the covariance of the fit (the filter's: a hypothesis born from it considers
        the shared errors of the frames after its birth); None when the fit fails its residual test
        (chi-square at the gate's probability): the association does not hold.
    """
    cov = np.diag([BIRTH_STD[0] ** 2, BIRTH_STD[0] ** 2, BIRTH_STD[1] ** 2])
    f = PoseFilter(Pose(*pose, cov), gate=model.gate)
    measured = paired_measurements(pairs, sightings, index, camera, model)
    f.update_many(**measured)
    rows = Measurements.of(**measured)
    pred, _, _ = rows.at(f.mean)
    cost = float(np.sum((rows.residual(pred) / rows.sigmas()) ** 2))
    n_data = len(rows.all)
    if n_data > 3 and cost > model.quantile(n_data - 3):
        return None
    return Pose(*f.mean, f.pose_covariance)


def _greedy_pairs(marks, gains, conflicts) -> tuple[tuple[int, int], ...]:
    """Each detection's likeliest mark, best gain first, skipping a mark already taken and a
    detection that is one object with one already paired."""
    chosen: list[tuple[int, int]] = []
    for i in np.argsort(-gains):
        if gains[i] <= 0 or marks[i] < 0:
            break
        if any(m == marks[i] or conflicts[i, d] for d, m in chosen):
            continue
        chosen.append((int(i), int(marks[i])))
    return tuple(sorted(chosen))


def screen(
    poses: np.ndarray,
    sightings: Sightings,
    index: MarkIndex,
    camera: Camera,
    model: AssociationModel,
    recognized: frozenset | None = None,
) -> np.ndarray:
    """A quick score of many poses at once: the association's score with each detection
    paired alone with its likeliest mark (or none), for :func:`verify` to choose from.

    Parameters
    ----------
    poses : ndarray, shape (P, 3)

    Returns
    -------
    scores : ndarray, shape (P,)
        Log-likelihoods against every detection false (see
        :mod:`~vislandmark.tracking.association`), pairings taken independently.
    marks : ndarray of int, shape (P, N)
        Each detection's likeliest mark (index into the :class:`MarkIndex`), -1 for none.
    gains : ndarray, shape (P, N)
        What pairing it with that mark adds to the score (at most 0 where it is better
        unpaired).
    """
    recognized = frozenset(sightings.targets) if recognized is None else recognized
    out = np.zeros(len(poses))
    n = len(sightings)
    marks = np.full((len(poses), n), -1, dtype=np.int64)
    gains = np.zeros((len(poses), n))
    codes = index.codes_of(sightings.targets)
    std, hstd = SCREEN_STD
    log_false = false_log_density(camera, model.false_rate, model.visible_range)
    cells = np.floor(poses[:, :2] / model.max_range).astype(np.int64)
    for cell in np.unique(cells, axis=0):
        group = np.flatnonzero((cells == cell).all(axis=1))
        centre = (cell + 0.5) * model.max_range
        near = index.near(centre[0], centre[1], model.max_range * CELL_REACH)
        if len(near) == 0:
            continue
        p = poses[group]
        dx = index.xy[near, 0][None, :] - p[:, 0, None]
        dy = index.xy[near, 1][None, :] - p[:, 1, None]
        rho = np.maximum(np.hypot(dx, dy), 1e-6)
        b = predict_bearings(p[:, None, :], index.xy[near])
        if camera.mount_height is not None:
            dz = index.z[near][None, :] - camera.mount_height
            e = np.arctan2(dz, rho)
        else:
            dz = np.full(rho.shape, np.nan)
            e = np.full(rho.shape, np.nan)
        facing = index.facing_from(near, p[:, :1], p[:, 1:2])
        pd = detection_chance(camera, index, near, b, e, rho, model, recognized) * facing
        score = miss_score(pd, axis=1)
        var_b = model.sigma**2 + (std / rho) ** 2 + hstd**2
        var_e = model.sigma_elevation**2 + (std * np.nan_to_num(dz) / rho**2) ** 2
        mapped = np.flatnonzero(codes >= 0)
        if len(mapped) == 0:
            out[group] = score
            continue
        ranges = mark_ranges(sightings, index, mapped[:, None], near[None, :])
        gain = _screen_gains(sightings, mapped, ranges, (b, e, rho), (var_b, var_e, std**2))
        rows, ranged = gain[1] + 1, gain[3]
        gain = pairing_gain(pd[:, None, :], rows, gain[2], log_false, ranged) - 0.5 * gain[0]
        gain = np.where(_pairable(codes[mapped], index.target[near], pd), gain, -np.inf)
        k = np.argmax(gain, axis=2)
        top = np.take_along_axis(gain, k[..., None], axis=2)[..., 0]
        score += np.maximum(top, 0.0).sum(axis=1)
        rows = group[:, None]
        marks[rows, mapped] = np.where(np.isfinite(top), near[k], -1)
        gains[rows, mapped] = np.where(np.isfinite(top), top, 0.0)
        out[group] = score
    return out, marks, gains


def _pairable(codes, mark_targets, pd) -> np.ndarray:
    """(P, N, K): whether detection n may pair mark k from pose p: the same target, and a
    chance of being detected."""
    return (codes[:, None] == mark_targets[None, :])[None, :, :] & (pd > 0)[:, None, :]


def _screen_gains(sightings, mapped, ranges, predicted, variances):
    """The screen's (d2, rows beyond the bearing, log det R, range rows) of every mapped
    detection against every mark from every pose: arrays (P, N, K) for the detections
    ``mapped``, from their measured ranges to each mark with their sigmas ((N, K), metres,
    NaN where none), the predicted bearings, elevations and ranges (P, K) and their variances
    (the bearings' and elevations' (P, K), the ranges' spread from the pose alone, m^2)."""
    b, e, rho = predicted
    var_b, var_e, var_pose = variances
    nu_b = wrap_angle(sightings.bearing[mapped][None, :, None] - b[:, None, :])
    d2 = nu_b**2 / var_b[:, None, :]
    logdet = np.broadcast_to(np.log(var_b)[:, None, :], d2.shape)
    elev = sightings.elevation[mapped]
    has = np.isfinite(elev)[None, :, None] & np.isfinite(e)[:, None, :]
    dim = has.astype(np.int64)
    if has.any():
        nu_e = np.where(has, elev[None, :, None] - np.nan_to_num(e)[:, None, :], 0.0)
        d2 = d2 + np.where(has, nu_e**2 / var_e[:, None, :], 0.0)
        logdet = logdet + np.where(has, np.log(var_e)[:, None, :], 0.0)
    measured, sigma = ranges
    ranged = np.isfinite(measured)
    on = np.zeros((1, len(mapped), 1), dtype=np.int64)
    if ranged.any():
        var_r = np.nan_to_num(sigma, nan=1.0)[None] ** 2 + var_pose
        nu_r = np.nan_to_num(measured)[None] - rho[:, None, :]
        on = ranged[None].astype(np.int64)
        d2 = d2 + np.where(on, nu_r**2 / var_r, 0.0)
        logdet = logdet + np.where(on, np.log(var_r), 0.0)
        dim = dim + on
    return d2, dim, logdet, on


def _triples(sightings, index, on_map, model) -> list[np.ndarray]:
    """ToTal on triples of detections (left to right: every one, or the
    :data:`MAX_DETECTION_TRIPLES` most spread of many) and of marks in view together."""
    b = sightings.bearing
    pairs = index.pairs_within(model.visible_range)
    if len(pairs) == 0:
        return []
    out = []
    for i, j, k in _detection_triples(sightings, on_map):
        triples = _mark_triples(index, pairs, sightings.targets, (i, j, k), model.visible_range)
        if len(triples) == 0:
            continue
        bb = np.broadcast_to(b[[i, j, k]], (len(triples), 3))
        x, y, ok = total_many(bb, index.xy[triples])
        if not ok.any():
            continue
        triples, x, y, bb = triples[ok], x[ok], y[ok], bb[ok]
        world = np.arctan2(index.xy[triples, 1] - y[:, None], index.xy[triples, 0] - x[:, None])
        heading = np.angle(np.sum(np.exp(1j * (world - bb)), axis=1))
        residual = np.abs(wrap_angle(world - heading[:, None] - bb)).max(axis=1)
        rho = np.hypot(index.xy[triples, 0] - x[:, None], index.xy[triples, 1] - y[:, None])
        keep = (residual < 1e-6) & (rho.max(axis=1) <= model.max_range)
        keep &= rho.min(axis=1) >= MIN_RANGE
        keep &= index.facing_from(triples, np.asarray(x)[:, None], np.asarray(y)[:, None]).all(
            axis=1
        )
        out.append(np.column_stack([x, y, heading])[keep])
    return out


def _detection_triples(sightings, on_map) -> list[tuple[int, int, int]]:
    """The triples of detections (left to right, none two of one object) to propose from:
    all of them, or of many the :data:`MAX_DETECTION_TRIPLES` whose bearings are most spread
    (the least gap between neighbours largest: the best-conditioned resections)."""
    b = sightings.bearing
    dets = sorted(on_map, key=lambda i: -b[i])
    conflicts = sightings.conflicts
    triples = [
        (i, j, k)
        for ii, i in enumerate(dets)
        for jj, j in enumerate(dets[ii + 1 :], ii + 1)
        for k in dets[jj + 1 :]
        if not (conflicts[i, j] or conflicts[j, k] or conflicts[i, k])
    ]
    if len(triples) <= MAX_DETECTION_TRIPLES:
        return triples
    spread = [min(b[i] - b[j], b[j] - b[k]) for i, j, k in triples]
    best = np.argsort(-np.asarray(spread), kind="stable")[:MAX_DETECTION_TRIPLES]
    return [triples[t] for t in sorted(best)]


def _mark_triples(index, pairs, targets, dets, radius) -> np.ndarray:
    """Mark triples (a, b, c), shape (T, 3), of the detections' targets, pairwise within
    ``radius`` metres (``pairs``: every pair within it, sorted by its first mark)."""
    codes = [index.target_code(targets[d]) for d in dets]
    t0, t1 = index.target[pairs[:, 0]], index.target[pairs[:, 1]]
    first = pairs[(t0 == codes[0]) & (t1 == codes[1])]
    third = pairs[(t0 == codes[0]) & (t1 == codes[2])]
    if len(first) == 0 or len(third) == 0:
        return np.zeros((0, 3), np.int64)
    starts = np.searchsorted(third[:, 0], first[:, 0], "left")
    counts = np.searchsorted(third[:, 0], first[:, 0], "right") - starts
    rep = np.repeat(np.arange(len(first)), counts)
    offsets = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
    tri = np.column_stack([first[rep, 0], first[rep, 1], third[starts[rep] + offsets, 1]])
    tri = tri[tri[:, 1] != tri[:, 2]]
    d_bc = index.xy[tri[:, 1]] - index.xy[tri[:, 2]]
    return tri[np.einsum("ij,ij->i", d_bc, d_bc) <= radius * radius]


def _elevation_pairs(sightings, index, on_map, camera_height, model) -> list[np.ndarray]:
    """Registration of two detections whose elevations give their marks' ranges."""
    z, e = index.z, sightings.elevation

    def ranges_of(i, j, sel):
        dz_a, dz_b = z[sel[:, 0]] - camera_height, z[sel[:, 1]] - camera_height
        rho_a = _range_from_elevation(dz_a, e[i], model)
        rho_b = _range_from_elevation(dz_b, e[j], model)
        sa = rho_a**2 * model.sigma_elevation / np.abs(dz_a)
        sb = rho_b**2 * model.sigma_elevation / np.abs(dz_b)
        return rho_a, rho_b, sa, sb

    seen = [i for i in on_map if np.isfinite(e[i])]
    return _pair_registrations(sightings, index, seen, model, ranges_of)


def _range_pairs(sightings, index, ranged, model) -> list[np.ndarray]:
    """Registration of two detections with measured ranges (:attr:`Sightings.range`, to each
    mark: :func:`~vislandmark.tracking.sightings.mark_ranges`)."""

    def ranges_of(i, j, sel):
        rho_a, sa = mark_ranges(sightings, index, i, sel[:, 0])
        rho_b, sb = mark_ranges(sightings, index, j, sel[:, 1])
        return rho_a, rho_b, sa, sb

    return _pair_registrations(sightings, index, ranged, model, ranges_of, PAIR_TURN_STD)


def _pair_registrations(
    sightings, index, dets, model, ranges_of, max_turn=math.inf
) -> list[np.ndarray]:
    """Poses that put every two detections of ``dets`` on a pair of marks of their targets
    within the visible range, where the separation their ranges give is the marks' within 3
    sigma and the ranges' noise turns the pair by at most ``max_turn`` (radians);
    ``ranges_of(i, j, sel)`` gives detections i's and j's ranges to the marks of each pair
    ``sel`` (K, 2) and their sigmas, metres (NaN where none)."""
    pairs = index.pairs_within(model.visible_range)
    if len(pairs) == 0:
        return []
    b = sightings.bearing
    out = []
    for ii, i in enumerate(dets):
        for j in dets[ii + 1 :]:
            if sightings.conflicts[i, j]:
                continue
            ci = index.target_code(sightings.targets[i])
            cj = index.target_code(sightings.targets[j])
            sel = pairs[(index.target[pairs[:, 0]] == ci) & (index.target[pairs[:, 1]] == cj)]
            if len(sel) == 0:
                continue
            rho_a, rho_b, sa, sb = ranges_of(i, j, sel)
            good = np.isfinite(rho_a) & np.isfinite(rho_b)
            if not good.any():
                continue
            sel, rho_a, rho_b, sa, sb = (v[good] for v in (sel, rho_a, rho_b, sa, sb))
            ra = rho_a[:, None] * np.array([math.cos(b[i]), math.sin(b[i])])
            rb = rho_b[:, None] * np.array([math.cos(b[j]), math.sin(b[j])])
            poses, sep_err = _register(ra, rb, index.xy[sel[:, 0]], index.xy[sel[:, 1]])
            spread = np.hypot(sa, sb)
            separation = np.hypot(*(index.xy[sel[:, 1]] - index.xy[sel[:, 0]]).T)
            keep = sep_err <= 3 * spread + SEPARATION_SLACK
            keep &= spread <= max_turn * separation
            keep &= index.facing_from(sel, poses[:, :1], poses[:, 1:2]).all(axis=1)
            out.append(poses[keep])
    return out


def _range_from_elevation(dz: np.ndarray, elevation: float, model) -> np.ndarray:
    """Horizontal ranges rho = dz / tan(eps), metres; NaN where the elevation carries no range
    (its sign disagrees, or the range's error would exceed half of it)."""
    t = math.tan(elevation)
    with np.errstate(divide="ignore", invalid="ignore"):
        rho = dz / t
    err = rho**2 * model.sigma_elevation / np.maximum(np.abs(dz), 1e-9)
    bad = ~(rho >= MIN_RANGE) | (rho > model.max_range) | (err > 0.5 * rho)
    return np.where(bad, np.nan, rho)


def _register(ra, rb, a, b) -> tuple[np.ndarray, np.ndarray]:
    """Poses that put vehicle-frame points ``ra``, ``rb`` (K, 2) on map points ``a``, ``b``:
    (poses (K, 3), the difference of the two separations, metres)."""
    d_rel = rb - ra
    d_map = b - a
    heading = np.arctan2(d_map[:, 1], d_map[:, 0]) - np.arctan2(d_rel[:, 1], d_rel[:, 0])
    c, s = np.cos(heading), np.sin(heading)
    mid_rel = (ra + rb) / 2
    mid_map = (a + b) / 2
    x = mid_map[:, 0] - (c * mid_rel[:, 0] - s * mid_rel[:, 1])
    y = mid_map[:, 1] - (s * mid_rel[:, 0] + c * mid_rel[:, 1])
    err = np.abs(np.hypot(*d_rel.T) - np.hypot(*d_map.T))
    return np.column_stack([x, y, wrap_angle(heading)]), err
