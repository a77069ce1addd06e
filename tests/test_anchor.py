"""The mark's reference point: Detection.center is the target's anchor in the extent."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest
from drawing import draw

import vislandmark as vl
from vislandmark import synth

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
    assert m.center == (d.extent[0], d.extent[3])
    x0, y0, x1, y1 = d.extent
    assert d.center == pytest.approx(((x0 + x1) / 2, (y0 + y1) / 2))


def test_json_line_carries_extent_and_alternative():
    frame = draw("switch-plate", 2.0, seed=5)
    rec = vl.Recognizer([vl.builtin_target("switch-plate")])
    line = json.loads(json.dumps(rec.recognize(frame).to_json("f.png", 1.0)))
    (d,) = line["detections"]
    assert set(d) == {"target", "center", "box", "extent", "lines", "alternative"}
    assert d["alternative"] in (0, 1, 2)
    assert d["extent"][0] <= d["box"][0] and d["box"][2] <= d["extent"][2]
