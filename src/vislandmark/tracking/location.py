"""One frame end to end: detections to bearings, marks and a pose.

:func:`locate` is one step of a :class:`~vislandmark.tracking.tracker.Tracker` without motion: with
a prior, the frame is associated jointly from it and updates it; without one, the frame's
triples and elevation pairs propose poses, each verified against every detection. Where
several poses fit equally (repeated marks), no pose is claimed: the location is ambiguous and
lists them.
"""

from __future__ import annotations

from dataclasses import dataclass

from .._validate import check_type
from ..pose.camera import Camera
from ..pose.geometry import DEFAULT_GATE, DEFAULT_SIGMA, Pose
from ..pose.marks import Mark, MarkMap
from .association import AssociationModel
from .integrity import DEFAULT_RISK
from .states import Why
from .tracker import Tracker

LISTED = 100
"""Most poses an ambiguous location lists, best first (its message says how many fit)."""


@dataclass(frozen=True)
class Location:
    """The outcome of :func:`locate` for one frame.

    Attributes
    ----------
    pose : Pose or None
        The pose, or None when the detections did not determine one (see ``message``).
    bearings : tuple of float
        Each detection's bearing, radians, vehicle frame.
    marks : tuple of (Mark or None)
        The mark each detection was associated with.
    status : tuple of str
        Per detection: ``"used"``, ``"rejected"`` (it fits a mark alone but not one pose with
        the others) or ``"unassociated"``.
    reasons : tuple of str
        Per detection: empty when used, otherwise why not.
    method : str
        ``"fix"`` (without a prior: the pose proposed from the frame's triples of detections or
        pairs with elevations, verified against every detection and refined), ``"update"``
        (the prior refined by the frame's detections), ``"ambiguous"`` (several poses fit:
        see ``hypotheses``) or ``"none"``.
    message : str
        Empty when a pose was found; otherwise why none.
    hypotheses : tuple of Pose
        The poses that fit, most probable first (one when ``pose`` is claimed).
    probabilities : tuple of float
        Their probabilities.
    count : int
        How many poses fit (``hypotheses`` lists at most :data:`LISTED` of them); 0 when none.
    why : Why
        The outcome's code: ``Why.USED`` with a pose, ``Why.AMBIGUOUS`` when several fit,
        otherwise why none (``NO_DETECTIONS``, ``NO_MAPPED_TARGET``, ``UNDETERMINED``, ...);
        ``message`` says it in words.
    protection_m : float or None
        With a pose: its protection radius, metres (:attr:`TrackRecord.protection_m`).
    """

    pose: Pose | None
    bearings: tuple[float, ...]
    marks: tuple[Mark | None, ...]
    status: tuple[str, ...]
    reasons: tuple[str, ...]
    method: str
    message: str = ""
    hypotheses: tuple[Pose, ...] = ()
    probabilities: tuple[float, ...] = ()
    count: int = 0
    why: Why = Why.NO_DETECTIONS
    protection_m: float | None = None

    @property
    def used(self) -> tuple[int, ...]:
        """Indexes of the detections the pose rests on."""
        return tuple(i for i, s in enumerate(self.status) if s == "used")

    @property
    def rejected(self) -> tuple[int, ...]:
        """Indexes of detections that fit a mark alone but not the pose."""
        return tuple(i for i, s in enumerate(self.status) if s == "rejected")

    @property
    def unassociated(self) -> tuple[int, ...]:
        """Indexes of detections with no mark."""
        return tuple(i for i, s in enumerate(self.status) if s == "unassociated")


def locate(
    detections,
    camera: Camera,
    mark_map: MarkMap,
    *,
    prior: Pose | None = None,
    sigma: float = DEFAULT_SIGMA,
    gate: float = DEFAULT_GATE,
    model: AssociationModel | None = None,
    confidence: float = 0.99,
    integrity_risk: float = DEFAULT_RISK,
) -> Location:
    """The vehicle pose from one frame's detections.

    Parameters
    ----------
    detections : sequence
        Objects with ``.target`` (str) and ``.center`` ((u, v) pixels), such as the
        recognizer's ``Detection``.
    camera : Camera
    mark_map : MarkMap
    prior : Pose, keyword only
        A pose estimate with its covariance: the frame is associated from it and refines it.
    sigma : float, keyword only
        Bearing noise, radians.
    gate : float, keyword only
        Association gate, chi-square for one degree of freedom.
    model : AssociationModel, keyword only
        Every association parameter at once; overrides ``sigma`` and ``gate``.
    confidence : float, keyword only
        The probability one pose must hold to be claimed.
    integrity_risk : float, keyword only
        The chance allowed beyond the pose's protection radius (``protection_m``).

    Returns
    -------
    Location
    """
    check_type(camera, "camera", Camera)
    check_type(mark_map, "mark_map", MarkMap)
    check_type(prior, "prior", Pose, optional=True)
    detections = tuple(detections)
    model = AssociationModel(sigma=sigma, gate=gate) if model is None else model
    tracker = Tracker(
        mark_map,
        camera,
        prior=prior,
        model=model,
        confidence=confidence,
        confirm_frames=0,
        listed=LISTED,
        integrity_risk=integrity_risk,
    )
    rec = tracker.step(detections, 0.0)
    if not detections:
        return Location(None, (), (), (), (), "none", "no detections")
    return _location(rec, "fix" if prior is None else "update")


def _location(rec, method: str) -> Location:
    """The :class:`Location` of the record of one frame; ``method`` when it claims a pose."""
    status = tuple(
        "used" if m is not None else "rejected" if why.code is Why.REFUSED else "unassociated"
        for m, why in zip(rec.marks, rec.reasons)
    )
    if rec.pose is not None:
        return Location(
            rec.pose,
            rec.bearings,
            rec.marks,
            status,
            rec.reasons,
            method,
            "",
            rec.hypotheses,
            rec.probabilities,
            len(rec.hypotheses),
            Why.USED,
            rec.protection_m,
        )
    ambiguous = rec.state == "ambiguous"
    fit = rec.poses_fit
    reason = next((r for r in rec.reasons if r), None)
    message = "no pose" if reason is None else str(reason)
    why = Why.UNDETERMINED if reason is None else reason.code
    if ambiguous:
        message, why = f"ambiguous: {fit} poses fit the detections", Why.AMBIGUOUS
    return Location(
        None,
        rec.bearings,
        (None,) * len(rec.marks),
        tuple("unassociated" if s == "used" else s for s in status),
        rec.reasons,
        "ambiguous" if ambiguous else "none",
        message,
        rec.hypotheses,
        rec.probabilities,
        fit,
        why,
    )
