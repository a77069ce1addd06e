"""What the tracker says of each frame: its state, the pose it claims, the hypotheses it
carries, and the use made of every detection (:class:`TrackRecord`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..pose.geometry import Pose
from ..pose.marks import Mark
from .association import unpaired_reasons
from .states import Reason, State, Why

STATES = tuple(s.value for s in State)
"""The tracker's states' names (:class:`~vislandmark.tracking.states.State`)."""


@dataclass(frozen=True)
class TrackRecord:
    """The outcome of one frame of :meth:`Tracker.step`.

    Attributes
    ----------
    frame : int
        The frame's index in its source.
    stamp : float
        Its stamp, seconds.
    state : State
        One of :data:`STATES` (a ``str``).
    method : str
        ``"start"`` (the first claimed pose since none was), ``"update"`` (the claimed pose
        was updated by sightings), ``"predict"`` (no sighting used), ``"ambiguous"``
        (several hypotheses, none claimed) or ``"none"`` (no pose).
    pose : Pose or None
        The claimed pose, or None when none is claimed.
    hypotheses : tuple of Pose
        The poses that fit, most probable first: every hypothesis carried or, while the
        global search carries more than the tracker follows, its best (``count`` says how
        many fit).
    probabilities : tuple of float
        Their probabilities: summing to 1 over the hypotheses, to less over the search's
        best.
    detections : tuple
        The recognizer's detections, in their order.
    bearings : tuple of float
        Each detection's bearing, radians.
    marks : tuple of (Mark or None)
        The mapped mark each detection was used as, or None.
    reasons : tuple of Reason
        Per detection: empty when used, otherwise why not (each a ``str`` with its
        :class:`~vislandmark.tracking.states.Why` in ``.code``).
    count : int or None
        How many poses fit when more than ``hypotheses`` lists (the global search's); None:
        as many as it lists.
    protection_m : float or None
        With a claimed pose: the radius around it, metres, within which the true position
        lies with probability 1 - the tracker's integrity risk, over the hypotheses and one
        undetected wrong pairing (:func:`~vislandmark.tracking.integrity.protection_radius`).
    ranges : tuple of float
        Each detection's measured range, metres, NaN where none was (a target without a
        ``size``); empty when the tracker measures none (:class:`Tracker`'s ``sizes``).
    """

    frame: int
    stamp: float
    state: str
    method: str
    pose: Pose | None
    hypotheses: tuple[Pose, ...]
    probabilities: tuple[float, ...]
    detections: tuple
    bearings: tuple[float, ...]
    marks: tuple[Mark | None, ...]
    reasons: tuple[str, ...]
    count: int | None = None
    protection_m: float | None = None
    ranges: tuple[float, ...] = ()

    def _pose_json(self) -> dict:
        out = self.pose.to_json()
        if self.protection_m is not None:
            out["protection_m"] = round(self.protection_m, 4)
        return out

    @property
    def poses_fit(self) -> int:
        """How many poses fit: :attr:`count`, or the hypotheses listed when it is None."""
        return len(self.hypotheses) if self.count is None else self.count

    @property
    def used(self) -> tuple[int, ...]:
        """Indexes of the detections the pose used."""
        return tuple(i for i, m in enumerate(self.marks) if m is not None)

    def to_json(self) -> dict:
        """The record as JSON (see ``docs/formats.md``, *The track JSON line*)."""
        detail = [
            {
                "target": d.target,
                "center": [round(float(c), 2) for c in d.center],
                "bearing_deg": round(math.degrees(b), 3),
            }
            for d, b in zip(self.detections, self.bearings)
        ]
        for entry, r in zip(detail, self.ranges):
            if math.isfinite(r):
                entry["range_m"] = round(r, 4)
        return {
            "stamp": round(self.stamp, 6),
            "frame": self.frame,
            "state": str(self.state),
            "method": self.method,
            "pose": None if self.pose is None else self._pose_json(),
            "hypotheses": self.poses_fit,
            "candidates": [
                {**p.to_json(), "probability": round(w, 4)}
                for p, w in zip(self.hypotheses, self.probabilities)
            ]
            if self.pose is None
            else [],
            "marks": [{"id": m.id, **detail[i]} for i, m in enumerate(self.marks) if m is not None],
            "unused": [
                {**detail[i], "reason": r}
                for i, r in enumerate(self.reasons)
                if self.marks[i] is None
            ],
        }


def unclaimed_record(
    frame, stamp, state, detections, sightings, hypotheses, probabilities, reason, count=None
) -> TrackRecord:
    """The record of a frame that claims no pose: every detection unused, for ``reason``;
    ``count`` the poses that fit when ``hypotheses`` lists only some."""
    n = len(detections)
    return TrackRecord(
        frame,
        stamp,
        state,
        "ambiguous" if state is State.AMBIGUOUS else "none",
        None,
        hypotheses,
        probabilities,
        detections,
        tuple(float(b) for b in sightings.bearing),
        (None,) * n,
        (reason,) * n,
        count,
        ranges=measured_ranges(sightings),
    )


def claimed_record(
    frame,
    stamp,
    detections,
    sightings,
    hypotheses,
    probabilities,
    pairing,
    first: bool,
    protection_m: float | None = None,
) -> TrackRecord:
    """The record of a frame whose best hypothesis is claimed.

    ``pairing`` is (the :class:`~vislandmark.pose.index.MarkIndex`, the best hypothesis's
    :class:`~vislandmark.tracking.association.JointResult` and the association it was updated
    with); ``first``: no pose was claimed the frame before (the method is then ``"start"``);
    ``protection_m`` the claim's protection radius, metres.
    """
    index, result, assoc = pairing
    marks: list[Mark | None] = [None] * len(detections)
    reasons = unpaired_reasons(assoc, result, sightings, index)
    for d, m in assoc.pairs:
        marks[d] = index.marks[m]
    method = "start" if first else "update" if assoc.pairs else "predict"
    return TrackRecord(
        frame,
        stamp,
        State.TRACKING,
        method,
        hypotheses[0],
        hypotheses,
        probabilities,
        detections,
        tuple(float(b) for b in sightings.bearing),
        tuple(marks),
        tuple(reasons),
        None,
        protection_m,
        measured_ranges(sightings),
    )


def measured_ranges(sightings) -> tuple[float, ...]:
    """The sightings' ranges (metres, NaN where not measured) for a record; () when none
    is measured."""
    ranges = sightings.range
    return tuple(float(r) for r in ranges) if np.isfinite(ranges).any() else ()


def unclaimed_reason(state: State, hypotheses: int) -> Reason:
    """Why a frame with ``hypotheses`` hypotheses claims none, in ``state``."""
    if state is State.LOST:
        return Reason(Why.LOST, "lost: the marks seen do not fit the pose; seeking the pose again")
    if state is State.AMBIGUOUS:
        return Reason(Why.AMBIGUOUS, f"ambiguous: {hypotheses} poses fit")
    return Reason(Why.UNCONFIRMED, "the pose is not yet confirmed")


def why_no_start(sightings, index) -> Reason:
    """Why a frame gives no pose before the tracker has any: what its detections lack."""
    on_map = sum(index.target_code(t) >= 0 for t in sightings.targets)
    if not len(sightings):
        return Reason(Why.NO_DETECTIONS, "no detections")
    if on_map == 0:
        return Reason(Why.NO_MAPPED_TARGET, "no detection of a target on the map")
    return Reason(
        Why.UNDETERMINED, f"{on_map} detection(s) of mapped targets do not yet determine one pose"
    )
