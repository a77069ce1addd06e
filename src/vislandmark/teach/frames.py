"""The frames a taught target is tried on: the example dimmed, scaled and rolled, and clutter
frames of the simulator that show no mark (thesis §4.1, eq. 4-3)."""

from __future__ import annotations

import math

import cv2
import numpy as np

from .. import synth
from .._validate import MAX_PIXELS, check_image, check_int, check_number
from ..extraction.logtable import LogTable
from ..recognition.recognizer import Recognizer
from ..targets import builtin_targets


def dim_frame(frame: np.ndarray, table: LogTable, factor: float) -> np.ndarray:
    """The frame as the camera would give it with ``factor`` times the light.

    Each reading is taken to its log level by ``table``, shifted by A·log10(factor) (eq. 4-3,
    A = 148 for the thesis's table unless the table knows its own) and taken back to the nearest
    reading with that level. Readings under the table's floor stay as they are.
    """
    factor = check_number(factor, "factor", low=1e-3, high=1e3)
    if not isinstance(table, LogTable):
        raise TypeError(f"The parameter `table` must be a LogTable, got {type(table).__name__}")
    table.apply(frame)  # refuses a frame whose dtype or readings do not suit the table
    slope = table.coefficients[0] if table.coefficients else 148.0
    levels = table.values.astype(float)
    shifted = np.clip(levels + slope * math.log10(factor), 0, 255)
    readings = np.arange(levels.shape[0])
    increasing = np.maximum.accumulate(levels)
    target = np.searchsorted(increasing, shifted, side="left")
    target = np.clip(target, 0, readings[-1])
    target = np.where(levels < table.floor, readings, target)
    lut = target.astype(frame.dtype)
    return lut[frame] if frame.dtype != np.uint8 else cv2.LUT(frame, lut.astype(np.uint8))


def scaled_frame(frame: np.ndarray, scale: float) -> np.ndarray:
    """The frame resized by ``scale`` (the mark seen from 1/scale the distance)."""
    frame = check_image(frame, "frame")
    scale = check_number(scale, "scale", low=0.05, high=20)
    height, width = frame.shape
    size = (max(1, round(width * scale)), max(1, round(height * scale)))
    if size[0] * size[1] > MAX_PIXELS:
        raise ValueError(
            f"The parameter `scale` = {scale:g} would make a {size[0]} x {size[1]} frame; at most "
            f"{MAX_PIXELS} pixels are accepted"
        )
    interpolation = cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR
    return cv2.resize(frame, size, interpolation=interpolation)


MARK_DISTANCES = (1.5, 3.0)
"""Distances the simulator's marks are drawn at as negatives, metres."""


def other_mark_frames(
    frame: np.ndarray,
    box: tuple[int, int, int, int],
    table: LogTable,
    *,
    bits: int = 8,
) -> list[tuple[str, np.ndarray]]:
    """Frames of the simulator's marks (:data:`vislandmark.synth.MARKS`, which hold every
    built-in target's mark) that a taught target must not fire on: each mark alone on a wall
    at :data:`MARK_DISTANCES`, but for the marks the example shows.

    The example shows a mark when one of the built-in targets that recognise that mark finds
    it in the example's box (a detection whose centre lies there).

    Parameters
    ----------
    frame : ndarray, shape (H, W)
        The example's readings.
    box : (x0, y0, x1, y1)
        Pixels around the mark in it (half-open).
    table : LogTable
        Reading to log level conversion.
    bits : {8, 10}
        Grabber depth of the frames made.

    Returns
    -------
    list of (str, ndarray)
        (mark name, readings), shape (480, 512).
    """
    x0, y0, x1, y1 = box
    shown = {
        d.target
        for d in Recognizer(builtin_targets(), table=table).recognize(frame).detections
        if x0 - 0.5 <= d.center[0] <= x1 - 0.5 and y0 - 0.5 <= d.center[1] <= y1 - 0.5
    }
    out = []
    for mark, model in synth.MARKS.items():
        if shown & set(model.targets):
            continue
        out += [
            (mark, synth.render_mark(mark, d, bits=bits, seed=int(d != 3.0)).image)
            for d in sorted({3.0, *MARK_DISTANCES}, reverse=True)
        ]
    return out


def rolled_frame(frame: np.ndarray, angle: float, center: tuple[float, float]) -> np.ndarray:
    """The frame turned by ``angle`` degrees counter-clockwise about ``center`` (u, v pixels),
    the border repeated."""
    frame = check_image(frame, "frame")
    angle = check_number(angle, "angle", low=-360, high=360)
    height, width = frame.shape
    rotation = cv2.getRotationMatrix2D((float(center[0]), float(center[1])), angle, 1.0)
    return cv2.warpAffine(
        frame, rotation, (width, height), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
    )


def clutter_frames(count: int, *, start: int = 0, bits: int = 8) -> list[np.ndarray]:
    """Frames of the simulator that show no mark: the clutter room seen from varied places,
    headings, heights and tilts, and walls hung with random posters, boxes, doors, windows,
    panels and lines at 1.5 to 5 m, under varied light.

    Parameters
    ----------
    count : int
        Frames, 0 to 10000.
    start : int
        Index of the first frame: frame i is the same whatever ``count`` is.
    bits : {8, 10}
        Grabber depth.

    Returns
    -------
    list of ndarray, shape (480, 512)
    """
    count = check_int(count, "count", low=0, high=10_000)
    start = check_int(start, "start", low=0)
    room, view, _ = synth.lab_scene("clutter")
    out = []
    for i in range(start, start + count):
        rng = np.random.default_rng(7919 + i)
        light = float(rng.uniform(0.35, 1.3))
        tilt = math.radians(float(rng.uniform(-8, 8)))
        if i % 2 == 0:
            where = synth.Viewpoint(
                view.x + float(rng.uniform(-2.0, 1.5)),
                view.y + float(rng.uniform(-2.0, 1.2)),
                view.heading + math.radians(float(rng.uniform(-45, 45))),
                float(rng.uniform(0.5, 1.6)),
                tilt=tilt,
            )
            scene = room
        else:
            where = synth.Viewpoint(0.0, 0.0, 0.0, 1.0, tilt=tilt)
            scene = _clutter_wall(rng)
        out.append(synth.render(scene, where, illumination=light, bits=bits, seed=i).image)
    return out


def _clutter_wall(rng: np.random.Generator) -> synth.Scene:
    """A wall 1.5 to 5 m ahead hung with random clutter objects, one in each cell of a grid
    4 wide and 2 high that they do not overlap."""
    d = float(rng.uniform(1.5, 5.0))
    wall = synth.Wall(
        (d, 0.0, 1.5), 180.0, 12.0, 3.0, float(rng.uniform(0.15, 0.8)), seed=int(rng.integers(99))
    )
    cell = 0.25 * d  # a quarter of the view's width at distance d, metres
    objects = []
    for col in range(4):
        for row in range(2):
            if rng.random() < 0.25:
                continue
            kind = str(rng.choice(["poster", "poster", "box", "door", "window", "panel", "line"]))
            w, h = (float(v) for v in rng.uniform(0.3, 0.9, 2) * cell)
            if kind == "line":
                w, h = 0.95 * cell, float(rng.uniform(0.01, 0.08))
            centre = (d - 0.002, (1.5 - col) * cell, 1.0 + (row - 0.5) * 0.75 * cell)
            objects.append(
                synth.Clutter(
                    kind,
                    centre,
                    180.0,
                    w,
                    h,
                    float(rng.uniform(0.05, 0.9)),
                    roll=float(rng.uniform(-10, 10)),
                    seed=int(rng.integers(1000)),
                )
            )
    return synth.Scene((wall,), (), tuple(objects))
