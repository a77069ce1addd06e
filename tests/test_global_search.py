"""Global localisation among identical marks: the coarse candidates of the search, the
honest ambiguity they give, and the protection radius of every claim."""

from __future__ import annotations

import json
import math

import mrclam
import numpy as np
import pytest

from vislandmark.pose import Pose
from vislandmark.synth.aisle import AislePath, aisle_drive, aisle_scene
from vislandmark.tracking import Tracker, locate
from vislandmark.tracking.search import CLUSTER, PoseSearch
from vislandmark.tracking.states import Why

TURN = math.radians(10.0)


def _near(poses, truth, reach=0.5, turn=TURN):
    poses = np.asarray(poses).reshape(-1, 3)
    d = np.hypot(poses[:, 0] - truth[0], poses[:, 1] - truth[1])
    dh = np.abs((poses[:, 2] - truth[2] + math.pi) % (2 * math.pi) - math.pi)
    return (d <= reach) & (dh <= turn)


def _snapshots(count=12, least=4):
    s = mrclam.read()
    rich = [i for i in range(len(s)) if len(s.bearings[i]) >= least]
    return s, rich[:: max(1, len(rich) // count)][:count]


def test_a_snapshot_among_identical_marks_is_ambiguous_with_the_truth_among_its_poses():
    s, events = _snapshots()
    cam, marks = mrclam.camera(), mrclam.mark_map()
    found = 0
    for i in events:
        loc = locate(mrclam.detections(s, i, cam), cam, marks)
        assert loc.method in ("ambiguous", "fix")
        if loc.method == "ambiguous":
            assert len(loc.hypotheses) >= 2 and loc.pose is None
            assert loc.why is Why.AMBIGUOUS and loc.count >= len(loc.hypotheses)
            assert f"{loc.count} poses fit" in loc.message
        else:
            assert loc.why is Why.USED and loc.protection_m > 0
        found += bool(_near([h.vector for h in loc.hypotheses], s.truth[i]).any())
    assert found >= 0.8 * len(events)
    lone = locate(mrclam.detections(s, events[0], cam)[:1], cam, marks)
    assert lone.pose is None and lone.method == "none" and lone.why is Why.UNDETERMINED
    empty = locate([], cam, marks)
    assert empty.why is Why.NO_DETECTIONS and empty.count == 0


def test_the_search_carries_every_proposal_and_counts_the_poses_that_fit():
    s, events = _snapshots(count=1, least=4)
    cam, marks = mrclam.camera(), mrclam.mark_map()
    tracker = Tracker(marks, cam, confirm_frames=0)
    record = tracker.step(mrclam.detections(s, events[0], cam), 0.0)
    line = json.loads(json.dumps(record.to_json()))
    assert record.state == "ambiguous" and record.pose is None
    assert line["hypotheses"] == record.count > len(line["candidates"]) >= 2
    assert len(tracker.search) >= record.count
    assert sum(c["probability"] for c in line["candidates"]) <= 1.0 + 1e-9


def test_a_moving_vehicle_among_identical_marks_never_claims_a_wrong_pose():
    s = mrclam.read()
    cam, marks = mrclam.camera(), mrclam.mark_map()
    tracker = Tracker(marks, cam, odometry=mrclam.odometry(s))
    for i in range(0, len(s), 2):
        r = tracker.step(mrclam.detections(s, i, cam), float(s.stamps[i]), frame=i)
        if r.pose is not None:
            assert _near(r.pose.vector, s.truth[i], reach=0.6)[0], i
        else:
            assert r.state in ("ambiguous", "starting")


def test_candidates_move_with_the_odometry_and_merge_by_pose():
    search = PoseSearch()
    poses = np.array([[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [5.0, 5.0, 1.0]])
    search.update(poses, lambda p: 2.0 - 0.2 * p[:, 0])
    assert len(search) == 2  # the first two share a cell of the grid
    search.move(1.0, 0.0)
    np.testing.assert_allclose(search.poses[0], [1.0, 0.0, 0.0])
    heads, probs, sizes = search.clusters()
    assert len(heads) == 2 and math.isclose(probs.sum(), 1.0)
    assert probs[0] == pytest.approx(1 / (1 + math.exp(-1.0)))
    fresh = np.array([[1.05, 0.02, 0.01]])  # a new proposal re-anchors the moved candidate
    search.update(fresh, lambda p: np.zeros(len(p)))
    assert len(search) == 2 and np.allclose(search.poses[:, :2].min(axis=0), [1.05, 0.02])
    assert search.scores.max() == pytest.approx(2.0)
    assert CLUSTER[0] > 0


@pytest.mark.parametrize("heights", ["coded", "equal"])
def test_every_claim_holds_its_protection_radius(heights):
    path = AislePath(start=2.0, end=9.5, forward_s=16.0, reverse_s=6.0, back=7.0)
    drive = aisle_drive(
        aisle_scene(14, heights=heights) if heights == "coded" else aisle_scene(14), path
    )
    for prior in (None, Pose(*drive.truth[0], np.diag([0.01, 0.01, math.radians(2) ** 2]))):
        tracker = Tracker(drive.mark_map(), drive.camera, odometry=drive.odometry, prior=prior)
        claims = 0
        for i, stamp in enumerate(drive.stamps):
            r = tracker.step(drive.truth_detections(i), stamp)
            if r.pose is None:
                assert r.protection_m is None and r.to_json()["pose"] is None
                continue
            claims += 1
            t = drive.truth[i]
            error = math.hypot(r.pose.x - t[0], r.pose.y - t[1])
            assert 0.0 < r.protection_m and error <= r.protection_m, (i, error, r.protection_m)
            assert r.protection_m >= 3.0 * math.sqrt(
                max(np.linalg.eigvalsh(r.pose.covariance[:2, :2]))
            )
            assert r.to_json()["pose"]["protection_m"] == round(r.protection_m, 4)
        assert claims > 50


def test_the_track_line_states_the_protection_radius_and_the_poses_that_fit():
    from vislandmark.cli.track import format_record

    path = AislePath(start=2.0, end=9.5, forward_s=16.0, reverse_s=6.0, back=7.0)
    drive = aisle_drive(aisle_scene(14), path)
    tracker = Tracker(drive.mark_map(), drive.camera, odometry=drive.odometry)
    lines = {}
    for i, stamp in enumerate(drive.stamps[:60]):
        r = tracker.step(drive.truth_detections(i), stamp)
        lines.setdefault(str(r.state), (r, format_record(r)))
    r, line = lines["ambiguous"]
    assert f"no pose: {r.count or len(r.hypotheses)} poses fit" in line
    tracked = Tracker(
        drive.mark_map(),
        drive.camera,
        odometry=drive.odometry,
        prior=Pose(*drive.truth[0], np.diag([0.01, 0.01, math.radians(2) ** 2])),
    ).step(drive.truth_detections(0), drive.stamps[0])
    assert f"within {tracked.protection_m:.3f} m" in format_record(tracked)
