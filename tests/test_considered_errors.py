"""A bearing's error is partly shared from frame to frame (the mark's mapped place, the lens,
the mount's pan): the stated covariance considers it, so that a vehicle that stands still is not
claimed ever more precisely, and real bearings with steady biases stay within 3 sigma."""

from __future__ import annotations

import math

import mrclam
import numpy as np

from vislandmark import Pose, Tracker
from vislandmark.pose.geometry import predict_bearings
from vislandmark.tracking import PoseFilter
from vislandmark.tracking.consider import RENEWAL, ConsideredErrors

CHI2_3_997 = 14.16
MARKS = np.array([[4.0, 1.0], [5.0, -1.5], [3.0, 3.0], [6.0, 0.5]])
SIGMA = math.radians(0.5)


def _snapshot_covariance(pose, marks, sigma):
    """(H' H / sigma^2)^-1 at ``pose``: one frame's fix, computed from the bearing formula
    by finite differences."""
    h = np.zeros((len(marks), 3))
    for k in range(3):
        step = np.zeros(3)
        step[k] = 1e-6
        plus = predict_bearings(np.asarray(pose) + step, marks)
        minus = predict_bearings(np.asarray(pose) - step, marks)
        h[:, k] = (plus - minus) / 2e-6
    return np.linalg.inv(h.T @ h) * sigma**2


def _still_filter(frames, bias):
    truth = np.array([0.0, 0.0, 0.1])
    start = Pose(*truth, np.diag([0.5**2, 0.5**2, math.radians(10.0) ** 2]))
    f = PoseFilter(start)
    bearings = predict_bearings(truth, MARKS) + bias
    for _ in range(frames):
        f.predict(0.0, 0.0)
        f.update_many(bearings, MARKS, SIGMA)
    return f, truth


def test_a_still_vehicle_states_no_better_than_one_frame_fix():
    f, truth = _still_filter(200, np.zeros(len(MARKS)))
    snapshot = _snapshot_covariance(truth, MARKS, SIGMA)
    stated = f.pose.covariance
    # The filter alone shrinks as 1 / frames; the stated covariance keeps one frame's worth.
    assert np.trace(f.pose_covariance[:2, :2]) < 0.02 * np.trace(snapshot[:2, :2])
    assert 0.9 < np.trace(stated[:2, :2]) / np.trace(snapshot[:2, :2]) < 1.6
    assert np.all(np.linalg.eigvalsh(stated - snapshot * 0.9) > -1e-12)


def test_steady_biases_of_either_sign_stay_within_3_sigma():
    for sign in (1.0, -1.0):
        bias = sign * np.radians([1.0, -0.5, 0.8, -1.0])
        f, truth = _still_filter(300, bias)
        e = f.mean - truth
        assert np.hypot(e[0], e[1]) > 0.03
        assert e @ np.linalg.solve(f.pose_covariance, e) > 100.0
        assert e @ np.linalg.solve(f.pose.covariance, e) < CHI2_3_997


def test_a_turned_camera_is_never_told_from_a_turned_vehicle():
    pan = math.radians(1.0)
    f, truth = _still_filter(300, np.full(len(MARKS), pan))
    heading_error = f.mean[2] - truth[2]
    assert abs(heading_error + pan) < 1e-3
    assert f.pose.std[2] > 0.9 * SIGMA


def test_the_shared_errors_are_renewed_as_the_vehicle_drives():
    f, truth = _still_filter(100, np.zeros(len(MARKS)))
    before = np.trace(f.considered.covariance[:2, :2])
    for _ in range(int(3 * RENEWAL[0] / 0.05)):
        f.predict(0.05, 0.0)
        f.predict(-0.05, 0.0)
    assert np.trace(f.considered.covariance[:2, :2]) < 0.01 * before
    twin = f.copy()
    twin.predict(0.0, 0.0)
    twin.update_many(predict_bearings(f.mean, MARKS), MARKS, SIGMA)
    assert np.trace(twin.considered.covariance) > 10 * np.trace(f.considered.covariance)
    assert np.trace(f.considered.covariance) > 0.0


def test_the_real_bearings_from_a_start_claim_nothing_beyond_3_sigma():
    """The excerpt's robot drives 1.1 m and stands; its bearings are off by -0.5 to -1.8
    degrees for the whole stretch, and the filter alone was 15 cm off at a 3 cm std."""
    s = mrclam.read()
    cam = mrclam.camera()
    x, y, heading = s.truth[0]
    prior = Pose(
        x + 0.25 * math.cos(1.0),
        y + 0.25 * math.sin(1.0),
        heading + math.radians(3.0),
        np.diag([0.3**2, 0.3**2, math.radians(5.0) ** 2]),
    )
    tracker = Tracker(mrclam.mark_map(), cam, odometry=mrclam.odometry(s), prior=prior)
    claimed, beyond, overconfident = 0, 0, 0
    for i in range(0, len(s), 3):
        r = tracker.step(mrclam.detections(s, i, cam), float(s.stamps[i]), frame=i)
        if r.pose is None:
            continue
        claimed += 1
        e = r.pose.vector - s.truth[i]
        e[2] = (e[2] + math.pi) % (2 * math.pi) - math.pi
        beyond += e @ np.linalg.solve(r.pose.covariance, e) > CHI2_3_997
        f = tracker.hypotheses_set.best.filter
        overconfident += e @ np.linalg.solve(f.pose_covariance, e) > CHI2_3_997
    assert claimed >= 0.95 * len(range(0, len(s), 3))
    assert beyond == 0
    assert overconfident > 0.3 * claimed


def test_the_considered_errors_change_no_estimate_only_the_stated_covariance(monkeypatch):
    """From no start among the excerpt's identical marks (births, the global search, claims):
    every hypothesis's pose is the same with the considered covariance as without it."""
    s = mrclam.read()
    cam, marks = mrclam.camera(), mrclam.mark_map()

    def means():
        tracker = Tracker(marks, cam, odometry=mrclam.odometry(s))
        out = []
        for i in range(0, len(s), 3):
            tracker.step(mrclam.detections(s, i, cam), float(s.stamps[i]), frame=i)
            out.append([h.filter.mean for h in tracker.hypotheses_set])
        return out

    considered = means()
    monkeypatch.setattr(ConsideredErrors, "covariance", property(lambda self: np.zeros((3, 3))))
    plain = means()
    assert sum(len(m) for m in plain) > 0
    assert all(np.array_equal(a, b) for a, b in zip(considered, plain))
