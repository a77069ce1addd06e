"""The tracker's states, the reasons it gives, and the one function that moves between states.

A frame leaves the tracker in one of four :class:`State`\\ s:

``starting``
    No pose hypothesis is confirmed yet (no prior, or a restart).
``tracking``
    One hypothesis holds the tracker's ``confidence`` of the weight, is confirmed and the
    hypotheses are complete: its pose is claimed.
``ambiguous``
    Several hypotheses and none dominant: no pose is claimed and they are listed.
``lost``
    The claimed hypothesis failed to explain the marks seen for ``lost_frames`` frames; new
    proposals are sought every frame.

:func:`next_state` is the only place a state changes.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass


class State(str, enum.Enum):
    """What the tracker knows after a frame (its value is the name written in records)."""

    STARTING = "starting"
    TRACKING = "tracking"
    AMBIGUOUS = "ambiguous"
    LOST = "lost"

    def __str__(self) -> str:
        return self.value


class Why(enum.Enum):
    """Why a detection is not used, or why no pose is claimed: the codes beside the texts."""

    USED = "used"
    OFF_MAP = "off-map"
    SAME_OBJECT = "same-object"
    REFUSED = "refused"
    NOT_IN_VIEW = "not-in-view"
    OUTSIDE_GATE = "outside-gate"
    AMBIGUOUS = "ambiguous"
    SHARED_MARK = "shared-mark"
    NO_DETECTIONS = "no-detections"
    NO_MAPPED_TARGET = "no-mapped-target"
    UNDETERMINED = "undetermined"
    UNCONFIRMED = "unconfirmed"
    LOST = "lost"
    TOO_MANY_POSES = "too-many-poses"


class Reason(str):
    """A reason's text (a ``str``, as records and JSON lines carry it) with its :class:`Why`
    code in :attr:`code`, so that code can decide on the code, never on the wording."""

    code: Why

    def __new__(cls, code: Why, text: str = "") -> Reason:
        self = super().__new__(cls, text)
        self.code = code
        return self


@dataclass(frozen=True)
class Evidence:
    """What a frame showed, for :func:`next_state`.

    Attributes
    ----------
    hypotheses : int
        Hypotheses carried after the frame.
    overflow : bool
        More poses fit than can be carried: the hypotheses were dropped.
    recovered : bool
        The best hypothesis pairs the frame's detections again.
    lost : bool
        The best hypothesis, confirmed, has left the marks seen unexplained for too long.
    claimable : bool
        The best hypothesis is dominant, confirmed, and the hypotheses are complete.
    candidates : int
        Without hypotheses: the poses the global search still carries
        (:class:`~vislandmark.tracking.search.PoseSearch`).
    """

    hypotheses: int
    overflow: bool = False
    recovered: bool = False
    lost: bool = False
    claimable: bool = False
    candidates: int = 0


def next_state(state: State, evidence: Evidence) -> State:
    """The state a frame's :class:`Evidence` leaves the tracker in, from ``state``."""
    if evidence.overflow:
        return State.STARTING
    if not evidence.hypotheses:
        if state is State.LOST:
            return state
        return State.AMBIGUOUS if evidence.candidates > 1 else State.STARTING
    if evidence.recovered and state is State.LOST:
        state = State.AMBIGUOUS
    if evidence.lost:
        state = State.LOST
    if state is State.LOST:
        return state
    if evidence.claimable:
        return State.TRACKING
    return State.AMBIGUOUS if evidence.hypotheses > 1 else State.STARTING
