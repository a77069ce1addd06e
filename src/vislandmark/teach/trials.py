"""Trying candidate targets: the trial frames, the finds and false detections on them, and the
anchor that puts a detection's centre at the box's centre."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import cv2
import numpy as np

from ..extraction.logtable import LogTable
from ..recognition.recognizer import Recognizer
from ..targets import Target
from .frames import clutter_frames, dim_frame, rolled_frame, scaled_frame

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
        ``"example 1"``, ``"scaled x0.5"``, ``"light x0.3"``, ``"roll -10"``, ``"clutter"``.
    frames : int
        Frames of this kind.
    found : int
        Frames on which the target was found inside the (moved) box; 0 for clutter.
    false : int
        Detections elsewhere: outside the box, or anywhere on a clutter frame.
    error : float or None
        Largest distance from a find's centre to the box's centre, pixels; None without finds.
    expected : bool
        Whether the frames show the mark (False for clutter).
    """

    label: str
    frames: int
    found: int
    false: int
    error: float | None
    expected: bool = True


@dataclass(frozen=True, eq=False)
class _Frame:
    """A trial frame: its kind, the readings, and where the mark's box went (None: clutter)."""

    label: str
    image: np.ndarray
    box: tuple[float, float, float, float] | None


def _trial_frames(examples, table: LogTable, clutter: int) -> list[_Frame]:
    """Each example as it is, scaled, dimmed and rolled, with its box moved along; then the
    clutter frames."""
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
            corners = np.array([[x0, y0, 1], [x1, y0, 1], [x1, y1, 1], [x0, y1, 1]], float)
            moved = corners @ rotation.T
            box = (*moved.min(axis=0), *moved.max(axis=0))
            out.append(_Frame(f"roll {angle:+g}", rolled_frame(frame, angle, centre), box))
    bits = 10 if examples[0][0].dtype == np.uint16 else 8
    out += [_Frame("clutter", image, None) for image in clutter_frames(clutter, bits=bits)]
    return out


def _inside(center: tuple[float, float], box) -> bool:
    """Whether a centre (pixel coordinates) lies on the pixels of a half-open box."""
    return box[0] - 0.5 <= center[0] <= box[2] - 0.5 and box[1] - 0.5 <= center[1] <= box[3] - 0.5


def _score(recognizer: Recognizer, names: list[str], frames: list[_Frame]):
    """Per target of ``recognizer``: (found on every example frame with nothing outside its
    box, false detections on all frames, frames found on)."""
    which = {name: i for i, name in enumerate(names)}
    own = np.ones(len(names), bool)
    false = np.zeros(len(names), int)
    finds = np.zeros(len(names), int)
    for frame in frames:
        found = np.zeros(len(names), bool)
        wrong = np.zeros(len(names), int)
        for det in recognizer.recognize(frame.image).detections:
            i = which[det.target]
            if frame.box is not None and _inside(det.center, frame.box):
                found[i] = True
            else:
                wrong[i] += 1
        false += wrong
        if frame.box is not None:
            finds += found
        if frame.label.startswith("example"):
            own &= found & (wrong == 0)
    return [(bool(o), int(f), int(n)) for o, f, n in zip(own, false, finds)]


def _report(recognizer: Recognizer, frames: list[_Frame]) -> tuple[Trial, ...]:
    """The trials of the recognizer's one target, one per kind of frame, in order."""
    kinds: dict[str, list] = {}
    for frame in frames:
        row = kinds.setdefault(frame.label, [0, 0, 0, None, frame.box is not None])
        row[0] += 1
        best = None
        for det in recognizer.recognize(frame.image).detections:
            if frame.box is not None and _inside(det.center, frame.box):
                cx = (frame.box[0] + frame.box[2] - 1) / 2
                cy = (frame.box[1] + frame.box[3] - 1) / 2
                error = math.hypot(det.center[0] - cx, det.center[1] - cy)
                best = error if best is None else min(best, error)
            else:
                row[2] += 1
        if best is not None:
            row[1] += 1
            row[3] = best if row[3] is None else max(row[3], best)
    return tuple(
        Trial(label, n, found if expected else 0, false, error, expected)
        for label, (n, found, false, error, expected) in kinds.items()
    )


def _anchored(target: Target, name: str, recognizer: Recognizer, frames: list[_Frame]) -> Target:
    """The chosen target under its own name, its anchor the mean place of the box's centre in
    the extent of its finds on the examples, scaled and dimmed (not rolled: a turned extent is
    larger)."""
    fractions = []
    for frame in frames:
        if frame.box is None or frame.label.startswith("roll"):
            continue
        x0, y0, x1, y1 = frame.box
        centre = ((x0 + x1 - 1) / 2, (y0 + y1 - 1) / 2)
        for det in recognizer.recognize(frame.image).detections:
            e = det.extent
            if det.target == target.name and _inside(det.center, frame.box):
                width, height = max(e[2] - e[0], 1e-6), max(e[3] - e[1], 1e-6)
                fractions.append(((centre[0] - e[0]) / width, (centre[1] - e[1]) / height))
                break
    anchor = tuple(round(float(v), 4) for v in np.mean(fractions, axis=0)) if fractions else None
    return dataclasses.replace(
        target, name=name, anchor=anchor if anchor is not None else target.anchor
    )
