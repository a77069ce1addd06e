"""The tracker on aisles of repeated marks: association, honest ambiguity, identity.

The detections are the drive's marks projected through its camera (``Drive.truth_detections``)
with pixel noise and dropped finds, not the recognizer's: these tests are of the tracker, and
run in a fraction of a second per drive. Every used detection carries the mark it truly is, so
each test checks identities as well as poses.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from vislandmark.pose import Mark, MarkMap, Pose
from vislandmark.synth import simulate_drive
from vislandmark.synth.aisle import AislePath, aisle_drive, aisle_scene
from vislandmark.tracking import Tracker
from vislandmark.tracking.motion import Odometry

CHI2_3_95 = 7.815
"""The chi-square 95 % quantile for 3 degrees of freedom."""

FPS = 10.0


def _projected(drive, noise_px=1.0, drop=0.1, seed=0):
    """Per frame, the truth detections of the mapped targets with pixel noise, some dropped."""
    rng = np.random.default_rng(seed)
    targets = {m.target for m in drive.mark_map().marks}
    frames = []
    for i in range(len(drive)):
        found = []
        for d in drive.truth_detections(i):
            if d.target not in targets or rng.random() < drop:
                continue
            du, dv = rng.normal(0, noise_px, 2)
            found.append(dataclasses.replace(d, center=(d.center[0] + du, d.center[1] + dv)))
        frames.append(found)
    return frames


def _aisle(kind: str):
    scene = {
        "coded": aisle_scene(14, heights="coded"),
        "equal": aisle_scene(14),
        "gap": aisle_scene(14, heights="coded", gap_after=5),
        "distractor": aisle_scene(14, heights="coded", distractor=4),
    }[kind]
    path = (
        AislePath(start=1.0, end=11.5, forward_s=22.0)
        if kind == "gap"
        else AislePath(start=2.0, end=9.5, forward_s=16.0, reverse_s=6.0, back=7.0)
    )
    return aisle_drive(scene, path, fps=FPS, camera_height=0.8)


@pytest.fixture(scope="module", params=["coded", "equal", "gap", "distractor"])
def aisle(request):
    drive = _aisle(request.param)
    return request.param, drive, _projected(drive)


def _run(drive, frames, prior=None, mark_map=None, odometry=None, camera=None):
    tracker = Tracker(
        drive.mark_map() if mark_map is None else mark_map,
        drive.camera if camera is None else camera,
        odometry=drive.odometry if odometry is None else odometry,
        prior=prior,
    )
    return [tracker.step(d, drive.stamps[i], frame=i) for i, d in enumerate(frames)]


def _prior(drive, std_xy, std_heading_deg, offset=(0.0, 0.0, 0.0)):
    x, y, h = drive.truth[0] + np.asarray(offset)
    cov = np.diag([std_xy**2, std_xy**2, math.radians(std_heading_deg) ** 2])
    return Pose(float(x), float(y), float(h), cov)


def _nees(pose, truth) -> float:
    """The squared Mahalanobis distance of the truth (x, y, heading) from a pose."""
    e = pose.vector - truth
    e[2] = (e[2] + math.pi) % (2 * math.pi) - math.pi
    return float(e @ np.linalg.solve(pose.covariance, e))


def _errors(drive, records):
    """Per claimed record: (frame, position error m, NEES of (x, y, heading))."""
    out = []
    for r in records:
        if r.pose is None:
            continue
        e = r.pose.vector - drive.truth[r.frame]
        out.append((r.frame, math.hypot(e[0], e[1]), _nees(r.pose, drive.truth[r.frame])))
    return np.array(out).reshape(-1, 3)


def _wrong_identities(records, frames):
    """(frame, detection's true mark, mark it was used as) for every detection used as another
    mark than the one it is."""
    return [
        (r.frame, frames[r.frame][i].mark, m.id)
        for r in records
        for i, m in enumerate(r.marks)
        if m is not None and m.id != frames[r.frame][i].mark
    ]


def test_with_the_true_start_every_frame_is_claimed_within_centimetres(aisle):
    kind, drive, frames = aisle
    records = _run(drive, frames, _prior(drive, 0.1, 2.0))
    err = _errors(drive, records)
    assert len(err) == len(frames), {r.state for r in records}
    assert np.median(err[:, 1]) <= 0.03
    assert np.percentile(err[:, 1], 95) <= (0.12 if kind == "gap" else 0.08)
    assert np.mean(err[:, 2] <= CHI2_3_95) >= 0.95
    assert _wrong_identities(records, frames) == []


def test_without_a_start_no_claimed_pose_is_confidently_wrong(aisle):
    kind, drive, frames = aisle
    records = _run(drive, frames)
    err = _errors(drive, records)
    assert _wrong_identities(records, frames) == []
    assert np.mean(err[:, 2] <= CHI2_3_95) >= 0.95
    assert err[:, 2].max() <= 16.3  # chi-square 99.9 %, 3 dof
    first = int(err[0, 0])
    if kind == "equal":
        # identical marks at one height: the row's pattern repeats until its end comes in view
        end = drive.mark_map().marks[-1].x
        seen_end = next(i for i in range(len(frames)) if any(d.mark == "Q13" for d in frames[i]))
        assert first >= seen_end - 1, (first, seen_end, end)
        ambiguous = [r for r in records[:first] if r.state == "ambiguous"]
        assert len(ambiguous) >= first // 2
        for r in ambiguous:  # the truth is among the candidates
            d2 = [_nees(p, drive.truth[r.frame]) for p in r.hypotheses]
            assert min(d2) <= 16.3, (r.frame, d2)
    else:
        # coded heights (and a gap, a distractor off the map) tell the marks apart
        assert first <= 3 * FPS, first
        assert all(r.pose is not None for r in records[first:]), [
            (r.frame, r.state) for r in records[first:] if r.pose is None
        ]


def test_a_loose_start_on_identical_marks_is_ambiguous_not_wrong():
    drive = _aisle("equal")
    frames = _projected(drive, seed=3)
    records = _run(drive, frames, _prior(drive, 0.5, 10.0, offset=(0.3, -0.2, math.radians(5))))
    err = _errors(drive, records)
    assert err[:, 2].max() <= 16.3
    assert np.all(err[:, 1] < 0.3)
    assert _wrong_identities(records, frames) == []
    assert any(r.state == "ambiguous" for r in records)


def test_the_distractor_off_the_map_is_never_used():
    drive = _aisle("distractor")
    frames = _projected(drive, seed=1)
    assert any(d.mark == "X1" for f in frames for d in f)
    beside = [i for i, f in enumerate(frames) if any(d.mark == "X1" for d in f)]
    for prior in (None, _prior(drive, 0.1, 2.0)):
        records = _run(drive, frames, prior)
        used = [m.id for r in records for m in r.marks if m is not None]
        assert "X1" not in used
        assert _wrong_identities(records, frames) == []
        claimed = [records[i].pose is not None for i in beside]
        assert all(claimed) if prior else np.mean(claimed) >= 0.95


def test_the_track_is_consistent_over_seeds():
    drive = _aisle("coded")
    nees = np.concatenate(
        [_errors(drive, _run(drive, _projected(drive, seed=s)))[:, 2] for s in range(4)]
    )
    assert np.mean(nees <= CHI2_3_95) >= 0.95


def test_on_the_lab_drive_the_true_start_is_no_worse_than_none():
    drive = simulate_drive(30.0, FPS, seed=2)
    frames = _projected(drive, seed=2)
    free = _errors(drive, _run(drive, frames))
    started = _errors(drive, _run(drive, frames, _prior(drive, 0.01, 0.5)))
    assert len(started) >= len(free)
    assert np.median(started[:, 1]) <= 1.2 * np.median(free[:, 1]) + 0.005
    assert np.percentile(started[:, 1], 95) <= 1.2 * np.percentile(free[:, 1], 95) + 0.01


@pytest.mark.parametrize("start", [None, "true"])
def test_a_thousand_far_marks_leave_the_track_unchanged(start):
    drive = _aisle("coded")
    frames = _projected(drive)
    base = drive.mark_map()
    # without a start, far marks of the aisle's own target would be honest rivals (the frame
    # alone cannot tell the aisle from another row like it): those are of another target
    target = "gray-squares-a" if start else "wang-two-bar"
    far = tuple(
        Mark(f"F{i}", target, 200.0 + 0.7 * (i % 40), 50.0 + 3.0 * (i // 40), 1.1)
        for i in range(1000)
    )
    big = MarkMap(base.marks + far)
    prior = _prior(drive, 0.1, 2.0) if start else None
    a = _run(drive, frames, prior, mark_map=base)
    b = _run(drive, frames, prior, mark_map=big)
    assert [r.state for r in a] == [r.state for r in b]
    for ra, rb in zip(a, b):
        if ra.pose is not None:
            assert np.allclose(ra.pose.vector, rb.pose.vector, atol=1e-9)


def _mirrored(detection, cx: float):
    """The detection in the image mirrored about the column ``cx``."""
    u, v = detection.center
    x0, y0, x1, y1 = detection.box
    return dataclasses.replace(
        detection, center=(2 * cx - u, v), box=(2 * cx - x1, y0, 2 * cx - x0, y1)
    )


def test_the_mirrored_aisle_gives_the_mirrored_track():
    drive = _aisle("coded")
    frames = _projected(drive)
    camera = drive.camera
    flip = np.diag([1.0, -1.0, -1.0])
    mirrored_map = MarkMap(
        tuple(
            dataclasses.replace(m, y=-m.y, facing=None if m.facing is None else -m.facing)
            for m in drive.mark_map().marks
        )
    )
    odo = drive.odometry
    mirrored_odo = Odometry(odo.stamp, odo.x, -np.asarray(odo.y), -np.asarray(odo.heading))
    mirrored_camera = dataclasses.replace(camera, pan=-camera.pan)
    mirrored_frames = [[_mirrored(d, camera.cx) for d in f] for f in frames]
    prior = _prior(drive, 0.1, 2.0)
    mirrored_prior = Pose(prior.x, -prior.y, -prior.heading, flip @ prior.covariance @ flip)
    a = _run(drive, frames, prior)
    b = _run(
        drive,
        mirrored_frames,
        mirrored_prior,
        mark_map=mirrored_map,
        odometry=mirrored_odo,
        camera=mirrored_camera,
    )
    assert [r.state for r in a] == [r.state for r in b]
    for ra, rb in zip(a, b):
        assert np.allclose(flip @ ra.pose.vector, rb.pose.vector, atol=1e-6)
        assert np.allclose(flip @ ra.pose.covariance @ flip, rb.pose.covariance, atol=1e-9)
        assert [m and m.id for m in ra.marks] == [m and m.id for m in rb.marks]


def test_a_vehicle_standing_still_does_not_grow_confident_on_one_view():
    drive = _aisle("coded")
    frames = _projected(drive, drop=0.0)
    stamps = drive.stamps[0] + np.arange(40) / FPS
    still = Odometry(stamps, np.zeros(40), np.zeros(40), np.zeros(40))
    tracker = Tracker(drive.mark_map(), drive.camera, odometry=still, prior=_prior(drive, 0.3, 5))
    records = [tracker.step(frames[0], s, frame=i) for i, s in enumerate(stamps)]
    first, last = records[0].pose.covariance, records[-1].pose.covariance
    assert np.trace(last[:2, :2]) >= 0.9 * np.trace(first[:2, :2])


def test_a_still_vehicle_whose_detections_change_keeps_each_frames_own_pairs():
    drive = _aisle("coded")
    frames = _projected(drive, drop=0.0)
    many = next(f for f in frames if len(f) >= 3)
    stamps = drive.stamps[0] + np.arange(6) / FPS
    still = Odometry(stamps, np.zeros(6), np.zeros(6), np.zeros(6))
    tracker = Tracker(drive.mark_map(), drive.camera, odometry=still, prior=_prior(drive, 0.3, 5))
    odd = dataclasses.replace(many[0], center=(20.0, 20.0), box=(10.0, 10.0, 30.0, 30.0))
    used = 0
    for k, s in enumerate(stamps):
        shown = [odd, *many] if k % 2 == 0 else [odd, many[0]]
        r = tracker.step(shown, s, frame=k)
        assert len(r.marks) == len(r.reasons) == len(shown)
        assert r.marks[0] is None and r.reasons[0]
        for d, m in zip(shown[1:], r.marks[1:]):
            assert m is None or m.id == d.mark, (k, d.mark, m.id)
        used += len(r.used)
    assert used >= len(many)


def test_an_ambiguous_record_lists_its_candidates_in_json():
    drive = _aisle("equal")
    records = _run(drive, _projected(drive))
    ambiguous = [r for r in records if r.state == "ambiguous"]
    for r in (ambiguous[0], next(r for r in ambiguous if r.count is None)):
        line = json.loads(json.dumps(r.to_json()))
        assert line["state"] == "ambiguous" and line["method"] == "ambiguous"
        assert line["pose"] is None and line["marks"] == []
        listed = sum(c["probability"] for c in line["candidates"])
        if r.count is None:  # the hypotheses, all listed
            assert line["hypotheses"] == len(line["candidates"]) >= 2
            assert math.isclose(listed, 1.0, abs_tol=1e-3)
        else:  # the global search's poses, the best listed and all counted
            assert line["hypotheses"] == r.count > len(line["candidates"]) >= 2
            assert listed <= 1.0 + 1e-3
        assert {"x", "y", "heading_deg", "std"} <= set(line["candidates"][0])
        assert all(u["reason"].startswith("ambiguous") for u in line["unused"])


def test_the_tracker_refuses_what_cannot_be_right():
    drive = _aisle("coded")
    with pytest.raises(ValueError, match="target 'gray-squares-a', which is not recognised"):
        Tracker(drive.mark_map(), drive.camera, recognized=["wang-two-bar"])
    tracker = Tracker(drive.mark_map(), drive.camera, odometry=drive.odometry)
    tracker.step([], drive.stamps[1])
    with pytest.raises(ValueError, match="stamp"):
        tracker.step([], drive.stamps[0])
    with pytest.raises(TypeError, match=r"detections\[0\]\.center"):
        tracker.step([dataclasses.replace(_projected(drive)[5][0], center=None)], drive.stamps[2])
