"""``survey``: rendered drives in, the map of every mark out, against the scenes' truth."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

pytest.importorskip("gtsam")

import vislandmark as vl
from vislandmark.cli import main
from vislandmark.pose import MarkMap, Pose
from vislandmark.sources import CapturedFrame
from vislandmark.synth import simulate_drive
from vislandmark.synth.aisle import AislePath, aisle_drive, aisle_scene
from vislandmark.tracking import Tracker

KNOWN = ("Q3", "Q4", "Q7")

FORWARD_FRAMES = 100
"""The aisle's frames driving forwards (the drive then reverses)."""


def _frames(drive):
    return [CapturedFrame(i, float(s), drive.image(i), "sim") for i, s in enumerate(drive.stamps)]


def _aisle(heights: str):
    drive = aisle_drive(
        aisle_scene(14, heights=heights),
        AislePath(reverse_s=6.0),
        fps=10.0,
        camera_height=0.8,
    )
    return drive, _frames(drive)


@pytest.fixture(scope="module")
def coded():
    """An aisle of 14 identical marks at coded heights (the heights tell them apart)."""
    return _aisle("coded")


@pytest.fixture(scope="module")
def equal():
    """An aisle of 14 identical marks at one height."""
    return _aisle("equal")


def _known(drive, ids=KNOWN) -> MarkMap:
    return MarkMap(tuple(m for m in drive.mark_map().marks if m.id in ids))


def _start(drive, std_xy, std_deg, offset=(0.0, 0.0, 0.0)) -> Pose:
    x, y, h = drive.truth[0] + np.asarray(offset)
    return Pose(x, y, h, np.diag([std_xy**2, std_xy**2, math.radians(std_deg) ** 2]))


def _nearest(truth: MarkMap, mark):
    real = min(truth.marks, key=lambda m: math.hypot(m.x - mark.x, m.y - mark.y))
    return real, math.hypot(real.x - mark.x, real.y - mark.y)


def _check_map(drive, result, known):
    """Every placed mark near a real one, each real one placed once, the known ones unchanged,
    the stated std consistent with the error."""
    truth = drive.mark_map()
    assert result.map.marks[: len(known.marks)] == known.marks
    placed = result.placed
    assert len(placed) >= 4
    found = [_nearest(truth, m) for m in placed]
    assert max(e for _, e in found) <= 0.15, [(m.id, r.id, e) for m, (r, e) in zip(placed, found)]
    good = [e for m, (_, e) in zip(placed, found) if m.parallax >= math.radians(10)]
    assert max(good) <= 0.05 and np.median(good) <= 0.02
    real_ids = [r.id for r, _ in found]
    assert len(set(real_ids)) == len(real_ids), real_ids
    assert not set(real_ids) & {m.id for m in known.marks}
    for m, (r, _) in zip(placed, found):
        d = np.array([m.x - r.x, m.y - r.y])
        assert d @ np.linalg.solve(m.covariance, d) <= 13.8, (m.id, d, m.std)  # 99.9 %, 2 dof
        assert m.target == r.target


def test_three_known_marks_and_a_loose_start_place_the_rest_of_the_coded_aisle(coded):
    drive, frames = coded
    known = _known(drive)
    start = _start(drive, 0.5, 10.0, offset=(0.3, -0.2, math.radians(6)))
    result = vl.survey(frames, known, camera=drive.camera, odometry=drive.odometry, prior=start)
    _check_map(drive, result, known)
    seen = {m.id for m in result.marks if m.known}
    assert seen == set(KNOWN)


def test_known_marks_named_as_the_survey_names_new_ones_keep_their_names(coded):
    """A known mark is known by its type, not by how its id is spelled."""
    drive, frames = coded
    names = {"Q3": "m1", "Q4": "m2", "Q7": "N1"}
    known = MarkMap(tuple(dataclasses.replace(m, id=names[m.id]) for m in _known(drive).marks))
    start = _start(drive, 0.5, 10.0, offset=(0.3, -0.2, math.radians(6)))
    result = vl.survey(frames, known, camera=drive.camera, odometry=drive.odometry, prior=start)
    assert result.map.marks[: len(known.marks)] == known.marks
    assert {m.id for m in result.marks if m.known} == set(names.values())
    assert not {m.id for m in result.placed} & set(names.values())
    real = [_nearest(drive.mark_map(), m)[0].id for m in result.placed]
    assert len(set(real)) == len(real) >= 4 and not set(real) & set(names)


def test_without_a_start_the_tracker_over_the_known_marks_places_the_drive(coded):
    drive, frames = coded
    frames = frames[:FORWARD_FRAMES]
    known = _known(drive)
    result = vl.survey(frames, known, camera=drive.camera, odometry=drive.odometry)
    assert {m.id for m in result.marks if m.known} == set(KNOWN)
    truth = drive.mark_map()
    found = [_nearest(truth, m) for m in result.placed]
    assert len(found) >= 4 and max(e for _, e in found) <= 0.15
    real = [r.id for r, _ in found]
    assert len(set(real)) == len(real) and not set(real) & set(KNOWN)
    err = [math.hypot(*(result.poses[k, :2] - drive.truth[k, :2])) for k in range(len(frames))]
    # placed among identical marks 0.7 m apart: a drive put one mark along would be 0.7 m off
    assert np.median(err) <= 0.1


def test_identical_marks_are_refused_when_the_start_cannot_tell_them_apart(equal):
    drive, frames = equal
    known = _known(drive)
    loose = _start(drive, 0.5, 10.0)
    with pytest.raises(ValueError, match="fit more than one of the marks the drive saw"):
        vl.survey(frames, known, camera=drive.camera, odometry=drive.odometry, prior=loose)
    tight = _start(drive, 0.1, 2.0, offset=(0.05, 0.0, math.radians(1)))
    result = vl.survey(frames, known, camera=drive.camera, odometry=drive.odometry, prior=tight)
    _check_map(drive, result, known)


def test_tracking_on_the_surveyed_map_is_as_good_as_on_the_true_one(coded):
    drive, frames = coded
    known = _known(drive)
    start = _start(drive, 0.2, 4.0)
    surveyed = vl.survey(
        frames, known, camera=drive.camera, odometry=drive.odometry, prior=start
    ).map
    recognizer = vl.Recognizer(vl.builtin_targets())
    found = [recognizer.recognize(f.image).detections for f in frames]

    def median_error(mark_map):
        tracker = Tracker(
            mark_map,
            drive.camera,
            odometry=drive.odometry,
            prior=_start(drive, 0.05, 1.0),
            recognized=[t.name for t in recognizer.targets],
        )
        records = [tracker.step(d, f.timestamp, frame=f.index) for d, f in zip(found, frames)]
        err = [
            math.hypot(r.pose.x - drive.truth[r.frame][0], r.pose.y - drive.truth[r.frame][1])
            for r in records
            if r.pose is not None
        ]
        assert len(err) >= 0.9 * len(frames)
        return float(np.median(err))

    assert median_error(surveyed) <= 1.5 * median_error(drive.mark_map()) + 0.005


def test_the_lab_drive_from_its_start_alone_places_no_phantom():
    drive = simulate_drive(15.0, 10.0, seed=1)
    x, y, h = drive.truth[0]
    start = Pose(x, y, h, np.diag([1e-4, 1e-4, math.radians(0.1) ** 2]))
    frames = _frames(drive)
    result = vl.survey(frames, None, camera=drive.camera, odometry=drive.odometry, prior=start)
    truth = drive.mark_map()
    assert result.placed
    for m in result.placed:
        real, e = _nearest(truth, m)
        assert e <= 0.15, (m.id, real.id, e)
    ids = [_nearest(truth, m)[0].id for m in result.placed]
    assert len(set(ids)) == len(ids)


def test_survey_needs_odometry_and_a_start_or_known_marks(coded):
    drive, frames = coded
    with pytest.raises(ValueError, match="odometry"):
        vl.survey(frames[:5], _known(drive), camera=drive.camera)
    with pytest.raises(ValueError, match="start pose .*or known marks"):
        vl.survey(frames[:5], None, camera=drive.camera, odometry=drive.odometry)


def test_the_command_surveys_a_recorded_drive(coded, tmp_path, capsys):
    drive, _ = coded
    pytest.importorskip("rosbags")
    from vislandmark.apps import record_drive

    bag = tmp_path / "drive.mcap"
    record_drive(drive, bag)
    known = tmp_path / "known.yaml"
    _known(drive).save(known)
    camera = tmp_path / "camera.yaml"
    drive.camera.save(camera)
    x, y, h = drive.truth[0]
    out = tmp_path / "map.yaml"
    args = [
        "survey",
        str(bag),
        "--known",
        str(known),
        f"--prior={x:.3f},{y:.3f},{math.degrees(h):.2f},0.3,5",
        "--camera",
        str(camera),
        "-o",
        str(out),
        "--json",
        "--no-progress",
    ]
    assert main(args) == 0
    report = json.loads(capsys.readouterr().out)
    surveyed = MarkMap.load(out)
    placed = [m for m in surveyed.marks if m.id not in KNOWN]
    assert len(placed) == sum(not m["known"] for m in report["marks"]) >= 4
    assert all(m.std is not None and m.seen >= 3 for m in placed)
    # the map is not overwritten, and a survey without a start or known marks is refused
    assert main(args) == 2
    assert "already exists" in capsys.readouterr().err
    assert main(["survey", str(bag), "-o", str(tmp_path / "other.yaml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--known" in err and "--prior" in err
