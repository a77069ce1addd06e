"""Vehicle pose from bearings (thesis App. A): closed form, least squares, filter, association."""

from __future__ import annotations

import dataclasses
import math
from collections import namedtuple

import numpy as np
import pytest

from vislandmark.pose import (
    Camera,
    DegenerateGeometry,
    InconsistentBearings,
    Mark,
    MarkMap,
    Pose,
    chi2_quantile,
    distance_from_size,
    pan_to_view,
    predict_marks,
    resect,
    resect_distance,
    triangulate3,
)
from vislandmark.tracking import PoseFilter, associate, locate
from vislandmark.tracking.motion import MotionNoise

Detection = namedtuple("Detection", "target center")


def seen_at(target, bearing, camera=None):
    """A detection of ``target`` at ``bearing`` (radians) on the centre row of ``camera``."""
    camera = Camera.thesis() if camera is None else camera
    return Detection(target, (camera.cx - camera.fx * math.tan(bearing), camera.cy))


def wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def true_bearings(pose, xy):
    xy = np.asarray(xy, dtype=float)
    return wrap(np.arctan2(xy[:, 1] - pose[1], xy[:, 0] - pose[0]) - pose[2])


def pose_error(est: Pose, truth):
    return (
        math.hypot(est.x - truth[0], est.y - truth[1]),
        abs(float(wrap(est.heading - truth[2]))),
    )


def random_configuration(rng):
    """Three to six marks around a vehicle, not near the singular circle."""
    while True:
        truth = np.array([*rng.uniform(-3, 3, 2), rng.uniform(-np.pi, np.pi)])
        n = int(rng.integers(3, 7))
        xy = rng.uniform(-8, 8, (n, 2))
        if np.min(np.hypot(*(xy - truth[:2]).T)) < 0.5:
            continue
        return truth, xy


def circumcircle(xy):
    (ax, ay), (bx, by), (cx, cy) = xy
    d = 2 * (ax * (by - cy) + bx * (cy - ay) + cx * (ay - by))
    ux = (ax**2 + ay**2) * (by - cy) + (bx**2 + by**2) * (cy - ay) + (cx**2 + cy**2) * (ay - by)
    uy = (ax**2 + ay**2) * (cx - bx) + (bx**2 + by**2) * (ax - cx) + (cx**2 + cy**2) * (bx - ax)
    centre = np.array([ux, uy]) / d
    return centre, float(np.hypot(*(xy[0] - centre)))


def numeric_jacobian(f, pose, xy, step=1e-6):
    """d f(pose, xy) / d(x, y, heading) at ``pose`` by central differences, shape (K, 3)."""
    cols = []
    for i in range(3):
        dp = np.zeros(3)
        dp[i] = step
        cols.append(wrap(f(np.asarray(pose) + dp, xy) - f(np.asarray(pose) - dp, xy)) / (2 * step))
    return np.column_stack(cols)


def true_ranges(pose, xy):
    return np.hypot(xy[:, 0] - pose[0], xy[:, 1] - pose[1])


# ------------------------------------------------------------------------------ closed form


def test_triangulate3_exact_on_random_configurations():
    rng = np.random.default_rng(2014)
    solved = 0
    for _ in range(400):
        truth, xy = random_configuration(rng)
        xy = xy[:3]
        b = true_bearings(truth, xy)
        centre, radius = circumcircle(xy)
        if abs(np.hypot(*(truth[:2] - centre)) - radius) < 0.05 * radius:
            continue
        pose = triangulate3(b, xy)
        dp, dh = pose_error(pose, truth)
        assert dp < 1e-9 and dh < 1e-9
        solved += 1
    assert solved > 300


def test_triangulate3_order_of_marks_does_not_matter():
    xy = np.array([[0.0, 4.0], [3.0, 3.0], [-2.0, 5.0]])
    truth = (0.4, -0.3, 1.2)
    b = true_bearings(truth, xy)
    for perm in ([0, 1, 2], [2, 0, 1], [1, 2, 0], [2, 1, 0]):
        dp, dh = pose_error(triangulate3(b[perm], xy[perm]), truth)
        assert dp < 1e-9 and dh < 1e-9


def test_triangulate3_two_marks_in_line_with_vehicle():
    xy = np.array([[1.0, 0.0], [3.0, 0.0], [0.0, 3.0]])  # vehicle at origin, looking along x
    truth = (0.0, 0.0, 0.0)
    pose = triangulate3(true_bearings(truth, xy), xy)
    dp, dh = pose_error(pose, truth)
    assert dp < 1e-6 and dh < 1e-6


def test_triangulate3_vehicle_on_circumcircle_is_singular():
    xy = np.array([[4.0, 0.0], [0.0, 4.0], [-4.0, 0.0]])
    for angle in (-1.0, -2.0, -0.3):
        truth = (4 * math.cos(angle), 4 * math.sin(angle), 0.7)
        with pytest.raises(DegenerateGeometry, match="circle"):
            triangulate3(true_bearings(truth, xy), xy)
        with pytest.raises(DegenerateGeometry):
            resect(true_bearings(truth, xy), xy)


def test_triangulate3_collinear_marks():
    xy = np.array([[0.0, 3.0], [1.0, 3.0], [2.5, 3.0]])
    # The vehicle on the marks' line: singular.
    with pytest.raises(DegenerateGeometry):
        triangulate3(true_bearings((-2.0, 3.0, 0.2), xy), xy)
    # Off the line the geometry is sound: the circles through pairs of marks meet at one point.
    truth = (0.7, -1.0, 1.3)
    dp, dh = pose_error(triangulate3(true_bearings(truth, xy), xy), truth)
    assert dp < 1e-9 and dh < 1e-9


def test_triangulate3_refuses_inconsistent_bearings_and_coinciding_marks():
    xy = np.array([[0.0, 4.0], [3.0, 3.0], [-2.0, 5.0]])
    with pytest.raises(DegenerateGeometry, match="coincide"):
        resect([0.1, 0.2, 0.3], [[0, 1], [0, 1], [2, 2]])
    # One bearing turned by 180 degrees: the circles (which only know angles modulo 180
    # degrees) still meet, but no pose sees the marks that way.
    b = true_bearings((0.5, 0.5, 0.3), xy)
    b[1] += math.pi
    with pytest.raises(DegenerateGeometry, match="no pose reproduces"):
        triangulate3(b, xy)


def test_triangulate3_covariance_is_the_bearings_information_inverted():
    rng = np.random.default_rng(17)
    sigma = math.radians(0.3)
    checked = 0
    for _ in range(40):
        truth, xy = random_configuration(rng)
        xy = xy[:3]
        centre, radius = circumcircle(xy)
        if abs(np.hypot(*(truth[:2] - centre)) - radius) < 0.05 * radius:
            continue
        pose = triangulate3(true_bearings(truth, xy), xy, sigma=sigma)
        jac = numeric_jacobian(true_bearings, truth, xy)
        expected = sigma**2 * np.linalg.inv(jac.T @ jac)
        np.testing.assert_allclose(pose.covariance, expected, rtol=1e-5, atol=1e-12)
        checked += 1
    assert checked > 30


def test_closed_form_and_least_squares_agree():
    rng = np.random.default_rng(5)
    xy = np.array([[0.0, 4.0], [3.0, 3.5], [-3.0, 3.0]])
    truth = (0.2, 0.1, math.radians(80))
    for _ in range(50):
        b = true_bearings(truth, xy) + rng.normal(0, math.radians(0.3), 3)
        closed = triangulate3(b, xy)
        ls = resect(b, xy)
        assert ls.dof == 0
        np.testing.assert_allclose(ls.vector, closed.vector, atol=1e-9)
        np.testing.assert_allclose(ls.covariance, closed.covariance, rtol=1e-6, atol=1e-15)


def test_resect_exact_on_random_configurations():
    rng = np.random.default_rng(11)
    for _ in range(200):
        truth, xy = random_configuration(rng)
        try:
            pose = resect(true_bearings(truth, xy), xy)
        except DegenerateGeometry:
            continue
        dp, dh = pose_error(pose, truth)
        assert dp < 1e-9 and dh < 1e-9
        assert pose.rejected == ()
        assert pose.dof == len(xy) - 3


def test_resect_from_prior_and_with_marks():
    marks = [
        Mark("a", "t", 0.0, 4.0),
        Mark("b", "t", 3.0, 3.0),
        Mark("c", "t", -2.0, 5.0),
        Mark("d", "t", 4.0, -1.0),
    ]
    truth = (0.5, 0.5, 0.4)
    b = true_bearings(truth, [m.xy for m in marks])
    pose = resect(b, marks, prior=(0.0, 0.0, 0.0))
    dp, dh = pose_error(pose, truth)
    assert dp < 1e-9 and dh < 1e-9


def test_two_marks_are_underdetermined_unless_a_distance_is_given():
    xy = np.array([[0.0, 4.0], [3.0, 3.0]])
    truth = (0.5, 0.5, 0.4)
    b = true_bearings(truth, xy)
    with pytest.raises(DegenerateGeometry, match="underdetermined"):
        resect(b, xy)
    d = math.hypot(xy[1, 0] - truth[0], xy[1, 1] - truth[1])
    pose = resect(b, xy, distance=d, distance_index=1, prior=(0.4, 0.6, 0.3))
    dp, dh = pose_error(pose, truth)
    assert dp < 1e-9 and dh < 1e-9


# ------------------------------------------------------------------------------ noise


def test_covariance_is_honest_under_bearing_noise():
    rng = np.random.default_rng(3)
    sigma = math.radians(0.05)
    limit2 = chi2_quantile(0.9973, 2)  # the 2-D equivalent of 3 sigma
    limit3 = chi2_quantile(0.9973, 3)
    inside2 = inside3 = 0
    trials = 500
    for _ in range(trials):
        truth = np.array([*rng.uniform(-0.5, 0.5, 2), rng.uniform(-np.pi, np.pi)])
        angles = truth[2] + np.radians([-50, -15, 20, 55]) + rng.uniform(-0.1, 0.1, 4)
        ranges = rng.uniform(3, 5, 4)
        xy = truth[:2] + ranges[:, None] * np.column_stack([np.cos(angles), np.sin(angles)])
        b = true_bearings(truth, xy) + rng.normal(0, sigma, 4)
        pose = resect(b, xy, sigma, alpha=1e-12)
        e = pose.vector - truth
        e[2] = wrap(e[2])
        inside2 += e[:2] @ np.linalg.solve(pose.covariance[:2, :2], e[:2]) <= limit2
        inside3 += e @ np.linalg.solve(pose.covariance, e) <= limit3
    assert inside2 >= 0.99 * trials
    assert inside3 >= 0.99 * trials


def test_residual_chi2_follows_its_distribution():
    rng = np.random.default_rng(9)
    sigma = math.radians(0.2)
    xy = np.array([[0.0, 5.0], [4.0, 3.0], [-4.0, 3.0], [5.0, -1.0], [-5.0, -1.0], [0.0, -5.0]])
    truth = (0.3, -0.2, 0.5)
    chi2 = [
        resect(true_bearings(truth, xy) + rng.normal(0, sigma, 6), xy, sigma).chi2
        for _ in range(300)
    ]
    assert np.mean(chi2) == pytest.approx(3.0, rel=0.2)


# ------------------------------------------------------------------------------ outliers


def test_residual_test_drops_a_wrong_association():
    sigma = math.radians(0.1)
    xy = np.array([[0.0, 5.0], [4.0, 3.0], [-4.0, 3.0], [5.0, -1.0], [-5.0, -1.0], [0.0, -5.0]])
    truth = (0.3, -0.2, 0.5)
    rng = np.random.default_rng(4)
    for wrong in range(6):
        b = true_bearings(truth, xy) + rng.normal(0, sigma, 6)
        bad = xy.copy()
        bad[wrong] += [1.5, 0.0]  # the detection was associated with the wrong mark
        pose = resect(b, bad, sigma)
        assert pose.rejected == (wrong,)
        assert pose.dof == 2
        dp, dh = pose_error(pose, truth)
        assert dp < 0.02 and dh < math.radians(0.5)


def test_four_marks_with_one_wrong_is_detected_but_not_guessed():
    sigma = math.radians(0.1)
    xy = np.array([[0.0, 5.0], [4.0, 3.0], [-4.0, 3.0], [5.0, -1.0]])
    truth = (0.3, -0.2, 0.5)
    b = true_bearings(truth, xy)
    b[1] += math.radians(3)
    with pytest.raises(InconsistentBearings, match="cannot be identified"):
        resect(b, xy, sigma)


def test_chi2_quantile_matches_tables():
    assert chi2_quantile(0.95, 1) == pytest.approx(3.841459, rel=1e-6)
    assert chi2_quantile(0.99, 2) == pytest.approx(9.210340, rel=1e-6)
    assert chi2_quantile(0.999, 3) == pytest.approx(16.26624, rel=1e-6)
    assert chi2_quantile(0.95, 10) == pytest.approx(18.30704, rel=1e-6)
    assert chi2_quantile(0.99, 0) == 0.0


# ------------------------------------------------------------------------------ distance


def test_resect_distance_thesis_second_method():
    xy = np.array([[0.0, 4.0], [3.0, 4.5]])
    truth = (0.5, 0.5, 0.9)
    b = true_bearings(truth, xy)
    for index in (0, 1):
        d = math.hypot(*(xy[index] - truth[:2]))
        # The marks are closer to each other than to the vehicle: two poses fit.
        with pytest.raises(DegenerateGeometry, match="two poses fit"):
            resect_distance(b, xy, d, index)
        pose = resect_distance(b, xy, d, index, prior=(0.0, 0.0, 1.0))
        dp, dh = pose_error(pose, truth)
        assert dp < 1e-9 and dh < 1e-9
        assert np.all(np.isfinite(pose.covariance))


def test_resect_distance_unique_when_marks_are_far_apart():
    xy = np.array([[0.0, 4.0], [6.0, 1.0]])
    truth = (0.5, 0.5, 0.6)
    b = true_bearings(truth, xy)
    pose = resect_distance(b, xy, math.hypot(*(xy[0] - truth[:2])), 0)
    dp, dh = pose_error(pose, truth)
    assert dp < 1e-9 and dh < 1e-9
    with pytest.raises(InconsistentBearings):
        resect_distance(b, xy, 40.0, 0)


def test_resect_distance_covariance_is_the_bearings_and_distance_information_inverted():
    xy = np.array([[0.0, 4.0], [6.0, 1.0]])
    truth = (0.5, 0.5, 0.6)
    b = true_bearings(truth, xy)
    sigma = math.radians(0.4)
    d = math.hypot(*(xy[0] - truth[:2]))
    j_b = numeric_jacobian(true_bearings, truth, xy) / sigma
    j_d = numeric_jacobian(true_ranges, truth, xy[:1])
    for distance_sigma, given in ((0.05 * d, None), (0.2, 0.2)):
        pose = resect_distance(b, xy, d, 0, sigma=sigma, distance_sigma=given)
        info = j_b.T @ j_b + j_d.T @ j_d / distance_sigma**2
        np.testing.assert_allclose(pose.covariance, np.linalg.inv(info), rtol=1e-5)
    # A tighter distance narrows the position along the ray to the mark.
    tight = resect_distance(b, xy, d, 0, sigma=sigma, distance_sigma=0.001)
    assert tight.position_std < pose.position_std


def test_least_squares_with_a_distance_agrees_with_the_second_method():
    xy = np.array([[0.0, 4.0], [6.0, 1.0]])
    truth = (0.5, 0.5, 0.6)
    rng = np.random.default_rng(8)
    for index in (0, 1):
        b = true_bearings(truth, xy) + rng.normal(0, math.radians(0.2), 2)
        d = math.hypot(*(xy[index] - truth[:2])) + 0.01
        closed = resect_distance(b, xy, d, index, distance_sigma=0.05)
        ls = resect(b, xy, distance=d, distance_index=index, distance_sigma=0.05)
        assert ls.dof == 0 and ls.chi2 < 1e-12
        np.testing.assert_allclose(ls.vector, closed.vector, atol=1e-9)
        np.testing.assert_allclose(ls.covariance, closed.covariance, rtol=1e-6, atol=1e-15)
        assert pose_error(closed, truth)[0] < 0.1


def test_distance_from_size():
    assert distance_from_size(0.1, 20.0, 929.3) == pytest.approx(4.6465)
    with pytest.raises(ValueError, match="size_px"):
        distance_from_size(0.1, 0.0, 900.0)


# ------------------------------------------------------------------------------ filter


def room_marks(spacing=1.5):
    """Marks along the walls of a 10 x 8 m room, facing inward, 1.2 m above the floor."""
    marks = []
    for k, x in enumerate(np.arange(spacing / 2, 10, spacing)):
        marks.append(Mark(f"s{k}", "plate", x, 0.0, 1.2, math.pi / 2))
        marks.append(Mark(f"n{k}", "plate", x, 8.0, 1.2, -math.pi / 2))
    for k, y in enumerate(np.arange(spacing / 2, 8, spacing)):
        marks.append(Mark(f"w{k}", "plate", 0.0, y, 1.2, 0.0))
        marks.append(Mark(f"e{k}", "plate", 10.0, y, 1.2, math.pi))
    return MarkMap(marks)


def drive(step=0.05, laps=3, sides=(5.0, 3.0), radius=1.0):
    """True (d_forward, d_turn) increments around a rounded rectangle, counter-clockwise."""
    moves = []
    n_turn = int(round(radius * math.pi / 2 / step))
    for _ in range(laps):
        for length in (*sides, *sides):
            moves += [(step, 0.0)] * int(round(length / step))
            moves += [(step, math.pi / 2 / n_turn)] * n_turn
    return moves


def test_filter_keeps_pose_where_odometry_drifts():
    rng = np.random.default_rng(0)
    mark_map = room_marks()
    xy = mark_map.xy
    half_fov = Camera.thesis().fov[0] / 2
    sigma = math.radians(0.1)
    truth = np.array([2.5, 2.0, 0.0])
    start = Pose(*truth, np.diag([0.01**2, 0.01**2, math.radians(0.5) ** 2]))
    filt = PoseFilter(
        start,
        noise=MotionNoise(
            slip=0.015, turn_slip=0.01, drift=0.008, bias_std=0.0, bias_walk=0.0, scale_std=0.0
        ),
    )
    dead = truth.copy()
    worst_filter = worst_odometry = 0.0
    frames = {0: 0, 1: 0, 2: 0}
    pans = np.radians([-60.0, 0.0, -30.0])  # the camera turns between frames
    for k, (d, dt) in enumerate(drive()):
        mid = truth[2] + dt / 2
        truth = truth + [d * math.cos(mid), d * math.sin(mid), dt]
        # Odometry: 2 % random slip, a 0.5 % scale error, 0.6 deg/m heading drift.
        d_odo = d * (1 + 0.02 * rng.normal()) + 0.005 * d
        dt_odo = dt + math.radians(0.6) * d + rng.normal(0, 0.0005)
        mid = dead[2] + dt_odo / 2
        dead = dead + [d_odo * math.cos(mid), d_odo * math.sin(mid), dt_odo]
        filt.predict(d_odo, dt_odo)
        if k % 4 == 0 and rng.random() < 0.7:  # a frame every 20 cm, now and then
            pan = pans[(k // 4) % 3]
            b = true_bearings(truth, xy)
            visible = [
                i
                for i, m in enumerate(mark_map)
                if abs(b[i] - pan) < half_fov and m.faces(truth[0], truth[1])
            ]
            n = min(len(visible), int(rng.integers(1, 3)))
            frames[n] += 1
            for i in rng.choice(visible, size=n, replace=False) if n else ():
                filt.update(b[i] + rng.normal(0, sigma), xy[i], sigma)
        est = filt.pose
        worst_filter = max(worst_filter, math.hypot(est.x - truth[0], est.y - truth[1]))
        worst_odometry = max(worst_odometry, math.hypot(dead[0] - truth[0], dead[1] - truth[1]))
    assert frames[0] > 20 and frames[1] > 50 and frames[2] > 20
    assert worst_odometry > 0.5
    assert worst_filter < 0.05
    assert filt.refused <= 0.02 * (filt.accepted + filt.refused)


def test_filter_gate_refuses_an_outlier():
    start = Pose(0.0, 0.0, 0.0, np.diag([0.02**2, 0.02**2, math.radians(1) ** 2]))
    filt = PoseFilter(
        start, noise=MotionNoise(drift=0.01, bias_std=0.0, bias_walk=0.0, scale_std=0.0)
    )
    mark = (4.0, 1.0)
    good = math.atan2(1.0, 4.0)
    assert filt.update(good + math.radians(0.3), mark)
    assert filt.last.accepted and filt.accepted == 1
    before = filt.pose
    assert not filt.update(good + math.radians(15), mark)
    assert filt.refused == 1 and not filt.last.accepted and filt.last.mahalanobis2 > 9.0
    np.testing.assert_array_equal(filt.pose.vector, before.vector)


def test_filter_predict_grows_covariance_with_distance():
    filt = PoseFilter(
        Pose(0.0, 0.0, 0.0, np.zeros((3, 3))),
        noise=MotionNoise(slip=0.02, drift=0.01, bias_std=0.0, bias_walk=0.0, scale_std=0.0),
    )
    for _ in range(100):
        filt.predict(0.01, 0.0)
    pose = filt.pose
    assert pose.x == pytest.approx(1.0)
    assert pose.std[0] == pytest.approx(0.02, rel=1e-9)  # 2 cm after 1 m
    assert pose.std[2] == pytest.approx(0.01, rel=1e-9)
    filt2 = PoseFilter(
        Pose(0.0, 0.0, 0.0, np.zeros((3, 3))),
        noise=MotionNoise(slip=0.02, drift=0.01, bias_std=0.0, bias_walk=0.0, scale_std=0.0),
    )
    filt2.predict(1.0, 0.0)
    assert filt2.pose.std[0] == pytest.approx(pose.std[0])


# ------------------------------------------------------------------------------ association


def test_ambiguous_association_is_refused():
    camera = Camera.thesis()
    mark_map = MarkMap(
        [
            Mark("p1", "plate", 4.0, 0.15),
            Mark("p2", "plate", 4.0, -0.15),
            Mark("o1", "outlet", 4.0, 1.0),
        ]
    )
    bearing = math.atan2(0.15, 4.0)
    loose = Pose(0.0, 0.0, 0.0, np.diag([0.3**2, 0.3**2, math.radians(5) ** 2]))
    (a,) = associate([seen_at("plate", bearing)], camera, mark_map, loose)
    assert a.mark is None and "ambiguous" in a.reason and set(a.candidates) == {"p1", "p2"}
    tight = Pose(0.0, 0.0, 0.0, np.diag([0.01**2, 0.01**2, math.radians(0.2) ** 2]))
    a, b, c = associate(
        [
            seen_at("plate", bearing),
            seen_at("outlet", math.atan2(1.0, 4.0)),
            seen_at("switch", 0.0),
        ],
        camera,
        mark_map,
        tight,
    )
    assert a.mark.id == "p1" and a.reason == ""
    assert b.mark.id == "o1"
    assert c.mark is None and "not on the map" in c.reason


def test_association_gate_and_double_claims():
    camera = Camera.thesis()
    mark_map = MarkMap([Mark("p1", "plate", 4.0, 0.0)])
    tight = Pose(0.0, 0.0, 0.0, np.diag([0.01**2, 0.01**2, math.radians(0.2) ** 2]))
    (a,) = associate([seen_at("plate", math.radians(8))], camera, mark_map, tight)
    assert a.mark is None and "within the gate" in a.reason
    a, b = associate([seen_at("plate", 0.0), seen_at("plate", 0.001)], camera, mark_map, tight)
    assert a.mark is None and b.mark is None and "p1" in a.reason


def test_association_respects_facing():
    camera = Camera.thesis()
    mark_map = MarkMap([Mark("back", "plate", 4.0, 0.0, facing=0.0)])  # faces away
    pose = Pose(0.0, 0.0, 0.0, np.eye(3) * 1e-4)
    (a,) = associate([seen_at("plate", 0.0)], camera, mark_map, pose)
    assert a.mark is None and "predicted in view" in a.reason


# ------------------------------------------------------------------------------ prediction


def test_predict_marks_regions_contain_the_marks():
    camera = Camera.thesis(tilt=math.radians(5))
    mark_map = MarkMap(
        [
            Mark("a", "plate", 5.0, 0.5, 1.4),
            Mark("b", "plate", 5.0, -0.4),
            Mark("c", "plate", -3.0, 0.0, 1.0),
            Mark("d", "plate", 3.0, 3.0, 1.0),
        ]
    )
    pose = Pose(0.1, -0.1, 0.05, np.diag([0.05**2, 0.05**2, math.radians(1) ** 2]))
    preds = predict_marks(camera, mark_map, pose, camera_height=0.8)
    a, b, c, d = preds
    # Mark a: known height, so rows are predicted; the true pixel is inside the region.
    local = _vehicle_frame(pose, mark_map.get("a"))
    u, v = camera.project([[*local, 1.4]], height=0.8)[0]
    assert a.in_view and a.u == pytest.approx(u) and a.v == pytest.approx(v)
    x0, y0, x1, y1 = a.region
    assert x0 <= u < x1 and y0 <= v < y1 and y1 - y0 < camera.height
    # Mark b: no height, so the region spans every row.
    assert b.in_view and math.isnan(b.v) and b.region[1] == 0 and b.region[3] == camera.height
    # Mark c is behind, mark d far to the left: neither in view.
    assert not c.in_view and not d.in_view
    assert abs(a.bearing - math.atan2(local[1], local[0])) < 1e-12
    # More uncertainty, wider region.
    loose = dataclasses.replace(pose, covariance=pose.covariance * 16)
    wide = predict_marks(camera, mark_map, loose, camera_height=0.8)[0].region
    assert wide[2] - wide[0] > x1 - x0


def test_predict_marks_bearing_spread_is_the_pose_covariance_carried_plus_the_noise():
    camera = Camera.thesis()
    mark_map = MarkMap(
        [
            Mark("a", "plate", 5.0, 0.5, 1.2),
            Mark("b", "plate", 6.0, -0.2),
            Mark("c", "plate", 3.0, 0.2, 1.0, facing=0.0),  # its face points away
        ]
    )
    cov = np.array([[0.04, 0.01, 0.002], [0.01, 0.09, -0.003], [0.002, -0.003, 0.001]])
    pose = Pose(0.2, -0.3, 0.1, cov)
    sigma = math.radians(0.7)
    preds = predict_marks(camera, mark_map, pose, camera_height=0.8, sigma=sigma)
    xy = mark_map.xy
    truth = pose.vector
    jac = numeric_jacobian(true_bearings, truth, xy)
    np.testing.assert_allclose([p.bearing for p in preds], true_bearings(truth, xy), atol=1e-12)
    expected = np.sqrt(np.einsum("ij,jk,ik->i", jac, cov, jac) + sigma**2)
    np.testing.assert_allclose([p.bearing_std for p in preds], expected, rtol=1e-6)
    a, b, c = preds
    assert a.in_view and b.in_view and a.region is not None
    assert not c.in_view and c.region is None
    # Wider n_sigma, wider region; the same centre.
    wide = predict_marks(camera, mark_map, pose, camera_height=0.8, sigma=sigma, n_sigma=6.0)[0]
    assert wide.u == a.u and wide.region[2] - wide.region[0] > a.region[2] - a.region[0]
    assert predict_marks(camera, MarkMap([]), pose) == ()


def test_pan_to_view_centres_the_mark():
    camera = Camera.thesis(tilt=math.radians(4))
    pose = Pose(1.0, 2.0, 0.3, np.eye(3) * 1e-6)
    mark = Mark("d", "plate", 3.0, 5.0, 1.5)
    pan = pan_to_view(camera, mark, pose)
    turned = dataclasses.replace(camera, pan=pan)
    local = _vehicle_frame(pose, mark)
    u, _ = turned.project([[*local, 1.5]], height=0.5)[0]
    assert u == pytest.approx(turned.cx, abs=1e-9)
    assert predict_marks(turned, MarkMap([mark]), pose)[0].in_view


def _vehicle_frame(pose, mark):
    dx, dy = mark.x - pose.x, mark.y - pose.y
    c, s = math.cos(pose.heading), math.sin(pose.heading)
    return (c * dx + s * dy, -s * dx + c * dy)


# ------------------------------------------------------------------------------ locate


def detections_for(camera, truth, marks, height=0.8):
    out = []
    for m in marks:
        local = _vehicle_frame(Pose(*truth, np.eye(3)), m)
        u, v = camera.project([[*local, m.height or height]], height=height)[0]
        out.append(Detection(m.target, (float(u), float(v))))
    return out


WIDE = Camera(1280, 480, 300.0, 300.0, 639.5, 239.5)  # 130 degrees across


def test_locate_unique_targets_without_prior():
    marks = [
        Mark("a", "A", 4.0, 2.0, 1.0),
        Mark("b", "B", 5.0, -1.0, 1.0),
        Mark("c", "C", 3.0, 4.0, 1.2),
        Mark("d", "D", 6.0, 1.0, 0.9),
    ]
    mark_map = MarkMap(marks)
    truth = (0.5, 0.3, 0.2)
    dets = detections_for(WIDE, truth, marks) + [Detection("Z", (10.0, 10.0))]
    loc = locate(dets, WIDE, mark_map)
    assert loc.method == "fix" and loc.used == (0, 1, 2, 3)
    assert loc.unassociated == (4,) and "not on the map" in loc.reasons[4]
    dp, dh = pose_error(loc.pose, truth)
    assert dp < 1e-6 and dh < 1e-6
    assert [m.id for m in loc.marks[:4]] == ["a", "b", "c", "d"]


def test_locate_repeated_targets_without_prior_picks_the_clear_best():
    marks = [
        Mark("p1", "plate", 4.0, 2.0),
        Mark("p2", "plate", 5.0, -1.0),
        Mark("p3", "plate", 3.0, 4.0),
        Mark("o1", "outlet", 6.0, 1.0),
        Mark("o2", "outlet", 4.5, -3.0),
    ]
    mark_map = MarkMap(marks)
    truth = (0.5, 0.3, 0.2)
    dets = detections_for(WIDE, truth, marks)
    loc = locate(dets[::-1], WIDE, mark_map, sigma=math.radians(0.1))
    assert loc.pose is not None, loc.message
    dp, dh = pose_error(loc.pose, truth)
    assert dp < 1e-6 and dh < 1e-6
    assert [m.id for m in loc.marks] == ["o2", "o1", "p3", "p2", "p1"]


def test_locate_three_repeated_marks_without_prior_is_ambiguous():
    # An equilateral triangle: turning the scene by 120 degrees about its centre maps the marks
    # onto each other, so a second pose sees the same bearings with the marks permuted.
    marks = [
        Mark(f"p{k}", "plate", 5.0 + math.cos(a), math.sin(a))
        for k, a in enumerate(np.radians([0, 120, 240]))
    ]
    loc = locate(detections_for(WIDE, (0.0, 0.0, 0.0), marks), WIDE, MarkMap(marks))
    assert loc.pose is None and loc.method == "ambiguous"
    assert "ambiguous" in loc.reasons[0] and "ambiguous" in loc.message
    # every pose listed sees the three bearings exactly (the marks permuted); the truth, its
    # turns by 120 and 240 degrees, and the three from beyond the triangle (no facing given)
    xy = np.array([m.xy for m in marks])
    seen = sorted(loc.bearings)
    for p in loc.hypotheses:
        assert np.allclose(sorted(wrap(true_bearings((p.x, p.y, p.heading), xy))), seen)
    assert min(pose_error(p, (0.0, 0.0, 0.0))[0] for p in loc.hypotheses) < 1e-6
    assert len(loc.hypotheses) == 6
    assert sum(loc.probabilities) == pytest.approx(1.0)


def test_locate_with_prior_one_or_two_marks_updates_the_prior():
    marks = [Mark("p1", "plate", 4.0, 2.0), Mark("p2", "plate", 5.0, -1.0)]
    truth = (0.5, 0.3, 0.2)
    prior = Pose(0.52, 0.28, 0.21, np.diag([0.05**2, 0.05**2, math.radians(2) ** 2]))
    loc = locate(detections_for(WIDE, truth, marks), WIDE, MarkMap(marks), prior=prior)
    assert loc.method == "update" and loc.used == (0, 1)
    assert pose_error(loc.pose, truth)[1] < pose_error(prior, truth)[1]
    assert loc.pose.covariance[2, 2] < prior.covariance[2, 2]


def test_locate_with_prior_resects_and_reports_outliers():
    marks = [
        Mark(f"p{k}", "plate", 5.0 * math.cos(a), 5.0 * math.sin(a))
        for k, a in enumerate(np.radians([-60, -30, 0, 30, 60]))
    ]
    mark_map = MarkMap(marks)
    truth = (0.0, 0.0, 0.0)
    prior = Pose(0.03, -0.02, 0.01, np.diag([0.05**2, 0.05**2, math.radians(1) ** 2]))
    dets = detections_for(WIDE, truth, marks)
    loc = locate(dets, WIDE, mark_map, prior=prior, sigma=math.radians(0.1))
    assert loc.method == "update" and loc.used == (0, 1, 2, 3, 4)
    # the prior is weighed, not only started from: the error is within the posterior's own
    # spread and a fraction of the prior's
    assert pose_error(loc.pose, truth)[0] < min(2 * loc.pose.position_std, 0.2 * 0.036)
    # A false detection far from every mark's predicted bearing is left out.
    extra = Detection("plate", (WIDE.cx - 300 * math.tan(math.radians(45)), 200.0))
    loc = locate([*dets, extra], WIDE, mark_map, prior=prior, sigma=math.radians(0.1))
    assert loc.unassociated == (5,) and "gate" in loc.reasons[5]
    assert pose_error(loc.pose, truth)[0] < 2 * loc.pose.position_std


def test_locate_nothing():
    loc = locate([], Camera.thesis(), room_marks())
    assert loc.pose is None and loc.message == "no detections"


# ------------------------------------------------------------------------------ map file


GOOD_MAP = """name: lab
marks:
  - {id: A, target: plate, x: 0.0, y: 3.0, height: 1.2, facing: -90}
  - {id: 2, target: plate, x: 2.0, y: 3.0}
  - {id: C, target: outlet, x: 1, y: -1, facing: 90}
"""


def test_mark_map_load(tmp_path):
    path = tmp_path / "map.yaml"
    path.write_text(GOOD_MAP)
    m = MarkMap.load(path)
    assert m.name == "lab" and len(m) == 3
    assert [k.id for k in m.of_target("plate")] == ["A", "2"]
    a = m.get("A")
    assert (a.x, a.y, a.height) == (0.0, 3.0, 1.2)
    assert a.facing == pytest.approx(-math.pi / 2)
    assert m.get("2").height is None and m.get("2").facing is None
    np.testing.assert_array_equal(m.xy, [[0, 3], [2, 3], [1, -1]])
    with pytest.raises(KeyError):
        m.get("Z")


@pytest.mark.parametrize(
    "text, match",
    [
        ("marks: []\n", r"key `marks` must be a non-empty list"),
        ("name: lab\n", r"missing key `marks`"),
        ("mark: []\n", r"unknown key `mark`"),
        ("name: 3\nmarks: [{id: A, target: t, x: 0, y: 0}]\n", r"key `name` must be a string"),
        ("marks: [5]\n", r"key `marks\[0\]` must be a mapping"),
        ("marks: [{id: A, target: t, x: 0}]\n", r"missing key `marks\[0\]\.y`"),
        ("marks: [{id: A, target: t, x: 0, y: 0, z: 1}]\n", r"unknown key `marks\[0\]\.z`"),
        (
            "marks: [{id: A, target: t, x: 0, y: 0}, {id: B, target: t, x: 0, y: 1},"
            " {id: C, target: t, x: a, y: 0}]\n",
            r"key `marks\[2\]\.x` must be a finite number",
        ),
        ("marks: [{id: A, target: t, x: 0, y: .inf}]\n", r"key `marks\[0\]\.y` must be a finite"),
        (
            "marks: [{id: A, target: t, x: 0, y: 0, height: true}]\n",
            r"key `marks\[0\]\.height` must be a finite",
        ),
        (
            "marks: [{id: A, target: t, x: 0, y: 0, facing: east}]\n",
            r"key `marks\[0\]\.facing` must be a finite",
        ),
        ("marks: [{id: [1], target: t, x: 0, y: 0}]\n", r"key `marks\[0\]\.id` must be"),
        ("marks: [{id: A, target: 3, x: 0, y: 0}]\n", r"key `marks\[0\]\.target` must be"),
        (
            "marks: [{id: A, target: t, x: 0, y: 0}, {id: A, target: u, x: 1, y: 0}]\n",
            r"key `marks\[1\]\.id` repeats the id 'A' of marks\[0\]",
        ),
    ],
)
def test_mark_map_load_errors(tmp_path, text, match):
    path = tmp_path / "map.yaml"
    path.write_text(text)
    with pytest.raises(ValueError, match=f"map.yaml: {match}"):
        MarkMap.load(path)


def test_mark_map_constructor_checks():
    with pytest.raises(ValueError, match="repeats the id"):
        MarkMap([Mark("a", "t", 0, 0), Mark("a", "t", 1, 1)])
    with pytest.raises(TypeError, match="marks\\[0\\]"):
        MarkMap([(0, 0)])
    with pytest.raises(ValueError, match="`x`"):
        Mark("a", "t", math.nan, 0)


def test_argument_errors():
    xy = np.array([[0.0, 4.0], [3.0, 3.0], [-2.0, 5.0]])
    with pytest.raises(ValueError, match="bearings"):
        triangulate3([0.1, 0.2], xy)
    with pytest.raises(ValueError, match="marks"):
        resect([0.1, 0.2, 0.3], xy[:2])
    with pytest.raises(ValueError, match="sigma"):
        resect([0.1, 0.2, 0.3], xy, -1.0)
    with pytest.raises(ValueError, match="bearings"):
        resect([0.1, math.nan, 0.3], xy)
    with pytest.raises(ValueError, match="covariance"):
        Pose(0, 0, 0, np.eye(2))
    with pytest.raises(TypeError, match="prior"):
        resect([0.1, 0.2, 0.3], xy, prior="here")


def test_pose_helpers():
    pose = Pose(1.0, 2.0, 3 * math.pi, np.diag([0.04, 0.09, 0.01]))
    assert pose.heading == pytest.approx(-math.pi)
    assert pose.std == pytest.approx((0.2, 0.3, 0.1))
    assert pose.position_std == pytest.approx(math.sqrt(0.13))
    assert pose.bearing_to([2.0, 2.0]) == pytest.approx(math.pi, abs=1e-12) or pose.bearing_to(
        [2.0, 2.0]
    ) == pytest.approx(-math.pi, abs=1e-12)
