"""The mark's reference point: Detection.center is the target's anchor in the extent."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest
from drawing import draw

import vislandmark as vl
from vislandmark import synth
from vislandmark.recognition.decision import THESIS_PIXEL_ASPECT, _anchored

MARK_OF = {
    "blackboard-corner": ("blackboard", 0.0, 4.0),
    "gray-squares-a": ("gray-squares", 0.0, 2.5),
    "gray-squares-b": ("gray-squares", 0.0, 2.5),
    "gray-squares-c": ("gray-squares", -90.0, 2.5),
    "machine-label": ("machine-label", 0.0, 2.0),
    "outlet": ("outlet", 0.0, 2.5),
    "switch-plate": ("switch-plate", 0.0, 2.0),
    "wang-two-bar": ("wang-two-bar", 0.0, 2.0),
}
"""Target -> (mark, roll, distance m) at which it is checked against the simulator's truth."""


@pytest.fixture(scope="module")
def recognizer():
    return vl.Recognizer(vl.builtin_targets())


def reference(truth: synth.MarkTruth, target: str) -> tuple[float, float]:
    """The simulator's true point of the mark: its projected centre (``MarkTruth.center``;
    ``FeatureTruth.center`` is the middle of the feature's region, not of the mark), and for
    the corner target the board's top-left corner."""
    return truth.corners[0] if target == "blackboard-corner" else truth.center


def test_every_builtin_target_is_covered():
    assert set(MARK_OF) == {t.name for t in vl.builtin_targets()}


@pytest.mark.parametrize("target", sorted(MARK_OF))
def test_center_is_the_marks_true_point_in_the_simulator(recognizer, target):
    mark, roll, distance = MARK_OF[target]
    for light, seed in ((0.4, 1), (1.0, 2)):
        frame = synth.render_mark(mark, distance, roll=roll, illumination=light, seed=seed)
        (truth,) = frame.truth
        point = reference(truth, target)
        mine = [d for d in recognizer.recognize(frame.image).detections if d.target == target]
        assert len(mine) == 1, (target, light)
        (d,) = mine
        assert math.hypot(d.center[0] - point[0], d.center[1] - point[1]) < 0.8, (d, point)
        x0, y0, x1, y1 = d.extent
        assert x0 <= d.box[0] and y0 <= d.box[1] and d.box[2] <= x1 and d.box[3] <= y1


def test_center_of_the_drawn_gray_squares_is_the_cards_centre(recognizer):
    """Drawn independently of the simulator, the card's centre at (255.5, 239.5)."""
    for distance in (2.0, 3.0):
        frame = draw("gray-squares", distance, seed=3)
        found = {d.target: d for d in recognizer.recognize(frame).detections}
        for target in ("gray-squares-a", "gray-squares-b"):
            u, v = found[target].center
            assert math.hypot(u - 255.5, v - 239.5) < 1.0, (target, distance, u, v)


def test_anchor_places_the_center_in_the_extent():
    frame = draw("outlet", 2.5, seed=4)
    target = vl.builtin_target("outlet")
    moved = dataclasses.replace(target, anchor=(0.0, 1.0))
    (d,) = vl.Recognizer([target]).recognize(frame).detections
    (m,) = vl.Recognizer([moved]).recognize(frame).detections
    assert m.extent == d.extent and m.box == d.box
    # a level mark's finds lean by no more than the noise: the corner within a tenth of a pixel
    assert m.center == pytest.approx((d.extent[0], d.extent[3]), abs=0.1)
    x0, y0, x1, y1 = d.extent
    assert d.center == pytest.approx(((x0 + x1) / 2, (y0 + y1) / 2), abs=0.1)


def test_a_level_find_places_the_anchor_in_the_axis_aligned_extent_to_the_bit():
    extent, box, v_box = (
        (10.25, 20.5, 63.75, 70.125),
        (10.25, 30.5, 63.75, 50.5),
        (20.5, 20.5, 30.5, 70.125),
    )
    for fx, fy in ((0.5, 0.5), (0.493, 1.012), (0.0, 0.0), (0.488, 0.503)):
        u, v = _anchored((fx, fy), extent, 0.0, box, v_box, THESIS_PIXEL_ASPECT)
        assert u == extent[0] + fx * (extent[2] - extent[0])
        assert v == extent[1] + fy * (extent[3] - extent[1])


@pytest.mark.parametrize("aspect", [1.0, THESIS_PIXEL_ASPECT])
def test_the_anchor_turns_with_the_mark(aspect):
    """The boxes of two finds of a mark rolled in its plane, each the band of lines crossing
    two opposite sides of a rectangle, seen through pixels ``aspect`` times wider than tall:
    the anchor is the point of the level mark, turned with it."""
    # a horizontal find 60 x 20 px (as level) at the origin, a vertical one 10 x 40 above left
    w, h, wv, hv, px, py = 60.0, 20.0, 10.0, 40.0, -20.0, -15.0
    x0, x1 = min(-w / 2, px - wv / 2), max(w / 2, px + wv / 2)
    y0, y1 = min(-h / 2, py - hv / 2), max(h / 2, py + hv / 2)
    for roll in (-12.0, 7.0, 15.0):
        c, s = math.cos(math.radians(roll)), math.sin(math.radians(roll))
        slope = s / (aspect * c)  # along the row per row down

        def turned(x, y, c=c, s=s):  # counter-clockwise as seen, y down, in pixels
            return 200.0 + c * x + s / aspect * y, 150.0 - aspect * s * x + c * y

        rows = h * c - aspect * abs(s) * w  # rows crossing both sides, each w / c long
        half = (w / c + abs(slope) * rows) / 2
        u, v = turned(0.0, 0.0)
        box = (u - half, v - rows / 2, u + half, v + rows / 2)
        cols = wv * c - abs(s) / aspect * hv  # columns crossing top and bottom, hv / c long
        half = (hv / c + aspect * aspect * abs(slope) * cols) / 2
        u, v = turned(px, py)
        v_box = (u - cols / 2, v - half, u + cols / 2, v + half)
        extent = (
            min(box[0], v_box[0]),
            min(box[1], v_box[1]),
            max(box[2], v_box[2]),
            max(box[3], v_box[3]),
        )
        for fx, fy in ((0.0, 0.0), (0.3, 0.9), (1.0, 0.5)):
            point = turned(x0 + fx * (x1 - x0), y0 + fy * (y1 - y0))
            got = _anchored((fx, fy), extent, slope, box, v_box, aspect)
            assert got == pytest.approx(point, abs=1e-9), (roll, fx, fy)


ROLLED = {
    "blackboard-corner": ("blackboard", 4.0, (-10.0, -5.0, 5.0, 10.0)),
    "gray-squares-b": ("gray-squares", 2.5, (-10.0, -5.0, 5.0, 10.0)),
    "gray-squares-c": ("gray-squares", 2.5, (-10.0, -5.0, 5.0, 10.0)),
    "outlet": ("outlet", 2.5, (-10.0, -5.0, 5.0, 10.0)),
    "machine-label": ("machine-label", 2.0, (-10.0, -5.0, 5.0, 10.0)),
}
"""Target -> (mark, distance m, rolls deg) at which a rolled mark's centre is checked."""


@pytest.mark.parametrize("target", sorted(ROLLED))
def test_center_of_a_rolled_mark_is_its_true_point_in_the_simulator(recognizer, target):
    mark, distance, rolls = ROLLED[target]
    base = MARK_OF[target][1]
    for roll in rolls:
        frame = synth.render_mark(mark, distance, roll=base + roll, illumination=0.8, seed=7)
        (truth,) = frame.truth
        point = reference(truth, target)
        mine = [d for d in recognizer.recognize(frame.image).detections if d.target == target]
        assert mine, (target, roll)
        error = min(math.hypot(d.center[0] - point[0], d.center[1] - point[1]) for d in mine)
        assert error < 1.5, (target, roll, error)


def test_json_line_carries_extent_and_alternative():
    frame = draw("switch-plate", 2.0, seed=5)
    rec = vl.Recognizer([vl.builtin_target("switch-plate")])
    line = json.loads(json.dumps(rec.recognize(frame).to_json("f.png", 1.0)))
    (d,) = line["detections"]
    assert set(d) == {"target", "center", "box", "extent", "lines", "alternative", "conflicts"}
    assert d["alternative"] in (0, 1, 2)
    assert d["extent"][0] <= d["box"][0] and d["box"][2] <= d["extent"][2]
