"""Which mapped mark each detection is: joint compatibility over the whole frame (JCBB).

All of a frame's detections are associated together against the marks a pose estimate
predicts in view (Neira & Tardós 2001, joint compatibility branch and bound): the pose's error
is shared by every pairing, so two neighbours that each fit alone do not both fit a single
pose. A hypothesis pairs each detection with one mark of its target or with none, uses each
mark once, keeps the bearings' left-to-right order, and uses at most one of the detections
that are one object (:class:`~vislandmark.tracking.sightings.Sightings`). Hypotheses are scored by
their likelihood against "every detection false": each pairing earns its detection
probability and its joint Gaussian density over the false-detection density, and each mark
that should have been seen but was not costs ``log(1 - detection_probability)``. The search
keeps every jointly compatible hypothesis within one pairing of the largest, so that the caller
can tell a clear winner from an honest ambiguity.

:func:`associate` is the one-frame entry; :func:`joint_associations` the one the tracker uses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._stats import chi2_cdf, chi2_quantile
from .._validate import check_number, check_type
from ..pose.camera import Camera
from ..pose.geometry import DEFAULT_GATE, DEFAULT_SIGMA, Pose, predict_sightings, wrap_angle
from ..pose.index import MarkIndex
from ..pose.marks import Mark, MarkMap
from .candidates import FrameCandidates, frame_candidates
from .jcbb import FrameLists, JointAssociation, Search
from .score import false_log_density
from .sightings import Sightings
from .states import Reason, Why


@dataclass(frozen=True)
class AssociationModel:
    """The measurement and clutter model of association, with its defaults.

    Parameters
    ----------
    sigma : float
        Bearing noise, radians (:data:`~vislandmark.pose.DEFAULT_SIGMA`).
    sigma_elevation : float or None
        Elevation noise, radians; None: ``sigma``.
    gate : float
        The gate as a chi-square value for one degree of freedom (9.0: 3 sigma); for k
        measurements the quantile of the same probability with k degrees of freedom is used,
        alone and jointly.
    max_range : float
        Marks farther than this from the pose (metres) are not considered.
    visible_range : float
        Marks within this range (metres), facing the vehicle and inside the image by
        ``edge_margin``, are detected with ``detection_probability``: missing one costs
        ``log(1 - detection_probability)``. Beyond, the chance falls linearly to zero at
        ``max_range``; in the image's border strip it is halved.
    detection_probability : float
        Chance that a mark well in view is detected, in (0, 1).
    false_rate : float
        Expected false detections of one target in a frame, > 0.
    edge_margin : float
        Fraction of the image's width and height inside its border where a mark counts as
        visible.
    max_nodes : int
        Most search nodes for one frame; beyond, the search stops and says so.
    cross_rate : float
        Chance, per frame, that a mark in view also gives a find of another target at its
        place (a card read as another card), in [0, 1): a systematic error of the recognizer,
        far likelier there than ``false_rate`` spread over the image (see
        :func:`cross_find_gains`); 0 treats every unpaired detection as clutter.
    """

    sigma: float = DEFAULT_SIGMA
    sigma_elevation: float | None = None
    gate: float = DEFAULT_GATE
    max_range: float = 8.0
    visible_range: float = 4.5
    detection_probability: float = 0.7
    false_rate: float = 0.05
    edge_margin: float = 0.08
    max_nodes: int = 4000
    cross_rate: float = 0.3
    probability: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        sigma = check_number(self.sigma, "sigma")
        if sigma <= 0:
            raise ValueError(f"The parameter `sigma` must be positive (radians), got {sigma}")
        se = (
            sigma
            if self.sigma_elevation is None
            else check_number(self.sigma_elevation, "sigma_elevation")
        )
        if se <= 0:
            raise ValueError(f"The parameter `sigma_elevation` must be positive, got {se}")
        object.__setattr__(self, "sigma", sigma)
        object.__setattr__(self, "sigma_elevation", se)
        gate = check_number(self.gate, "gate", low=0.5, high=100.0)
        object.__setattr__(self, "gate", gate)
        object.__setattr__(self, "probability", min(chi2_cdf(gate, 1), 1 - 1e-12))
        check_number(self.max_range, "max_range", low=0.1)
        check_number(self.visible_range, "visible_range", low=0.0)
        check_number(self.detection_probability, "detection_probability", low=1e-3, high=0.999)
        check_number(self.false_rate, "false_rate", low=1e-6)
        check_number(self.edge_margin, "edge_margin", low=0.0, high=0.45)
        check_number(self.cross_rate, "cross_rate", low=0.0, high=0.999)

    def quantile(self, dof: int) -> float:
        """The gate for ``dof`` measurements (chi-square quantile of :attr:`probability`)."""
        return chi2_quantile(self.probability, dof)


@dataclass(frozen=True)
class JointResult:
    """The associations of one frame from one pose hypothesis, best first.

    Attributes
    ----------
    associations : tuple of JointAssociation
        Jointly compatible associations within one pairing of the largest, best score first;
        the empty association is always among them when nothing better exists.
    frame : FrameCandidates
        The frame's candidates, for the reasons.
    h : int
        Which hypothesis of ``frame`` this is.
    truncated : bool
        The search stopped at :attr:`AssociationModel.max_nodes`.
    """

    associations: tuple[JointAssociation, ...]
    frame: FrameCandidates
    h: int
    truncated: bool

    @property
    def best(self) -> JointAssociation:
        """The best-scoring association."""
        return self.associations[0]


def joint_associations(
    sightings: Sightings,
    index: MarkIndex,
    means,
    covs,
    camera: Camera,
    model: AssociationModel,
    recognized: frozenset | None = None,
    *,
    slack: int = 1,
    keep: int = 16,
) -> list[JointResult]:
    """Every jointly compatible association of a frame within ``slack`` pairings of the
    largest, scored, best first (at most ``keep``), for each pose hypothesis.

    Parameters
    ----------
    sightings : Sightings
    index : MarkIndex
    means : array_like, shape (H, 3) or (3,)
        The hypotheses' poses: x, y (metres), heading (radians).
    covs : array_like, shape (H, 3, 3) or (3, 3)
        Their covariances.
    camera : Camera
    model : AssociationModel
    recognized : frozenset of str, optional
        The targets the recognizer looks for (only their marks count as missed).
    slack : int, keyword only
        Associations with this many pairings fewer than the largest are kept too.
    keep : int, keyword only
        Most associations returned per hypothesis.

    Returns
    -------
    list of JointResult
        One per hypothesis, in their order.
    """
    means = np.asarray(means, dtype=float).reshape(-1, 3)
    covs = np.asarray(covs, dtype=float).reshape(-1, 3, 3)
    frame = frame_candidates(sightings, index, means, covs, camera, model, recognized)
    log_false = false_log_density(camera, model.false_rate, model.visible_range)
    lists = FrameLists(frame, sightings, log_false, model, covs)
    out = []
    for h in range(len(means)):
        search = Search(lists, h, slack)
        search.run()
        leaves = sorted(search.leaves, key=lambda x: -x.score)[:keep]
        out.append(JointResult(tuple(leaves), frame, h, search.truncated))
    return out


def cross_find_gains(
    sightings: Sightings, index: MarkIndex, mean, cov, camera: Camera, model: AssociationModel
) -> np.ndarray:
    """What each detection of a mapped target gains, left unpaired, from being possibly a find
    on a mapped mark of another target in view rather than only clutter.

    A recognizer that reads one card as another does so frame after frame at that card's
    place; against the clutter density ``false_rate / hfov`` (per radian), such a detection
    has the density ``cross_rate N(beta; beta_k, H_k P H_k' + sigma^2)`` of the best mark k of
    another target predicted inside the image and facing the pose (``mean``, ``cov``: x, y
    metres, heading radians). An association that leaves the detection unpaired adds
    max(0, log of their ratio).

    Returns
    -------
    ndarray, shape (N,)
        Per detection, natural log units (0 for a target the map lacks, or without
        ``cross_rate``).
    """
    out = np.zeros(len(sightings))
    codes = index.codes_of(sightings.targets)
    mean = np.asarray(mean, dtype=float)
    near = index.near(mean[0], mean[1], model.max_range)
    mapped = np.flatnonzero(codes >= 0)
    if model.cross_rate <= 0 or not len(mapped) or not len(near):
        return out
    hfov = camera.fov[0]
    b, _, hb, _, _, _ = predict_sightings(mean, index.xy[near], index.z[near], None)
    var = np.einsum("ki,ij,kj->k", hb, np.asarray(cov, dtype=float), hb) + model.sigma**2
    seen = (np.abs(wrap_angle(b - camera.pan)) <= 0.5 * hfov) & index.facing_from(
        near, mean[0], mean[1]
    )
    other = seen[None, :] & (index.target[near][None, :] != codes[mapped][:, None])
    nu = wrap_angle(sightings.bearing[mapped][:, None] - b[None, :])
    density = np.where(other, np.exp(-0.5 * nu**2 / var) / np.sqrt(2 * math.pi * var), 0.0)
    ratio = model.cross_rate * density.max(axis=1) / (model.false_rate / hfov)
    out[mapped] = np.log(np.maximum(ratio, 1.0))
    return out


AMBIGUITY = math.log(100.0)
"""A hypothesis within this of the best score (a likelihood ratio of 100) is an alternative."""


@dataclass(frozen=True)
class Association:
    """Which mapped mark one detection was associated with, or why none.

    Attributes
    ----------
    index : int
        The detection's index in the input.
    target : str
        Its target name.
    bearing : float
        Its bearing, radians, vehicle frame.
    mark : Mark or None
        The mark, or None when unassociated.
    mahalanobis2 : float
        Squared normalised innovation of this pairing alone (NaN without a mark).
    candidates : tuple of str
        Ids of every mark of this target that fits this detection alone.
    reason : str
        Empty when associated; otherwise why not.
    """

    index: int
    target: str
    bearing: float
    mark: Mark | None
    mahalanobis2: float
    candidates: tuple[str, ...]
    reason: str


def associate(
    detections,
    camera: Camera,
    mark_map: MarkMap | MarkIndex,
    pose: Pose,
    *,
    sigma: float = DEFAULT_SIGMA,
    gate: float = DEFAULT_GATE,
    model: AssociationModel | None = None,
) -> tuple[Association, ...]:
    """Associate one frame's detections with mapped marks jointly, from a pose estimate.

    The hypotheses of :func:`joint_associations` are ranked; a detection is associated with its
    mark in the best one unless another hypothesis within :data:`AMBIGUITY` of its score pairs
    it otherwise (then it is ambiguous, and left unassociated rather than guessed).

    Parameters
    ----------
    detections : sequence
        Objects with ``.target`` (str) and ``.center`` ((u, v) pixels), such as the
        recognizer's ``Detection``.
    camera : Camera
    mark_map : MarkMap or MarkIndex
    pose : Pose
        The estimate and its covariance.
    sigma : float, keyword only
        Bearing noise, radians.
    gate : float, keyword only
        Chi-square gate for one degree of freedom (see :class:`AssociationModel`).
    model : AssociationModel, keyword only
        Every parameter at once; overrides ``sigma`` and ``gate``.

    Returns
    -------
    tuple of Association
        One per detection, in input order.
    """
    check_type(camera, "camera", Camera)
    check_type(pose, "pose", Pose)
    index = (
        mark_map
        if isinstance(mark_map, MarkIndex)
        else MarkIndex(check_type(mark_map, "mark_map", (MarkMap, MarkIndex)))
    )
    model = AssociationModel(sigma=sigma, gate=gate) if model is None else model
    sightings = Sightings.from_detections(detections, camera)
    (result,) = joint_associations(sightings, index, pose.vector, pose.covariance, camera, model)
    chosen, reasons = settle(result, sightings, index)
    frame = result.frame
    out = []
    for i, target in enumerate(sightings.targets):
        k = chosen.get(i)
        fits = tuple(index.ids[m] for m in frame.fits(0, i))
        d2 = math.nan
        if k is not None:
            mine = (frame.pair_i == i) & (frame.marks[frame.pair_k] == k)
            d2 = float(frame.d2[mine][0])
        out.append(
            Association(
                i,
                target,
                float(sightings.bearing[i]),
                None if k is None else index.marks[k],
                d2,
                fits,
                reasons[i],
            )
        )
    return tuple(out)


def settle(result: JointResult, sightings: Sightings, index: MarkIndex):
    """The pairings every plausible hypothesis agrees on, and why each other detection is
    unpaired.

    Returns
    -------
    chosen : dict
        Mark index per detection paired alike by every hypothesis within :data:`AMBIGUITY`
        of the best.
    reasons : list of str
        Per detection: empty when paired, else why not.
    """
    best = result.best
    rivals = [h for h in result.associations if h.score >= best.score - AMBIGUITY]
    chosen = {}
    reasons = unpaired_reasons(best, result, sightings, index)
    for i, k in best.marks.items():
        others = {h.marks.get(i) for h in rivals}
        if others == {k}:
            chosen[i] = k
            continue
        ids = sorted(index.ids[m] for m in others if m is not None)
        owners = sorted({d for h in rivals for d, m in h.pairs if m == k})
        if len(owners) > 1 and len(others - {None}) <= 1:
            reasons[i] = Reason(
                Why.SHARED_MARK, f"detections {owners} all fit mark {index.ids[k]!r}"
            )
        else:
            reasons[i] = Reason(
                Why.AMBIGUOUS, f"ambiguous: marks {', '.join(map(repr, ids))} all fit"
            )
    for i in range(len(sightings)):
        if i in chosen or i in best.marks:
            continue
        others = sorted({index.ids[h.marks[i]] for h in rivals if i in h.marks})
        if others:
            reasons[i] = Reason(
                Why.AMBIGUOUS, f"ambiguous: marks {', '.join(map(repr, others))} all fit"
            )
    return chosen, reasons


def unpaired_reasons(
    association: JointAssociation, result: JointResult, sightings: Sightings, index: MarkIndex
) -> list[Reason]:
    """Why each detection the association leaves unpaired is unpaired (empty when paired)."""
    paired = association.marks
    frame, h = result.frame, result.h
    out = []
    for i, target in enumerate(sightings.targets):
        if i in paired:
            out.append(Reason(Why.USED))
            continue
        code = index.target_code(target)
        if code < 0:
            out.append(Reason(Why.OFF_MAP, f"target {target!r} is not on the map"))
            continue
        same = [d for d in paired if sightings.conflicts[i, d]]
        if same:
            out.append(
                Reason(Why.SAME_OBJECT, f"one object with detection {same[0]}, which is used")
            )
            continue
        if frame.fits(h, i):
            out.append(
                Reason(
                    Why.REFUSED,
                    "refused: it does not fit one pose with the frame's other detections",
                )
            )
            continue
        near = frame.nearest(h, i)
        if near is None:
            out.append(
                Reason(Why.NOT_IN_VIEW, f"no mark of target {target!r} is predicted in view")
            )
        else:
            k, d2 = near
            text = (
                f"no mark of target {target!r} within the gate (nearest {index.ids[k]!r} at "
                f"{math.sqrt(d2):.1f} sigma)"
            )
            out.append(Reason(Why.OUTSIDE_GATE, text))
    return out
