"""The four-square gray pattern and its near-misses, for teaching against them.

The pattern is the simulator's ``gray-squares`` card (2 x 2 squares of 2 in on a 6 in card).
Its near-misses, which no target should take for it, are drawn here, not in the simulator's
catalogue (so that ``teach`` never sees them): the same pattern inverted (dark card, every
reflectance r turned to 0.93 - r), and the pattern with an extra dark square beside its top
row, or beside its bottom row (thesis Fig. 7.3: a pattern with an extra feature), on a card one
square wider.
"""

from __future__ import annotations

import contextlib

from vislandmark import synth
from vislandmark.synth.marks import MARKS, MarkModel, Patch, S

PATTERN = "gray-squares"


def _inverted() -> MarkModel:
    card = MARKS[PATTERN]
    return MarkModel(
        "gray-squares-inverted",
        card.width,
        card.height,
        0.93 - card.reflectance,
        tuple(Patch(p.region, 0.93 - p.reflectance) for p in card.patches),
        (),
        description="the gray squares inverted",
    )


def _extra_square(row: str) -> MarkModel:
    h = S / 2
    y0, y1 = (-S, 0) if row == "top" else (0, S)
    return MarkModel(
        f"gray-squares-extra-{row}",
        4 * S,
        3 * S,
        0.85,
        (
            Patch((-3 * h, -S, -h, 0), 0.08),
            Patch((-h, -S, h, 0), 0.26),
            Patch((-3 * h, 0, -h, S), 0.50),
            Patch((-h, 0, h, S), 0.14),
            Patch((h, y0, 3 * h, y1), 0.08),  # the extra square
        ),
        (),
        description=f"the gray squares with an extra dark square beside the {row} row",
    )


NEAR_MISSES = ("gray-squares-inverted", "gray-squares-extra-top", "gray-squares-extra-bottom")


@contextlib.contextmanager
def near_misses_drawable():
    """Within: the near-misses are marks the simulator can draw (``synth.render_mark``)."""
    added = {m.name: m for m in (_inverted(), _extra_square("top"), _extra_square("bottom"))}
    MARKS.update(added)
    try:
        yield
    finally:
        for name in added:
            MARKS.pop(name, None)


def found_sweep(quick: bool) -> list[tuple[float, float, float, float]]:
    """(distance m, pan °, tilt °, light) of the frames the pattern must be found on."""
    if quick:
        return [
            (d, p, t, k)
            for d in (2.0, 3.0, 4.0)
            for p in (-8, 8)
            for t in (-4, 4)
            for k in (0.5, 1.0)
        ]
    return [
        (d, p, t, k)
        for d in (1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5)
        for p in (-10.0, 0.0, 10.0)
        for t in (-5.0, 0.0, 5.0)
        for k in (0.5, 1.0)
    ]


def near_miss_sweep(quick: bool) -> list[tuple[str, float, float, float, float]]:
    """(near-miss, distance m, pan °, tilt °, light) of the frames it must not fire on: 240,
    half the inverted pattern and half the extra square (beside the top row, then the bottom
    one); 24 with ``quick``."""
    if quick:
        views = [
            (d, p, t, k) for d in (2.0, 3.0, 4.0) for p in (-8, 8) for t, k in ((-4, 0.5), (4, 1.0))
        ]
    else:
        views = [
            (d, p, t, k)
            for d in (1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0)
            for p in (-10.0, 0.0, 10.0)
            for t, k in ((-5.0, 0.5), (0.0, 1.0), (5.0, 0.7), (-5.0, 1.2), (5.0, 0.35))
        ]
    inverted, top, bottom = NEAR_MISSES
    half = len(views) // 2
    return (
        [(inverted, *v) for v in views]
        + [(top, *v) for v in views[:half]]
        + [(bottom, *v) for v in views[half:]]
    )


def render(mark, distance, pan=0.0, tilt=0.0, light=1.0, seed=0):
    """The frame of ``mark`` alone on the wall, and its truth box (pixels)."""
    frame = synth.render_mark(mark, distance, pan=pan, tilt=tilt, illumination=light, seed=seed)
    return frame.image, frame.truth[0].box


def near(detections, box):
    """The detections whose centre lies within the box's half-width and half-height of its
    centre."""
    cx, cy = (box[0] + box[2]) / 2, (box[1] + box[3]) / 2
    return [
        d
        for d in detections
        if abs(d.center[0] - cx) < (box[2] - box[0]) / 2
        and abs(d.center[1] - cy) < (box[3] - box[1]) / 2
    ]
