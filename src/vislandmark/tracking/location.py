"""One frame end to end: detections to bearings, marks and a pose.

:func:`locate` is one step of a :class:`~vislandmark.tracking.tracker.Tracker` without motion: with
a prior, the frame is associated jointly from it and updates it; without one, the frame's
triples and elevation pairs propose poses, each verified against every detection. Where
several poses fit equally (repeated marks), no pose is claimed: the location is ambiguous and
lists them. With the targets' sizes, each detection carries its range from its apparent size;
where the bearings do not fix a pose, two or more detections with ranges do, or one with the
heading known (:mod:`vislandmark.pose.range_fix`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np

from .._validate import check_number, check_type
from ..pose.apparent import apparent_ranges, detection_extents
from ..pose.camera import Camera
from ..pose.geometry import DEFAULT_GATE, DEFAULT_SIGMA, Pose, wrap_angle
from ..pose.marks import Mark, MarkMap
from ..pose.range_fix import MAX_ASSIGNMENTS, heading_fix, range_fixes
from .association import AssociationModel
from .integrity import DEFAULT_RISK
from .sightings import Sightings
from .states import Reason, Why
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
        With a pose: its protection radius, metres (:attr:`TrackRecord.protection_m`); None
        for a fix from ranges (not computed).
    ranges, range_sigmas : tuple of float
        Per detection: its range from its apparent size and that range's noise, metres (to
        the mark it was used as, with that mark's size; otherwise with its target's); NaN
        where not measured; empty without ``sizes``.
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
    ranges: tuple[float, ...] = ()
    range_sigmas: tuple[float, ...] = ()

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
    sizes: Mapping[str, tuple[float, float]] | None = None,
    heading: tuple[float, float] | None = None,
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
    sizes : mapping, keyword only
        Target name -> (width, height), metres, the extent its detections span
        (:func:`~vislandmark.tracking.sightings.target_sizes`; a map mark's own ``size``
        overrides its target's): each detection's range from its apparent size
        (``Location.ranges``). Where the bearings fix no pose, two or more detections with
        ranges fix one (``resect`` with each range's own noise); None: no ranges.
    heading : (float, float), keyword only
        The vehicle's heading and its standard deviation, radians, when known (a compass,
        the last pose): with ``sizes``, one detection with a range fixes the pose, and a
        fix from ranges must agree with it within 3 sigma.

    Returns
    -------
    Location
    """
    check_type(camera, "camera", Camera)
    check_type(mark_map, "mark_map", MarkMap)
    check_type(prior, "prior", Pose, optional=True)
    heading = _checked_heading(heading)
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
    location = _location(rec, "fix" if prior is None else "update")
    if sizes is None:
        return location
    sightings = Sightings.from_detections(detections, camera, sizes=sizes)
    ranged = _Ranged(detections, sightings, camera, mark_map, sizes)
    location = replace(location, **ranged.of_location(location))
    if location.pose is not None or location.method == "ambiguous":
        return location
    return _ranged_fix(location, ranged, model.sigma, heading)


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


def _checked_heading(heading) -> tuple[float, float] | None:
    """``heading`` as (radians, std radians), checked; None stays None."""
    if heading is None:
        return None
    try:
        value, std = heading
    except (TypeError, ValueError):
        raise TypeError(
            f"The parameter `heading` must be (heading, std) in radians, got {heading!r}"
        ) from None
    std = check_number(std, "heading std")
    if std <= 0:
        raise ValueError(f"The parameter `heading` must have a positive std (radians), got {std}")
    return check_number(value, "heading"), std


class _Ranged:
    """The ranges of one frame's detections: to each mark of their target (with its size and
    height), and, for the detections not used, with the target's size."""

    def __init__(self, detections, sightings, camera, mark_map, sizes) -> None:
        self.sightings = sightings
        boxed = [i for i, d in enumerate(detections) if getattr(d, "box", None) is not None]
        row = {i: k for k, i in enumerate(boxed)}
        pairs = [
            (i, m)
            for i, t in enumerate(sightings.targets)
            for m in mark_map.of_target(t)
            if i in row and (m.size is not None or t in sizes)
        ]
        self.pairs = pairs
        self.range = self.sigma = np.zeros(0)
        if not pairs:
            return
        extents, lines = detection_extents([detections[i] for i in boxed])
        index = np.array([row[i] for i, _ in pairs], dtype=int)
        size = np.array([m.size or sizes[m.target] for _, m in pairs], dtype=float).reshape(-1, 2)
        height = np.array([np.nan if m.height is None else m.height for _, m in pairs])
        found = apparent_ranges(
            extents[index], size, camera, whole_lines=lines[index], heights=height
        )
        self.range, self.sigma = found.range, found.sigma

    def of_mark(self, i: int, mark: Mark) -> tuple[float, float]:
        """Detection ``i``'s range to ``mark`` and its sigma, metres (NaN when none)."""
        k = next((k for k, (j, m) in enumerate(self.pairs) if j == i and m.id == mark.id), None)
        return (math.nan, math.nan) if k is None else (self.range[k], self.sigma[k])

    def of_location(self, location: Location) -> dict:
        """``ranges`` and ``range_sigmas`` of the location: to the mark each detection was
        used as, or with its target's size."""
        ranges, sigmas = [], []
        for i, mark in enumerate(location.marks):
            r, s = self.sightings.range[i], self.sightings.range_sigma[i]
            if mark is not None:
                r, s = self.of_mark(i, mark)
            ranges.append(float(r))
            sigmas.append(float(s))
        return {"ranges": tuple(ranges), "range_sigmas": tuple(sigmas)}

    def candidates(self) -> dict[int, list[tuple[Mark, float, float]]]:
        """Detection -> its marks with a range, each with the range (metres) and its noise
        as a fraction of it; one detection of each object (the best, first)."""
        out: dict[int, list] = {}
        for (i, m), r, s in zip(self.pairs, self.range, self.sigma):
            if np.isfinite(r) and not any(self.sightings.conflicts[i, j] for j in out if j != i):
                out.setdefault(i, []).append((m, float(r), float(s / r)))
        return out


def _ranged_fix(location: Location, ranged: _Ranged, sigma: float, heading) -> Location:
    """The location fixed by the detections' ranges (and ``heading``), or ``location`` when
    they fit no pose."""
    candidates = ranged.candidates()
    order = sorted(candidates)
    bearings = [location.bearings[i] for i in order]
    fits: list[tuple[Pose, tuple[Mark, ...]]] = []
    if len(order) >= 2 and math.prod(len(candidates[i]) for i in order) <= MAX_ASSIGNMENTS:
        fits = range_fixes(bearings, [candidates[i] for i in order], sigma=sigma)
        if heading is not None:
            fits = [f for f in fits if _agrees(f[0], heading)]
    elif len(order) == 1 and heading is not None:
        (i,) = order
        fits = [
            (heading_fix(bearings[0], r, f * r, m, *heading, sigma=sigma), (m,))
            for m, r, f in candidates[i]
            if m.faces(*_seen_from(m, r, bearings[0], heading[0]))
        ]
    if not fits:
        return location
    return _fixed(location, ranged, order, fits)


def _agrees(pose: Pose, heading: tuple[float, float]) -> bool:
    """Whether ``pose``'s heading lies within 3 sigma of the known ``heading``."""
    spread = math.hypot(pose.std[2], heading[1])
    return abs(wrap_angle(pose.heading - heading[0])) <= 3.0 * spread


def _seen_from(mark: Mark, rng: float, bearing: float, heading: float) -> tuple[float, float]:
    """The position from which ``mark`` is seen at ``rng`` and ``bearing`` with ``heading``."""
    psi = heading + bearing
    return mark.x - rng * math.cos(psi), mark.y - rng * math.sin(psi)


def _fixed(location: Location, ranged: _Ranged, order, fits) -> Location:
    """The location of the poses ``fits`` (pose, marks of ``order``'s detections): the pose
    when one fits, otherwise ambiguous among them."""
    chi2 = np.array([f[0].chi2 for f in fits])
    weights = np.exp(-0.5 * (chi2 - chi2.min()))
    weights /= weights.sum()
    poses = tuple(f[0] for f in fits[:LISTED])
    probabilities = tuple(float(w) for w in weights[:LISTED])
    if len(fits) > 1:
        return replace(
            location,
            method="ambiguous",
            message=f"ambiguous: {len(fits)} poses fit the detections and their ranges",
            hypotheses=poses,
            probabilities=probabilities,
            count=len(fits),
            why=Why.AMBIGUOUS,
        )
    pose, marks = fits[0]
    used = dict(zip(order, marks))
    out_marks = tuple(used.get(i) for i in range(len(location.status)))
    status = tuple("used" if i in used else s for i, s in enumerate(location.status))
    reasons = tuple(Reason(Why.USED) if i in used else r for i, r in enumerate(location.reasons))
    located = replace(
        location,
        pose=pose,
        marks=out_marks,
        status=status,
        reasons=reasons,
        method="fix",
        message="",
        hypotheses=(pose,),
        probabilities=(1.0,),
        count=1,
        why=Why.USED,
        protection_m=None,
    )
    return replace(located, **ranged.of_location(located))
