"""A measured range is one more row of the sighting model everywhere the tracker estimates a
pose: the filter's update, the gate of a pairing, the proposals of two marks, the fit that
verifies them; against hand-computed expectations and the real MRCLAM ranges."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import mrclam
import numpy as np
import pytest

from vislandmark import Camera, Pose, Tracker
from vislandmark.pose import Mark, MarkMap
from vislandmark.pose.geometry import predict_bearings
from vislandmark.pose.index import MarkIndex
from vislandmark.tracking import AssociationModel, PoseFilter, locate
from vislandmark.tracking.candidates import frame_candidates
from vislandmark.tracking.proposals import propose
from vislandmark.tracking.sightings import Sightings, mark_ranges, paired_measurements

CHI2_3_997 = 14.16


@dataclass(frozen=True)
class Seen:
    target: str
    center: tuple[float, float]
    range_m: float | None = None
    range_sigma_m: float | None = None


def _seen(camera, pose, marks, ranges=None, sigma=0.05):
    """Detections of ``marks`` (Mark) from ``pose``: each bearing's pixel on the middle row,
    and each range with ``sigma`` of it where ``ranges`` gives one."""
    xy = np.array([m.xy for m in marks])
    b = predict_bearings(np.asarray(pose), xy)
    u = camera.cx - camera.fx * np.tan(b)
    ranges = [None] * len(marks) if ranges is None else ranges
    return [
        Seen(m.target, (float(ui), float(camera.cy)), r, None if r is None else sigma * r)
        for m, ui, r in zip(marks, u, ranges)
    ]


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_a_range_moves_the_pose_along_the_line_to_its_mark_by_the_kalman_gain(side):
    """Prior at the origin with variance 0.04 m^2 along x; a mark at (5 side, 0) measured
    at 4.5 m with sigma 0.1 m: x moves by 0.5 P / (P + r) toward the mark, y not at all."""
    prior = Pose(0.0, 0.0, 0.0 if side > 0 else math.pi, np.diag([0.04, 0.04, 1e-6]))
    f = PoseFilter(prior)
    mark = [[5.0 * side, 0.0]]
    bearing = predict_bearings(prior.vector, np.array(mark))
    f.update_many(bearing, mark, ranges=[4.5], range_sigma=[0.1], iterate=False)
    expected = 0.5 * 0.04 / (0.04 + 0.01)
    assert f.mean[0] == pytest.approx(side * expected, abs=1e-9)
    assert f.mean[1] == pytest.approx(0.0, abs=1e-9)
    assert f.pose_covariance[0, 0] == pytest.approx(0.04 * 0.01 / 0.05, rel=1e-6)


def test_a_range_tells_apart_identical_marks_on_one_bearing():
    marks = MarkMap([Mark("near", "t", 2.0, 0.0), Mark("far", "t", 4.0, 0.05)])
    index, camera, model = MarkIndex(marks), Camera.thesis(), AssociationModel()
    pose = np.array([0.0, 0.0, 0.0])
    cov = np.diag([0.01, 0.01, math.radians(2.0) ** 2])[None]
    far = marks.marks[1]
    for ranges, fits in ((None, {"near", "far"}), ([4.0], {"far"}), ([2.0], {"near"})):
        found = _seen(camera, pose, [far], ranges)
        sightings = Sightings.from_detections(found, camera)
        cands = frame_candidates(sightings, index, pose[None], cov, camera, model)
        assert {index.marks[k].id for k in cands.fits(0, 0)} == fits


def test_detections_that_carry_a_range_give_it_and_bad_ones_are_named():
    camera = Camera.thesis()
    found = [Seen("t", (200.0, 240.0), 3.0, 0.1), Seen("t", (300.0, 240.0))]
    sightings = Sightings.from_detections(found, camera)
    assert sightings.range[0] == 3.0 and sightings.range_sigma[0] == 0.1
    assert math.isnan(sightings.range[1]) and math.isnan(sightings.range_sigma[1])
    with pytest.raises(ValueError, match=r"detections\[0\].*range_sigma_m"):
        Sightings.from_detections([Seen("t", (200.0, 240.0), 3.0, None)], camera)
    with pytest.raises(ValueError, match=r"detections\[0\]"):
        Sightings.from_detections([Seen("t", (200.0, 240.0), -3.0, 0.1)], camera)


def _steps(marks, truth, ranged, frames=6):
    camera = Camera.thesis()
    xy = np.array([m.xy for m in marks.marks])
    rho = list(np.hypot(*(xy - truth[:2]).T)) if ranged else None
    tracker = Tracker(marks, camera, recognized=["t", "u"])
    for k in range(frames):
        rec = tracker.step(_seen(camera, truth, marks.marks, rho, 0.02), 0.1 * k)
    return rec


@pytest.mark.parametrize("truth", [(0.2, -0.1, 0.1), (0.1, 0.3, -0.15)])
def test_two_marks_with_ranges_give_a_pose_that_bearings_cannot(truth):
    """Two marks: bearings leave a circle of poses; with the ranges one pose is born,
    verified and claimed within centimetres of the truth, on either side of the axis."""
    truth = np.array(truth)
    marks = MarkMap([Mark("A", "t", 3.5, 0.5), Mark("B", "u", 4.0, -0.4)])
    assert _steps(marks, truth, ranged=False).pose is None
    pose = _steps(marks, truth, ranged=True).pose
    assert pose is not None
    assert math.hypot(pose.x - truth[0], pose.y - truth[1]) < 0.05
    e = pose.vector - truth
    assert e @ np.linalg.solve(pose.covariance, e) < CHI2_3_997


def test_two_identical_marks_with_ranges_are_ambiguous_between_the_two_ways_round():
    """The same two marks of one target: each way round fits the bearings and ranges
    exactly, so no pose is claimed, and the truth is among the poses listed."""
    truth = np.array([0.2, -0.1, 0.1])
    marks = MarkMap([Mark("A", "t", 3.5, 0.5), Mark("B", "t", 4.0, -0.4)])
    rec = _steps(marks, truth, ranged=True)
    assert rec.pose is None and rec.state == "ambiguous"
    listed = np.array([p.vector for p in rec.hypotheses])
    assert len(listed) >= 2
    assert np.min(np.hypot(*(listed[:, :2] - truth[:2]).T)) < 0.05


def test_the_real_ranges_claim_the_identical_marks_from_no_start_and_none_beyond_3_sigma():
    """The MRCLAM excerpt with its ids dropped: bearings alone never claim a pose; with the
    dataset's ranges (5 % stated) most frames are claimed, each within its 3 sigma."""
    s = mrclam.read()
    cam, marks = mrclam.camera(), mrclam.mark_map()
    claimed = {}
    for ranged in (False, True):
        tracker = Tracker(marks, cam, odometry=mrclam.odometry(s))
        claimed[ranged], beyond, frames = 0, 0, range(0, len(s), 3)
        for i in frames:
            found = mrclam.detections(s, i, cam, ranges=ranged)
            r = tracker.step(found, float(s.stamps[i]), frame=i)
            if r.pose is None:
                continue
            claimed[ranged] += 1
            e = r.pose.vector - s.truth[i]
            e[2] = (e[2] + math.pi) % (2 * math.pi) - math.pi
            beyond += e @ np.linalg.solve(r.pose.covariance, e) > CHI2_3_997
            assert math.hypot(e[0], e[1]) < 0.2
        assert beyond == 0
    assert claimed[False] == 0
    assert claimed[True] >= 0.6 * len(frames)


def test_the_information_step_is_the_kalman_step_with_ranges_and_a_marks_std():
    """The association's summed information (bearing, elevation and range rows of a mark with
    a 5 cm std) gives the update that one Kalman step on the same rows gives."""
    camera = dataclasses.replace(Camera.thesis(), mount_height=0.5)
    mark = Mark("M", "t", 4.0, 0.3, height=1.1, std=(0.05, 0.05))
    marks = MarkMap([mark])
    index, model = MarkIndex(marks), AssociationModel()
    truth = np.array([0.05, -0.04, 0.01])
    prior = Pose(0.0, 0.0, 0.0, np.diag([0.01, 0.01, math.radians(1.0) ** 2]))
    rho = math.hypot(mark.x - truth[0], mark.y - truth[1])
    b = float(predict_bearings(truth, np.array([mark.xy]))[0])
    e = math.atan2(mark.height - camera.mount_height, rho)
    sightings = Sightings(
        ("t",),
        np.zeros((1, 2)),
        np.array([b]),
        np.array([e]),
        np.zeros((1, 1), dtype=bool),
        np.array([rho]),
        np.array([0.08]),
    )
    cands = frame_candidates(
        sightings, index, prior.vector[None], prior.covariance[None], camera, model
    )
    assert len(cands.pair_i) == 1 and cands.dim[0] == 3 and cands.ranged[0] == 1
    info = (*cands.b[0], *cands.m[0])
    by_info, by_rows = PoseFilter(prior), PoseFilter(prior)
    by_info.update_information(info)
    measured = paired_measurements(((0, 0),), sightings, index, camera, model)
    by_rows.update_many(**measured, iterate=False)
    assert np.allclose(by_info.mean, by_rows.mean, atol=1e-9)
    assert np.allclose(by_info.pose_covariance, by_rows.pose_covariance, atol=1e-12)


@pytest.mark.parametrize(
    "ranges, sigma", [([-4.0], [0.1]), ([4.0], None), ([4.0], [0.0]), ([4.0], [np.nan])]
)
def test_a_range_without_a_positive_sigma_or_of_negative_metres_is_refused(ranges, sigma):
    f = PoseFilter(Pose(0.0, 0.0, 0.0, np.eye(3) * 0.01))
    with pytest.raises(ValueError, match="ranges"):
        f.update_many([0.0], [[4.0, 0.0]], ranges=ranges, range_sigma=sigma)


def test_a_map_mark_with_a_size_of_its_own_scales_the_range_by_its_height():
    """A mark printed twice as tall as its target: the range measured with the target's size
    is half the mark's, so a detection 2 m off by the target's size fits the tall mark at
    4 m as well as the small one at 2 m; without its own size only the small one."""
    camera, model = Camera.thesis(), AssociationModel()
    b = float(predict_bearings(np.zeros(3), np.array([[4.0, 0.05]]))[0])
    sightings = Sightings(
        ("t",),
        np.zeros((1, 2)),
        np.array([b]),
        np.array([np.nan]),
        np.zeros((1, 1), dtype=bool),
        np.array([2.0]),
        np.array([0.05]),
        np.array([0.1]),
    )
    cov = np.diag([0.01, 0.01, math.radians(2.0) ** 2])[None]
    fits = {}
    for size in (None, (0.2, 0.2)):
        marks = MarkMap([Mark("small", "t", 2.0, 0.0), Mark("big", "t", 4.0, 0.05, size=size)])
        index = MarkIndex(marks)
        rng, sigma = mark_ranges(sightings, index, np.array([0, 0]), np.array([0, 1]))
        assert rng.tolist() == [2.0, 4.0 if size else 2.0]
        assert sigma.tolist() == [0.05, 0.1 if size else 0.05]
        cands = frame_candidates(sightings, index, np.zeros((1, 3)), cov, camera, model)
        fits[size] = {index.marks[k].id for k in cands.fits(0, 0)}
    assert fits[None] == {"small"} and fits[(0.2, 0.2)] == {"small", "big"}


def test_the_trackers_sizes_are_checked_and_named():
    marks = MarkMap([Mark("A", "t", 3.0, 0.0)])
    with pytest.raises(ValueError, match=r"sizes\['t'\]"):
        Tracker(marks, Camera.thesis(), sizes={"t": (0.1, -0.2)})
    with pytest.raises(TypeError, match="sizes"):
        Tracker(marks, Camera.thesis(), sizes=[(0.1, 0.2)])


def test_locate_with_sizes_takes_detections_without_a_box():
    marks = MarkMap([Mark("A", "t", 3.0, 0.2), Mark("B", "t", 3.5, -0.3)])
    camera = Camera.thesis()
    found = _seen(camera, np.zeros(3), marks.marks)
    location = locate(found, camera, marks, sizes={"t": (0.1, 0.1)})
    assert all(math.isnan(r) for r in location.ranges)


def test_two_ranged_marks_close_together_far_off_propose_no_pose():
    """Two marks 0.4 m apart seen 4 m off with ranges good to 10 %: the ranges' noise turns
    the pair by tens of degrees, so no pose is registered on them; 2 m apart with ranges good
    to 3 %, one is."""
    camera, model = Camera.thesis(), AssociationModel()
    truth = np.zeros(3)
    for gap, noise, proposed in ((0.4, 0.1, 0), (2.0, 0.03, 1)):
        marks = MarkMap([Mark("A", "t", 4.0, gap / 2), Mark("B", "u", 4.0, -gap / 2)])
        xy = np.array([m.xy for m in marks.marks])
        rho = list(np.hypot(*(xy - truth[:2]).T))
        found = _seen(camera, truth, marks.marks, rho, noise)
        sightings = Sightings.from_detections(found, camera)
        poses = propose(sightings, MarkIndex(marks), camera, model)
        assert len(poses) == proposed
