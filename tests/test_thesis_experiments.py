"""The experiments of thesis chapter 6 as regression tests, on the simulated lab scenes."""

import dataclasses

import numpy as np
import pytest

import vislandmark as vl
from vislandmark import synth


@pytest.fixture(scope="module")
def recognizer():
    return vl.Recognizer(vl.builtin_targets())


def found(recognizer, scene):
    frame = synth.render_lab(scene)
    return frame, recognizer.recognize(frame.image).detections


def tolerance(truth) -> float:
    """2 px, plus 1% of the feature's height: under a tilted view the midpoint of a tall feature's
    rows lies off the projection of its centre by a fraction of its height."""
    return 2.0 + 0.01 * (truth.box[3] - truth.box[1])


def points(frame, target):
    """(feature, the mark's true reference point) of every true feature of ``target``: the
    mark's projected centre, the board's top-left corner for the corner target."""
    return [
        (f, m.corners[0] if target == "blackboard-corner" else m.center)
        for m in frame.truth
        for f in m.features
        if f.target == target
    ]


def assert_matches_truth(frame, detections, target):
    """Every true feature of ``target`` has exactly one detection at its mark's point."""
    truths = points(frame, target)
    assert truths, f"{target} is not in view"
    mine = [d for d in detections if d.target == target]
    assert len(mine) == len(truths), (target, [d.center for d in mine])
    for t, point in truths:
        assert min(
            np.hypot(d.center[0] - point[0], d.center[1] - point[1]) for d in mine
        ) < tolerance(t), (target, point, [d.center for d in mine])


@pytest.mark.parametrize("scene", ["fig6.2", "appD.1"])
def test_gray_pattern_areas_a_b_c_at_5_5_m_in_both_orientations_and_darker(recognizer, scene):
    """§6.4.1, Fig. 6.2, App. D.1: areas a, b and c, each with its own identifier."""
    frame, detections = found(recognizer, scene)
    for target in ("gray-squares-a", "gray-squares-b", "gray-squares-c"):
        assert_matches_truth(frame, detections, target)


@pytest.mark.parametrize("scene", ["fig6.3", "fig6.3-side"])
def test_same_identifier_finds_area_a_at_1_m_and_from_the_side(recognizer, scene):
    """§6.4.1, Fig. 6.3: the identifier of Fig. 6.2 a, the pattern at 1 m."""
    frame, detections = found(recognizer, scene)
    assert_matches_truth(frame, detections, "gray-squares-a")


@pytest.mark.parametrize("scene", ["outlet-3.5m", "outlet-5.3m", "outlet-3.5m-bright"])
def test_one_outlet_identifier_at_3_5_m_5_3_m_and_brighter(recognizer, scene):
    """§6.4.2: one identifier, set up at 3.5 m, finds the outlet at 5.3 m and in brighter light."""
    frame, detections = found(recognizer, scene)
    assert_matches_truth(frame, detections, "outlet")
    assert all(d.alternative == 0 for d in detections if d.target == "outlet")


@pytest.mark.parametrize("scene", ["switch-3.9m", "switch-2.3m"])
def test_switch_plate_at_3_9_m_and_2_3_m_with_one_identifier(recognizer, scene):
    """§6.4.3: the same identifier at 3.9 m and 2.3 m."""
    frame, detections = found(recognizer, scene)
    assert_matches_truth(frame, detections, "switch-plate")
    assert [d.alternative for d in detections if d.target == "switch-plate"] == [0]


@pytest.mark.parametrize(
    "scene, alternative", [("switch-3.9m-light-left", 1), ("switch-3.9m-light-right", 2)]
)
def test_switch_plate_under_side_light_needs_its_alternative_identifiers(scene, alternative):
    """§6.4.3, §6.5.2: one identifier fails under light from one side; the alternatives work."""
    target = vl.builtin_target("switch-plate")
    one = dataclasses.replace(target, horizontal=target.horizontal[:1])
    frame = synth.render_lab(scene)
    assert vl.Recognizer([one]).recognize(frame.image).detections == []
    detections = vl.Recognizer([target]).recognize(frame.image).detections
    assert_matches_truth(frame, detections, "switch-plate")
    assert detections[0].alternative == alternative


@pytest.mark.parametrize("scene", ["machine-1.5m", "machine-3.6m"])
def test_machine_mark_at_1_5_m_and_3_6_m(recognizer, scene):
    """§6.4.4, Fig. 6.8."""
    frame, detections = found(recognizer, scene)
    assert_matches_truth(frame, detections, "machine-label")


def test_blackboard_corner_with_horizontal_and_vertical_identifiers(recognizer):
    """§6.4.4, Fig. 6.7."""
    frame, detections = found(recognizer, "blackboard")
    assert_matches_truth(frame, detections, "blackboard-corner")
    (corner,) = [d for d in detections if d.target == "blackboard-corner"]
    assert corner.lines["vertical"] >= 3


@pytest.mark.parametrize("seed", range(3))
def test_no_mark_is_reported_in_clutter(recognizer, seed):
    """Walls, doors, posters and boxes only: nothing is reported."""
    frame = synth.render_lab("clutter", seed=seed)
    assert recognizer.recognize(frame.image).detections == []


@pytest.mark.parametrize("scene", [s for s in synth.scene_names() if s != "clutter"])
def test_no_detection_without_a_true_mark_in_any_scene(recognizer, scene):
    """Every detection in every scene lies on a true feature of its target."""
    frame, detections = found(recognizer, scene)
    for d in detections:
        truths = points(frame, d.target)
        assert truths and any(
            np.hypot(d.center[0] - p[0], d.center[1] - p[1]) < tolerance(t) for t, p in truths
        ), (scene, d.target, d.center)
