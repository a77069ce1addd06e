"""PoseFilter: the heading-drift state, its defaults, reset and inflate."""

import math

import numpy as np
import pytest

from vislandmark.pose import Pose
from vislandmark.tracking import PoseFilter
from vislandmark.tracking.motion import MotionNoise

MARKS = np.array([[6.0, -1.0], [6.5, 0.2], [6.0, 1.2]])
SIGMA = math.radians(0.2)


def _shuttle(filt, drift_per_m, *, seconds=40.0, rate=15.0, sigma=SIGMA, seed=0, marks=MARKS):
    """Drive back and forth along x (1 m legs at 0.4 m/s, odometry 3 % long, its heading
    drifting ``drift_per_m`` rad/m), one bearing a second to one mark in turn: the heading
    errors after each step, rad."""
    rng = np.random.default_rng(seed)
    truth = np.array([0.0, 0.0, 0.0])
    errors = []
    for k in range(int(seconds * rate)):
        t = k / rate
        v = 0.4 * (1 if int(t / 2.5) % 2 == 0 else -1)
        d, turn = v / rate, 0.004 * math.sin(t)
        mid = truth[2] + turn / 2
        truth = truth + [d * math.cos(mid), d * math.sin(mid), turn]
        filt.predict(d * 1.03, turn + drift_per_m * abs(d))
        errors.append(abs(filt.pose.heading - truth[2]))
        if k % int(rate):
            continue
        mark = marks[(k // int(rate)) % len(marks)]
        bearing = math.atan2(mark[1] - truth[1], mark[0] - truth[0]) - truth[2]
        filt.update(bearing + rng.normal(0, sigma), mark, sigma)
    return np.array(errors)


def _start():
    return Pose(0.0, 0.0, 0.0, np.diag([0.02**2, 0.02**2, math.radians(1.0) ** 2]))


def test_without_a_bias_state_the_filter_is_the_three_state_one():
    filt = PoseFilter(
        Pose(0.0, 0.0, 0.0, np.zeros((3, 3))),
        noise=MotionNoise(slip=0.02, drift=0.01, bias_std=0.0, bias_walk=0.0, scale_std=0.0),
    )
    filt.predict(1.0, 0.2)
    c, s = math.cos(0.1), math.sin(0.1)
    g = np.array([[c, -s / 2], [s, c / 2], [0.0, 1.0]])
    want = g @ np.diag([0.02**2, 0.02**2 * 0.2 + 0.01**2]) @ g.T
    np.testing.assert_allclose(filt.pose.vector, [c, s, 0.2])
    np.testing.assert_allclose(filt.pose.covariance, want)
    assert filt.bias == 0.0 and filt.bias_std == 0.0
    # a fixed, known drift is taken off the turn
    fixed = PoseFilter(
        Pose(0.0, 0.0, 0.0, np.zeros((3, 3))),
        noise=MotionNoise(drift=0.01, bias_std=0.0, bias_walk=0.0, scale_std=0.0),
        bias=0.05,
    )
    fixed.predict(-2.0, 0.1)
    assert fixed.pose.heading == pytest.approx(0.0)
    assert fixed.bias == 0.05 and fixed.bias_std == 0.0


@pytest.mark.parametrize("drift_deg", [2.0, 4.0])
def test_a_steady_heading_drift_is_learnt(drift_deg):
    drift = math.radians(drift_deg)
    plain = _shuttle(
        PoseFilter(
            _start(),
            noise=MotionNoise(drift=math.radians(1.0), bias_std=0.0, bias_walk=0.0, scale_std=0.0),
        ),
        drift,
    )
    learnt = PoseFilter(
        _start(),
        noise=MotionNoise(
            drift=math.radians(1.0), bias_std=math.radians(5.0), bias_walk=0.0, scale_std=0.0
        ),
    )
    errors = _shuttle(learnt, drift)
    assert learnt.bias == pytest.approx(drift, abs=max(3 * learnt.bias_std, math.radians(0.3)))
    assert learnt.bias_std < math.radians(0.5)
    late = slice(len(errors) // 2, None)
    assert np.percentile(errors[late], 95) < 0.5 * np.percentile(plain[late], 95)
    assert math.degrees(np.percentile(errors[late], 95)) < 0.3


def test_without_drift_the_bias_state_costs_nothing():
    plain = _shuttle(
        PoseFilter(
            _start(), noise=MotionNoise(drift=0.01, bias_std=0.0, bias_walk=0.0, scale_std=0.0)
        ),
        0.0,
    )
    learnt = PoseFilter(
        _start(),
        noise=MotionNoise(drift=0.01, bias_std=math.radians(5.0), bias_walk=0.0, scale_std=0.0),
    )
    errors = _shuttle(learnt, 0.0)
    assert abs(learnt.bias) < math.radians(0.5)
    assert np.percentile(errors, 95) < 1.2 * np.percentile(plain, 95) + math.radians(0.02)


def test_reset_keeps_the_learnt_drift_and_inflate_widens_the_pose():
    filt = PoseFilter(
        _start(),
        noise=MotionNoise(drift=0.01, bias_std=math.radians(5.0), bias_walk=0.0, scale_std=0.0),
    )
    _shuttle(filt, math.radians(3.0), seconds=20.0)
    bias, bias_std = filt.bias, filt.bias_std
    new = Pose(1.0, 2.0, 0.5, np.diag([0.01, 0.01, 0.001]))
    filt.reset(new)
    assert filt.pose == new
    assert filt.bias == bias and filt.bias_std == bias_std
    filt.inflate(np.diag([0.01, 0.02, 0.0]))
    np.testing.assert_allclose(np.diag(filt.pose.covariance), [0.02, 0.03, 0.001])
    with pytest.raises(ValueError, match="`extra` must be a finite 3 x 3"):
        filt.inflate(np.eye(4))
    with pytest.raises(TypeError, match="`pose` must be a Pose"):
        filt.reset((1.0, 2.0, 0.5))
    with pytest.raises(ValueError, match="bias_std"):
        PoseFilter(
            _start(), noise=MotionNoise(drift=0.01, bias_std=-1.0, bias_walk=0.0, scale_std=0.0)
        )


def test_a_distance_scale_error_is_learnt():
    learnt = PoseFilter(
        _start(),
        noise=MotionNoise(drift=0.01, bias_std=math.radians(5.0), bias_walk=0.0, scale_std=0.05),
    )
    beside = np.array([[0.5, 2.0], [6.0, 0.0], [1.0, -2.0]])  # ranges change as it drives
    _shuttle(learnt, math.radians(3.0), seconds=60.0, marks=beside)
    assert learnt.scale == pytest.approx(1 / 1.03 - 1, abs=max(3 * learnt.scale_std, 0.005))
    assert learnt.scale_std < 0.01
    fixed = PoseFilter(
        Pose(0.0, 0.0, 0.0, np.zeros((3, 3))),
        noise=MotionNoise(drift=0.01, bias_std=0.0, bias_walk=0.0, scale_std=0.0),
        scale=-0.5,
    )
    fixed.predict(2.0, 0.0)
    assert fixed.pose.x == pytest.approx(1.0) and fixed.scale_std == 0.0


def _frame_bearings(truth, marks, noise):
    return np.arctan2(marks[:, 1] - truth[1], marks[:, 0] - truth[0]) - truth[2] + noise


def test_update_many_is_one_update_for_one_bearing_and_update_refuses_an_odd_bearing():
    start = Pose(0.0, 0.0, 0.0, np.diag([0.01**2, 0.01**2, math.radians(0.5) ** 2]))
    truth = np.array([0.01, -0.005, math.radians(0.3)])
    b = _frame_bearings(truth, MARKS, 0.0)
    plain = MotionNoise(drift=0.01).fixed()
    one, many = PoseFilter(start, noise=plain), PoseFilter(start, noise=plain)
    assert one.update(b[0], MARKS[0], SIGMA)
    assert many.update_many(b[:1], MARKS[:1], SIGMA) is None
    np.testing.assert_allclose(many.pose.vector, one.pose.vector, atol=1e-6)
    np.testing.assert_allclose(many.pose.covariance, one.pose.covariance, rtol=1e-2, atol=1e-8)
    assert one.last.accepted and one.last.mahalanobis2 <= one.gate
    odd = PoseFilter(start, noise=plain)
    assert not odd.update(b[1] + math.radians(3.0), MARKS[1], SIGMA)
    assert odd.pose == start and odd.refused == 1 and not odd.last.accepted
    assert odd.last.mahalanobis2 > odd.gate
    with pytest.raises(ValueError, match="marks_xy"):
        odd.update_many(b, MARKS[:2], SIGMA)


def test_update_many_from_a_wide_start_lands_where_the_bearings_agree():
    """From a wide start, the joint iterated step finds the maximum a posteriori pose: a
    lower cost (bearing residuals and distance from the prior) than bearing after bearing."""
    wide = Pose(0.3, -0.3, math.radians(6.0), np.diag([0.5**2, 0.5**2, math.radians(10.0) ** 2]))
    marks = np.array([[6.0, -1.0], [6.5, 0.2], [6.0, 1.2], [3.0, 2.5]])
    b = _frame_bearings(np.zeros(3), marks, 0.0)
    joint, sequential = (
        PoseFilter(wide, noise=MotionNoise(drift=0.01, bias_std=0.0, bias_walk=0.0, scale_std=0.0)),
        PoseFilter(wide, noise=MotionNoise(drift=0.01, bias_std=0.0, bias_walk=0.0, scale_std=0.0)),
    )
    joint.update_many(b, marks, SIGMA)
    for bearing, mark in zip(b, marks):
        sequential.update(bearing, mark, SIGMA)

    def cost(filt):
        v = filt.pose.vector
        res = b - _frame_bearings(v, marks, 0.0)
        d = v - wide.vector
        return np.sum((res / SIGMA) ** 2) + d @ np.linalg.solve(wide.covariance, d), res

    (c_joint, res), (c_sequential, _) = cost(joint), cost(sequential)
    assert c_joint < 0.7 * c_sequential
    assert np.all(np.abs(res) < math.radians(0.1))
