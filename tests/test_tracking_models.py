"""The tracking package's models, each written once: the odometry model, the states and their
one transition, the reasons' codes, the association's score."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vislandmark.pose import Camera, Pose
from vislandmark.tracking import MotionNoise, PoseFilter
from vislandmark.tracking.motion import (
    FLOOR,
    LATERAL_SLIP,
    SURVEY_NOISE,
    increment_covariance,
    relative_motion,
    step,
)
from vislandmark.tracking.score import DETECT_FLOOR, false_log_density, pairing_gain
from vislandmark.tracking.states import Evidence, Reason, State, Why, next_state

angles = st.floats(-math.pi, math.pi)
distances = st.floats(-0.5, 0.5)


def _rotation(h):
    c, s = math.cos(h), math.sin(h)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@settings(max_examples=60, deadline=None)
@given(heading=angles, d=distances, dturn=st.floats(-0.3, 0.3))
def test_an_increments_covariance_turns_with_the_heading_it_starts_from(heading, d, dturn):
    for noise in (MotionNoise(), SURVEY_NOISE):
        here = increment_covariance(d, dturn, noise, heading=heading)
        local = increment_covariance(d, dturn, noise)
        r = _rotation(heading)
        np.testing.assert_allclose(here, r @ local @ r.T, atol=1e-15)
        assert np.all(np.linalg.eigvalsh(here) >= -1e-18)


def test_the_surveys_noise_is_the_trackers_with_a_sideways_slip_and_a_floor():
    d, dturn = np.array([0.0, 0.3, -0.2]), np.array([0.0, 0.1, -0.05])
    base = increment_covariance(d, dturn, MotionNoise())
    survey = increment_covariance(d, dturn, SURVEY_NOISE)
    extra = survey - base
    mid = dturn / 2
    side = np.stack([-np.sin(mid), np.cos(mid), np.zeros(3)], axis=1)
    expected = LATERAL_SLIP**2 * np.abs(d)[:, None, None] * side[:, :, None] * side[:, None, :]
    expected += np.diag([FLOOR[0] ** 2, FLOOR[0] ** 2, FLOOR[1] ** 2])
    np.testing.assert_allclose(extra, expected, atol=1e-18)
    assert np.all(base[0] == 0.0)  # a still vehicle's increment is certain to the tracker


def test_the_filter_moves_as_the_surveys_relative_motion_and_by_the_noise_it_is_given():
    start = Pose(1.0, 2.0, 0.4, np.zeros((3, 3)))
    noise = MotionNoise(bias_std=0.0, scale_std=0.0)
    f = PoseFilter(start, noise=noise, bias=0.02, scale=-0.03)
    f.predict(0.5, 0.1)
    rel, _ = relative_motion(np.array([0.5]), np.array([0.1]), 0.02, -0.03)
    c, s = math.cos(0.4), math.sin(0.4)
    expected = [1.0 + c * rel[0, 0] - s * rel[0, 1], 2.0 + s * rel[0, 0] + c * rel[0, 1]]
    np.testing.assert_allclose(f.mean[:2], expected, atol=1e-12)
    np.testing.assert_allclose(
        f.pose_covariance,
        increment_covariance(0.5, 0.1, noise, heading=0.4, bias=0.02, scale=-0.03),
        atol=1e-15,
    )
    wide = PoseFilter(start, noise=noise, bias=0.02, scale=-0.03)
    wide.predict(0.5, 0.1, noise.scaled(3.0))
    np.testing.assert_allclose(wide.pose_covariance, 9 * f.pose_covariance, rtol=1e-12)
    np.testing.assert_allclose(wide.mean, f.mean)
    np.testing.assert_allclose(step(start.vector, *rel[0, [0, 2]] * [1, 1])[2], f.mean[2])


def test_motion_noise_refuses_negative_values_and_names_them():
    with pytest.raises(ValueError, match="slip"):
        MotionNoise(slip=-0.1)
    with pytest.raises(ValueError, match="floor"):
        MotionNoise(floor=(0.1,))
    assert MotionNoise().fixed().bias_std == 0.0 and MotionNoise().fixed().scale_std == 0.0


@pytest.mark.parametrize(
    "state, evidence, expected",
    [
        (State.TRACKING, Evidence(3, overflow=True), State.STARTING),
        (State.LOST, Evidence(0), State.LOST),
        (State.TRACKING, Evidence(0), State.STARTING),
        (State.LOST, Evidence(2, recovered=True), State.AMBIGUOUS),
        (State.LOST, Evidence(1, recovered=True, claimable=True), State.TRACKING),
        (State.LOST, Evidence(1, claimable=True), State.LOST),
        (State.TRACKING, Evidence(1, lost=True, claimable=True), State.LOST),
        (State.STARTING, Evidence(1, claimable=True), State.TRACKING),
        (State.TRACKING, Evidence(2), State.AMBIGUOUS),
        (State.TRACKING, Evidence(1), State.STARTING),
    ],
)
def test_one_transition_function_moves_between_the_states(state, evidence, expected):
    assert next_state(state, evidence) is expected


def test_a_reason_is_its_text_with_a_code():
    why = Reason(Why.REFUSED, "refused: it does not fit")
    assert why == "refused: it does not fit" and why.code is Why.REFUSED
    assert not Reason(Why.USED) and Reason(Why.USED).code is Why.USED
    assert str(State.LOST) == "lost" and State.LOST == "lost"


def test_a_pairing_gains_its_detection_chance_against_the_clutter():
    camera = Camera.thesis()
    log_false = false_log_density(camera, 0.5, 4.5)
    hfov, vfov = camera.fov
    sigma = math.radians(0.5)
    gain = pairing_gain(np.array([0.9]), np.array([1]), np.array([2 * math.log(sigma)]), log_false)
    density = 1 / math.sqrt(2 * math.pi * sigma**2)  # the pairing's likelihood at d2 = 0
    expected = math.log(0.9 / 0.1) - math.log(0.5 / hfov) + math.log(density)
    assert gain[0] == pytest.approx(expected, rel=1e-12)
    floor = pairing_gain(np.array([0.0]), np.array([2]), np.array([0.0]), log_false)
    assert floor[0] == pytest.approx(
        math.log(DETECT_FLOOR) - math.log(0.5 / (hfov * vfov)) - math.log(2 * math.pi)
    )
    # A range row: its likelihood against clutter spread evenly over 4.5 m of range.
    s_r = 0.1
    logdet = np.array([2 * math.log(sigma) + 2 * math.log(s_r)])
    ranged = pairing_gain(np.array([0.9]), np.array([2]), logdet, log_false, np.array([1]))
    extra = math.log(1 / math.sqrt(2 * math.pi * s_r**2)) - math.log(1 / 4.5)
    assert ranged[0] == pytest.approx(expected + extra, rel=1e-12)


def test_a_find_on_another_targets_mark_in_view_gains_whichever_way_the_camera_is_panned():
    from types import SimpleNamespace

    from vislandmark.pose import Camera, Mark, MarkMap
    from vislandmark.pose.index import MarkIndex
    from vislandmark.tracking import AssociationModel
    from vislandmark.tracking.association import cross_find_gains
    from vislandmark.tracking.sightings import Sightings

    marks = MarkMap([Mark("O1", "outlet", 0.0, 3.0), Mark("W1", "wang-two-bar", 3.0, 0.0)])
    index, model = MarkIndex(marks), AssociationModel()
    cov = np.diag([0.01, 0.01, 0.001])
    for pan, place in ((math.pi / 2, (0.0, 3.0)), (0.0, (3.0, 0.0))):
        camera = Camera.thesis(pan=pan)
        # a find of the other target at the place of the mark straight ahead of the camera
        other = "wang-two-bar" if place == (0.0, 3.0) else "outlet"
        find = SimpleNamespace(target=other, center=(camera.cx, camera.cy))
        sightings = Sightings.from_detections([find], camera)
        gains = cross_find_gains(sightings, index, np.zeros(3), cov, camera, model)
        assert gains[0] > 0, pan
        away = Camera.thesis(pan=pan + math.pi)
        sightings = Sightings.from_detections([find], away)
        assert cross_find_gains(sightings, index, np.zeros(3), cov, away, model)[0] == 0.0
