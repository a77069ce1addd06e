"""locate from fewer marks: two marks of known size on one rendered image, one mark with the
heading known, a map mark's size overriding its target's, and the command line."""

import json
import math

import cv2
import numpy as np
import pytest

import vislandmark as vl
from vislandmark import synth
from vislandmark.cli import main
from vislandmark.pose.range_fix import heading_fix
from vislandmark.tracking.sightings import target_sizes

RECOGNIZER = vl.Recognizer(vl.builtin_targets(), engine="numpy")
SIZES = target_sizes(vl.builtin_targets())
CAMERA = vl.Camera.thesis()


def two_marks(distance, left="wang-two-bar", right="machine-label", seed=3):
    """Two marks on a wall ``distance`` ahead, 0.2 x distance left and right of the axis."""
    half = 0.2 * distance
    marks = (
        synth.MarkInstance(left, (distance, half, 1.0), 180.0, id="L"),
        synth.MarkInstance(right, (distance, -half, 1.0), 180.0, id="R"),
    )
    scene = synth.Scene(
        walls=(synth.Wall((distance, 0.0, 1.0), 180.0, 20.0, 6.0, 0.22),), marks=marks, floor=None
    )
    frame = synth.render(scene, synth.Viewpoint(0.0, 0.0, 0.0, 1.0, 0.0, 0.0), seed=seed)
    return frame, scene.mark_map()


@pytest.mark.parametrize("distance", [1.5, 2.5, 3.5])
@pytest.mark.parametrize("pair", [("wang-two-bar", "machine-label"), ("outlet", "wang-two-bar")])
def test_two_marks_of_known_size_fix_the_pose(distance, pair):
    frame, mark_map = two_marks(distance, *pair)
    detections = RECOGNIZER.recognize(frame.image).detections
    assert vl.locate(detections, CAMERA, mark_map).pose is None  # bearings alone: two marks
    location = vl.locate(detections, CAMERA, mark_map, sizes=SIZES)
    assert location.method == "fix" and location.pose is not None
    error = math.hypot(location.pose.x, location.pose.y)
    assert error < 0.06 * math.hypot(distance, 0.2 * distance)
    assert error < 3 * location.pose.position_std
    assert sorted(m.id for m in location.marks if m is not None) == ["L", "R"]
    assert all(np.isfinite(location.ranges)) and all(np.isfinite(location.range_sigmas))


@pytest.mark.parametrize("pan", [-8.0, 8.0])
def test_one_mark_and_the_heading_fix_the_pose_on_either_side(pan):
    frame = synth.render_mark("wang-two-bar", 2.5, pan=pan, seed=2)
    mark_map = vl.MarkMap((vl.Mark("W", "wang-two-bar", 2.5, 0.0, 1.0, math.pi),))
    camera = vl.Camera.thesis(pan=math.radians(pan))
    detections = RECOGNIZER.recognize(frame.image).detections
    assert vl.locate(detections, camera, mark_map, sizes=SIZES).pose is None
    location = vl.locate(
        detections, camera, mark_map, sizes=SIZES, heading=(0.0, math.radians(1.0))
    )
    assert location.method == "fix"
    assert math.hypot(location.pose.x, location.pose.y) < 0.03 * 2.5
    assert location.pose.heading == 0.0
    assert location.status[0] == "used"


def test_the_heading_fix_by_hand():
    mark = vl.Mark("A", "t", 3.0, 4.0)
    pose = heading_fix(0.5, 2.0, 0.04, mark, 0.25, 0.01, sigma=0.001)
    assert (pose.x, pose.y) == pytest.approx((3.0 - 2 * math.cos(0.75), 4.0 - 2 * math.sin(0.75)))
    # along the ray the position carries the range's noise, across it the angles' times 2 m
    along = np.array([math.cos(0.75), math.sin(0.75)])
    assert along @ pose.covariance[:2, :2] @ along == pytest.approx(0.04**2)
    across = np.array([-math.sin(0.75), math.cos(0.75)])
    assert across @ pose.covariance[:2, :2] @ across == pytest.approx(4 * (0.001**2 + 0.01**2))


def test_a_map_mark_size_overrides_its_target():
    frame = synth.render_mark("wang-two-bar", 2.0, seed=8)
    detections = RECOGNIZER.recognize(frame.image).detections
    heading = (0.0, math.radians(1.0))
    plain = vl.Mark("W", "wang-two-bar", 2.0, 0.0, 1.0, math.pi)
    double = vl.Mark("W", "wang-two-bar", 2.0, 0.0, 1.0, math.pi, size=(0.254, 0.356))
    at = vl.locate(detections, CAMERA, vl.MarkMap((plain,)), sizes=SIZES, heading=heading)
    big = vl.locate(detections, CAMERA, vl.MarkMap((double,)), sizes=SIZES, heading=heading)
    i = at.status.index("used")
    assert big.ranges[i] == pytest.approx(2 * at.ranges[i], rel=1e-3)
    assert at.pose.x == pytest.approx(0.0, abs=0.05)
    assert big.pose.x == pytest.approx(2.0 - big.ranges[i], abs=1e-9)


def test_without_sizes_locate_is_unchanged():
    frame, mark_map = two_marks(2.5)
    detections = RECOGNIZER.recognize(frame.image).detections
    location = vl.locate(detections, CAMERA, mark_map)
    assert location.ranges == () and location.pose is None


def test_the_heading_is_checked():
    with pytest.raises(TypeError, match="`heading` must be \\(heading, std\\)"):
        vl.locate([], CAMERA, vl.MarkMap((vl.Mark("A", "t", 0, 0),)), sizes={}, heading=1.0)


def test_locate_json_shows_each_range_and_the_heading_option(tmp_path, capsys):
    frame = synth.render_mark("wang-two-bar", 2.5, seed=2)
    image = tmp_path / "frame.png"
    cv2.imwrite(str(image), frame.image)
    (tmp_path / "map.yaml").write_text(
        "marks:\n  - {id: W, target: wang-two-bar, x: 2.5, y: 0.0, height: 1.0, facing: 180}\n"
    )
    argv = ["locate", str(image), "--map", str(tmp_path / "map.yaml"), "--json"]
    assert main([*argv, "--heading", "0,1"]) == 0
    line = json.loads(capsys.readouterr().out)
    (det,) = [d for d in line["detections"] if d["target"] == "wang-two-bar"]
    assert det["range_m"] == pytest.approx(2.5, rel=0.03) and 0 < det["range_sigma_m"] < 0.1
    assert line["method"] == "fix" and abs(line["pose"]["x"]) < 0.08
    assert main([*argv, "--heading", "0,-1"]) == 2
    assert "--heading '0,-1': expected DEG or DEG,STD_DEG" in capsys.readouterr().err
