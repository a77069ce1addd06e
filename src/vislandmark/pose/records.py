"""What the tracker says of each frame: its state, the pose it claims, the hypotheses it
carries, and the use made of every detection (:class:`TrackRecord`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .geometry import Pose
from .marks import Mark

STATES = ("starting", "tracking", "ambiguous", "lost")
"""The tracker's states (see the module's notes)."""


@dataclass(frozen=True)
class TrackRecord:
    """The outcome of one frame of :meth:`Tracker.step`.

    Attributes
    ----------
    frame : int
        The frame's index in its source.
    stamp : float
        Its stamp, seconds.
    state : str
        One of :data:`STATES`.
    method : str
        ``"start"`` (the first claimed pose since none was), ``"update"`` (the claimed pose
        was updated by sightings), ``"predict"`` (no sighting used), ``"ambiguous"``
        (several hypotheses, none claimed) or ``"none"`` (no pose).
    pose : Pose or None
        The claimed pose, or None when none is claimed.
    hypotheses : tuple of Pose
        Every hypothesis carried, most probable first.
    probabilities : tuple of float
        Their probabilities, summing to 1.
    detections : tuple
        The recognizer's detections, in their order.
    bearings : tuple of float
        Each detection's bearing, radians.
    marks : tuple of (Mark or None)
        The mapped mark each detection was used as, or None.
    reasons : tuple of str
        Per detection: empty when used, otherwise why not.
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

    @classmethod
    def without_pose(
        cls, frame, stamp, state, method, hypotheses, probabilities, detections, bearings, reason
    ) -> TrackRecord:
        """A record that claims no pose and uses no detection, each for ``reason``."""
        n = len(detections)
        return cls(
            frame,
            stamp,
            state,
            method,
            None,
            hypotheses,
            probabilities,
            detections,
            bearings,
            (None,) * n,
            (reason,) * n,
        )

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
        return {
            "stamp": round(self.stamp, 6),
            "frame": self.frame,
            "state": self.state,
            "method": self.method,
            "pose": None if self.pose is None else self.pose.to_json(),
            "hypotheses": len(self.hypotheses),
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


def why_no_start(sightings, index) -> str:
    """Why a frame gives no pose before the tracker has any: what its detections lack."""
    on_map = sum(index.target_code(t) >= 0 for t in sightings.targets)
    if not len(sightings):
        return "no detections"
    if on_map == 0:
        return "no detection of a target on the map"
    return f"{on_map} detection(s) of mapped targets do not yet determine one pose"
