"""Trying candidate targets: the trial frames, the finds and false detections on them, and the
anchor that puts a detection's centre at the box's centre.

The trial frames are each example as it is, scaled, dimmed and rolled (the mark's box moved
along: a detection there is a find, one elsewhere a false one unless it shows the mark again,
a copy); the clutter frames and the simulator's other marks (any detection is a false one);
and the first example's near-misses (:mod:`.near_misses`: a detection on the near-miss is a
false one, the rest of its frame is the example's and counts there).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import cv2
import numpy as np

from ..extraction.logtable import LogTable
from ..recognition.recognizer import Recognizer
from ..targets import Target
from .frames import clutter_frames, dim_frame, other_mark_frames, rolled_frame, scaled_frame
from .near_misses import is_copy, near_miss_frames

SCALES = (0.5, 0.75, 1.5)
"""Scales each example is tried at (the mark from 2, 1.33 and 0.67 times its distance)."""
LIGHTS = (0.3,)
"""Light factors each example is tried at."""
ROLLS = (-10.0, 10.0)
"""In-plane rotations each example is tried at, degrees counter-clockwise."""
CLUTTER_FRAMES = 8
"""Clutter frames every candidate is tried on."""


@dataclass(frozen=True)
class Trial:
    """How a taught target does on one kind of frame.

    Attributes
    ----------
    label : str
        ``"example 1"``, ``"scaled x0.5"``, ``"light x0.3"``, ``"roll -10"``, ``"clutter"``,
        ``"mark outlet"`` (another mark of the simulator), ``"inverted"``, ``"extra feature
        right-top"``, ... (a near-miss of the example, :func:`.near_misses.near_miss_frames`).
    frames : int
        Frames of this kind.
    found : int
        Frames on which the target was found inside the (moved) box; 0 for clutter.
    false : int
        Detections where the mark is not: outside the box (but for copies of the mark),
        anywhere on a clutter frame or another mark's, on the near-miss.
    error : float or None
        Largest distance from a find's centre to the box's centre, pixels; None without finds.
    expected : bool
        Whether the frames show the mark (False for clutter, other marks and near-misses).
    copies : int
        Detections outside the box that show the mark again (finds, not false ones).
    """

    label: str
    frames: int
    found: int
    false: int
    error: float | None
    expected: bool = True
    copies: int = 0


@dataclass(frozen=True, eq=False)
class _Frame:
    """A trial frame: its kind, the readings, where the mark's box went (None: no mark), and
    for a near-miss the region that holds it (only detections there are false ones)."""

    label: str
    image: np.ndarray
    box: tuple[float, float, float, float] | None
    near: tuple[int, int, int, int] | None = None


def _trial_frames(examples, table: LogTable, clutter: int) -> list[_Frame]:
    """Each example as it is, scaled, dimmed and rolled, with its box moved along; then the
    clutter frames, and the simulator's marks unlike the first example."""
    out = []
    for n, (frame, (x0, y0, x1, y1)) in enumerate(examples, start=1):
        out.append(_Frame(f"example {n}", frame, (x0, y0, x1, y1)))
        for s in SCALES:
            # pixel centres move as (x + 0.5)·s − 0.5
            box = tuple((v * s) for v in (x0, y0, x1, y1))
            out.append(_Frame(f"scaled x{s:g}", scaled_frame(frame, s), box))
        for k in LIGHTS:
            out.append(_Frame(f"light x{k:g}", dim_frame(frame, table, k), (x0, y0, x1, y1)))
        centre = ((x0 + x1 - 1) / 2, (y0 + y1 - 1) / 2)
        for angle in ROLLS:
            rotation = cv2.getRotationMatrix2D(centre, angle, 1.0)
            # the box's outer pixel boundaries, turned
            a, b, c, d = x0 - 0.5, y0 - 0.5, x1 - 0.5, y1 - 0.5
            corners = np.array([[a, b, 1], [c, b, 1], [c, d, 1], [a, d, 1]], float)
            moved = corners @ rotation.T
            box = (*(moved.min(axis=0) + 0.5), *(moved.max(axis=0) + 0.5))
            out.append(_Frame(f"roll {angle:+g}", rolled_frame(frame, angle, centre), box))
    bits = 10 if examples[0][0].dtype == np.uint16 else 8
    out += [_Frame("clutter", image, None) for image in clutter_frames(clutter, bits=bits)]
    frame, box = examples[0]
    out += [
        _Frame(f"mark {mark}", image, None)
        for mark, image in other_mark_frames(frame, box, table, bits=bits)
    ]
    out += [
        _Frame(near.label, near.image, None, near.region)
        for near in near_miss_frames(frame, box, table)
    ]
    return out


def _judged(recognizer: Recognizer, frame: _Frame, log: np.ndarray | None):
    """The detections on ``frame``: (inside, wrong, copies), each a list. Inside: on the
    mark's (moved) box. Copies: elsewhere on a frame of the mark, showing it again (against
    the box's content, shifted as the target's detection inside the box is, or from the box's
    centre). Wrong: the rest, but on a near-miss's frame only those on the near-miss."""
    inside, wrong, copies = [], [], []
    found = recognizer.recognize(frame.image).detections
    if frame.box is not None:
        ref = {}
        for det in found:
            if _inside(det.center, frame.box):
                inside.append(det)
                ref.setdefault(det.target, det.center)
        for det in found:
            if _inside(det.center, frame.box):
                continue
            cu, cv = ref.get(det.target, _centre(frame.box))
            shift = (det.center[0] - cu, det.center[1] - cv)
            (copies if is_copy(log, frame.box, shift) else wrong).append(det)
    elif frame.near is not None:
        wrong = [det for det in found if _inside(det.center, frame.near)]
    else:
        wrong = list(found)
    return inside, wrong, copies


def _inside(center: tuple[float, float], box) -> bool:
    """Whether a centre (pixel coordinates) lies on the pixels of a half-open box."""
    return box[0] - 0.5 <= center[0] <= box[2] - 0.5 and box[1] - 0.5 <= center[1] <= box[3] - 0.5


@dataclass(frozen=True)
class Score:
    """How one candidate target does on the trial frames.

    Attributes
    ----------
    own : bool
        Found on every example frame, with nothing outside its box.
    finds : int
        Frames showing the mark that it was found on, inside the (moved) box.
    clutter : int
        Detections on the clutter frames.
    marks : int
        Detections on the other marks' frames.
    outside : int
        Detections outside the box on frames showing the mark (copies of the mark aside).
    near : dict
        Near-miss label -> detections on that near-miss.
    anchor : (float, float) or None
        The box's centre in the extent of its finds on the level frames, fractions of the
        extent's width and height; None when it finds no example.
    error : float
        Largest distance from a find's centre, with ``anchor``, to the (moved) box's centre over
        every frame it was found on, pixels; inf without an anchor.
    """

    own: bool
    finds: int
    clutter: int
    marks: int
    outside: int
    near: dict[str, int]
    anchor: tuple[float, float] | None
    error: float

    @property
    def false(self) -> int:
        """Detections where the mark is not: outside the box, on clutter, on other marks, on
        the near-misses."""
        return self.clutter + self.marks + self.outside + sum(self.near.values())


def _centre(box) -> tuple[float, float]:
    """The centre of a half-open box, pixel coordinates."""
    return (box[0] + box[2] - 1) / 2, (box[1] + box[3] - 1) / 2


def _placed(anchor: tuple[float, float], extent) -> tuple[float, float]:
    """The point at fractions ``anchor`` of ``extent``."""
    return (
        extent[0] + anchor[0] * (extent[2] - extent[0]),
        extent[1] + anchor[1] * (extent[3] - extent[1]),
    )


def _score(recognizer: Recognizer, names: list[str], frames: list[_Frame]) -> list[Score]:
    """Per target of ``recognizer``, in the order of ``names``: its :class:`Score`.

    The anchor is measured on the level frames (the examples as they are, scaled and dimmed);
    the centre error then checks it on every variant, the rolled ones too (a rolled extent
    shows whether the finds sit symmetrically about the centre).
    """
    which = {name: i for i, name in enumerate(names)}
    n = len(names)
    own = np.ones(n, bool)
    finds = np.zeros(n, int)
    clutter = np.zeros(n, int)
    marks = np.zeros(n, int)
    outside = np.zeros(n, int)
    near: dict[str, np.ndarray] = {}
    # per target: (frame index, extent) of its best find inside the box on each frame
    inside: list[dict[int, tuple]] = [{} for _ in range(n)]
    for f, frame in enumerate(frames):
        found = np.zeros(n, bool)
        wrong = np.zeros(n, int)
        log = recognizer.table.apply(frame.image) if frame.box is not None else None
        hits, misses, _ = _judged(recognizer, frame, log)
        for det in hits:
            i = which[det.target]
            found[i] = True
            inside[i].setdefault(f, det.extent)
        for det in misses:
            wrong[which[det.target]] += 1
        if frame.near is not None:
            near.setdefault(frame.label, np.zeros(n, int))[:] += wrong
        elif frame.box is None:
            (marks if frame.label.startswith("mark") else clutter)[:] += wrong
        else:
            outside += wrong
            finds += found
        if frame.label.startswith("example"):
            own &= found & (wrong == 0)
    out = []
    for i in range(n):
        fractions = []
        for f, e in inside[i].items():
            if not frames[f].label.startswith("roll"):
                cx, cy = _centre(frames[f].box)
                width, height = max(e[2] - e[0], 1e-6), max(e[3] - e[1], 1e-6)
                fractions.append(((cx - e[0]) / width, (cy - e[1]) / height))
        anchor = tuple(float(v) for v in np.mean(fractions, axis=0)) if fractions else None
        error = math.inf
        if anchor is not None:
            error = max(
                math.dist(_placed(anchor, e), _centre(frames[f].box)) for f, e in inside[i].items()
            )
        out.append(
            Score(
                bool(own[i]),
                int(finds[i]),
                int(clutter[i]),
                int(marks[i]),
                int(outside[i]),
                {label: int(counts[i]) for label, counts in near.items()},
                anchor,
                error,
            )
        )
    return out


def _report(recognizer: Recognizer, frames: list[_Frame]) -> tuple[Trial, ...]:
    """The trials of the recognizer's one target, one per kind of frame, in order."""
    kinds: dict[str, list] = {}
    for frame in frames:
        row = kinds.setdefault(frame.label, [0, 0, 0, None, frame.box is not None, 0])
        row[0] += 1
        log = recognizer.table.apply(frame.image) if frame.box is not None else None
        hits, misses, copies = _judged(recognizer, frame, log)
        row[2] += len(misses)
        row[5] += len(copies)
        if hits:
            cx, cy = _centre(frame.box)
            best = min(math.hypot(d.center[0] - cx, d.center[1] - cy) for d in hits)
            row[1] += 1
            row[3] = best if row[3] is None else max(row[3], best)
    return tuple(
        Trial(label, n, found if expected else 0, false, error, expected, copies)
        for label, (n, found, false, error, expected, copies) in kinds.items()
    )


def _anchored(target: Target, name: str, score: Score) -> Target:
    """The chosen target under its own name, its anchor the one its score measured (rounded to
    1e-4)."""
    anchor = target.anchor if score.anchor is None else tuple(round(v, 4) for v in score.anchor)
    return dataclasses.replace(target, name=name, anchor=anchor)
