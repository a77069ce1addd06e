"""From simulated frames to the vehicle pose: recognition, bearings, association, resection."""

import dataclasses
import math

import pytest

import vislandmark as vl
from vislandmark import synth


@pytest.fixture(scope="module")
def lab():
    scene, view, options = synth.lab_scene("lab")
    return scene, view, options, scene.mark_map(), vl.Recognizer(vl.builtin_targets())


@pytest.mark.parametrize("dx, dy", [(0.0, 0.0), (-0.5, 0.0), (0.0, -0.5)])
def test_pose_from_recognised_marks_within_5_cm_and_half_a_degree(lab, dx, dy):
    scene, view, options, marks, recognizer = lab
    here = dataclasses.replace(view, x=view.x + dx, y=view.y + dy)
    frame = synth.render(scene, here, seed=3, **options)
    assert all(3.0 <= t.distance <= 5.0 for t in frame.truth)
    result = recognizer.recognize(frame.image)
    location = vl.locate(result.detections, here.camera, marks, sigma=math.radians(0.05))
    assert location.pose is not None, location.message
    assert len(location.used) >= 3
    error = math.hypot(location.pose.x - here.x, location.pose.y - here.y)
    assert error < 0.05
    assert abs(math.degrees(location.pose.heading - here.heading)) < 0.5


def test_demo_prints_detections_pose_and_writes_files(tmp_path, capsys):
    from vislandmark.cli import main

    assert main(["demo", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "pose from" in out and "true pose" in out
    for name in ("frame.png", "overlay.png", "line.png", "map.yaml"):
        assert (tmp_path / name).stat().st_size > 0
    assert len(vl.MarkMap.load(tmp_path / "map.yaml")) >= 3


def test_locate_command_on_the_demo_frame(tmp_path, capsys):
    import json

    from vislandmark.cli import main

    main(["demo", "--out", str(tmp_path)])
    capsys.readouterr()
    status = main(
        [
            "locate",
            str(tmp_path / "frame.png"),
            "--map",
            str(tmp_path / "map.yaml"),
            "--sigma",
            "0.05",
            "--json",
        ]
    )
    obj = json.loads(capsys.readouterr().out)
    view = synth.lab_scene("lab")[1]
    assert status == 0 and obj["method"] == "fix" and obj["reason"] == "used"
    error = math.hypot(obj["pose"]["x"] - view.x, obj["pose"]["y"] - view.y)
    assert error < 0.05 and error <= obj["pose"]["protection_m"]
    assert obj["poses_fit"] >= 1
    assert sum(d["status"] == "used" for d in obj["detections"]) >= 3
    status = main(
        ["locate", str(tmp_path / "frame.png"), "--map", str(tmp_path / "map.yaml")]
        + ["--sigma", "0.05", "--json", "--integrity-risk", "1e-6"]
    )
    strict = json.loads(capsys.readouterr().out)
    assert status == 0 and strict["pose"]["protection_m"] > obj["pose"]["protection_m"]


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--map", "{tmp}/none.yaml"], "none.yaml: no such file"),
        (["--map", "{tmp}/map.yaml", "--prior", "1,2"], "--prior '1,2': expected X,Y,HEADING"),
        (["--map", "{tmp}/map.yaml", "--camera", "{tmp}/map.yaml"], "map.yaml"),
        (["--map", "{tmp}/map.yaml", "--sigma", "0"], "--sigma 0.0"),
        (["--map", "{tmp}/map.yaml", "--integrity-risk", "2"], "--integrity-risk 2.0"),
    ],
)
def test_locate_bad_input_exits_2(tmp_path, capsys, argv, message):
    from vislandmark.cli import main

    main(["demo", "--out", str(tmp_path)])
    capsys.readouterr()
    argv = [a.format(tmp=tmp_path) for a in argv]
    status = main(["locate", str(tmp_path / "frame.png"), *argv])
    err = capsys.readouterr().err
    assert status == 2 and message in err and len(err.strip().splitlines()) == 1
