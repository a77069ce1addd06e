"""Teaching a target from examples of the mark (thesis §4.1, §5.2, Fig. 5.5, Fig. 6.1).

:func:`teach` derives a target from a box drawn round the mark in one or more example frames,
choosing among candidate identifiers for finds and against false detections; see
:mod:`.teaching` for the steps.

Modules: ``teaching`` (:func:`teach`, :class:`Teaching`), ``candidates`` (candidate identifiers
from the edges in the box), ``bands`` (the example's row and column bands), ``trials`` (the
trial frames and the scoring), ``frames`` (dimmed, scaled, rolled, clutter and other marks'
frames), ``near_misses`` (the example's near-misses, and copies of the mark in its frame). The
taught target is written as any other, by
:func:`vislandmark.targets.save_target`.
"""

from .candidates import STEADY, TeachMargins
from .frames import clutter_frames, dim_frame, rolled_frame, scaled_frame
from .teaching import MIN_BOX, Teaching, teach, teach_target
from .trials import CLUTTER_FRAMES, LIGHTS, ROLLS, SCALES, Trial

__all__ = [
    "CLUTTER_FRAMES",
    "LIGHTS",
    "MIN_BOX",
    "ROLLS",
    "SCALES",
    "STEADY",
    "TeachMargins",
    "Teaching",
    "Trial",
    "clutter_frames",
    "dim_frame",
    "rolled_frame",
    "scaled_frame",
    "teach",
    "teach_target",
]
