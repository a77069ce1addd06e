"""The simulated drive: its path, its drifting odometry, and the bag it writes."""

import math

import numpy as np
import pytest

from vislandmark.synth.drive import shuttle_path, simulate_drive


def test_the_path_is_smooth_and_reverses_at_each_end():
    t = np.arange(0.0, 20.0, 0.01)
    xy, heading, forward = shuttle_path(t)
    step = np.hypot(*np.diff(xy, axis=0).T)
    assert step.max() / 0.01 < 0.7  # m/s
    assert np.abs(np.diff(np.unwrap(heading))).max() < math.radians(1.0)
    assert forward[0] and not forward[np.searchsorted(t, 7.0)]
    far, near = xy[0], xy[np.searchsorted(t, 5.0) - 1]
    assert np.hypot(*(far - (7.6, 5.6))) == pytest.approx(4.3, abs=1e-6)
    assert np.hypot(*(near - (7.6, 5.6))) == pytest.approx(2.3, abs=1e-3)


def test_odometry_without_noise_shows_exactly_its_scale_and_heading_bias():
    drive = simulate_drive(
        10.0,
        20.0,
        scale_error=0.03,
        heading_drift=math.radians(2.0),
        slip=0.0,
        turn_noise=0.0,
        drift_noise=0.0,
    )
    odo, true = drive.odometry, drive.odometry_truth
    travelled = np.hypot(*np.diff(true[:, :2], axis=0).T).sum()
    measured = np.hypot(np.diff(odo.x), np.diff(odo.y)).sum()
    assert measured == pytest.approx(1.03 * travelled, rel=1e-3)
    turned = np.unwrap(odo.heading)[-1] - (true[-1, 2] - true[0, 2])
    assert turned == pytest.approx(math.radians(2.0) * travelled, rel=1e-3)
    assert (odo.x[0], odo.y[0], odo.heading[0]) == (0.0, 0.0, 0.0)


def test_dead_reckoning_of_perfect_odometry_is_the_truth_and_drift_grows():
    perfect = simulate_drive(
        6.0, 15.0, scale_error=0.0, heading_drift=0.0, slip=0.0, turn_noise=0.0, drift_noise=0.0
    )
    np.testing.assert_allclose(perfect.dead_reckoning()[:, :2], perfect.truth[:, :2], atol=1e-3)
    bad = simulate_drive(60.0, 5.0, scale_error=0.03, heading_drift=math.radians(3.0))
    err = np.hypot(*(bad.dead_reckoning()[:, :2] - bad.truth[:, :2]).T)
    assert err.max() > 0.5


def test_frames_render_and_the_map_holds_the_lab_marks():
    drive = simulate_drive(0.2, 10.0)
    image = drive.image(0)
    assert image.shape == (480, 512) and image.dtype == np.uint8
    assert {m.id for m in drive.mark_map().marks} == {"W1", "S1", "O1", "G1", "M1"}
    with pytest.raises(ValueError, match="fps"):
        simulate_drive(1.0, 0.0)


@pytest.mark.parametrize(("fmt", "name"), [("rosbag1", "d.bag"), ("rosbag2", "d"), ("mcap", "d")])
def test_a_recorded_drive_holds_frames_odometry_and_truth(tmp_path, fmt, name):
    pytest.importorskip("rosbags")
    from vislandmark.apps.recording import CAMERA_TOPIC, TRUTH_TOPIC, record_drive
    from vislandmark.sources.bags import BagSource, read_odometry

    drive = simulate_drive(0.3, 10.0, odom_rate=20.0)
    path = tmp_path / name
    record_drive(drive, path, fmt, compressed=fmt == "mcap")
    frames = list(BagSource(path))
    assert len(frames) == len(drive)
    np.testing.assert_allclose([f.timestamp for f in frames], drive.stamps, atol=1e-6)
    np.testing.assert_array_equal(frames[1].image, drive.image(1))
    odo = read_odometry(path)
    np.testing.assert_allclose(odo.x, drive.odometry.x, atol=1e-12)
    np.testing.assert_allclose(odo.heading, drive.odometry.heading, atol=1e-12)
    from rosbags.highlevel import AnyReader

    with AnyReader([path]) as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
        truth = [
            reader.deserialize(raw, c.msgtype)
            for c, _, raw in reader.messages(
                [c for c in reader.connections if c.topic == TRUTH_TOPIC]
            )
        ]
    camera = CAMERA_TOPIC + ("/compressed" if fmt == "mcap" else "")
    assert topics[camera].endswith("Image")
    assert len(truth) == len(drive)
    q = truth[2].pose.orientation
    assert truth[2].pose.position.x == pytest.approx(drive.truth[2, 0])
    assert 2 * math.atan2(q.z, q.w) == pytest.approx(drive.truth[2, 2])


def test_pose_errors_measure_distance_and_the_wrapped_heading_against_the_truth():
    d = simulate_drive(1.0, 5.0, seed=1)
    truth = d.truth[[0, 2]]
    poses = truth + np.array([[0.03, -0.04, 2 * np.pi - 0.01], [0.0, 0.0, -0.02]])
    position, heading = d.pose_errors(poses, [0, 2])
    assert position == pytest.approx([0.05, 0.0])
    assert heading == pytest.approx([0.01, 0.02])


def _in_view(drive, frame):
    """Ids of the mapped marks whose centre projects into frame ``frame`` (geometry alone)."""
    from vislandmark.tracking.motion import relative

    x, y, h = drive.truth[frame]
    out = []
    for m in drive.mark_map().marks:
        rel = relative([x, y, h], [m.x, m.y, 0.0])
        u, v = drive.camera.project([rel[0], rel[1], m.height], height=drive.camera_height)
        if m.faces(x, y) and 0 <= u < drive.camera.width and 0 <= v < drive.camera.height:
            out.append(m.id)
    return out


def test_the_coded_aisle_tells_every_pair_of_neighbours_apart_and_the_equal_one_does_not():
    from vislandmark.synth.aisle import aisle_scene

    coded = [m.centre[2] for m in aisle_scene(14, heights="coded").marks]
    pairs = list(zip(coded, coded[1:]))
    assert len(set(pairs)) == len(pairs) == 13
    assert max(coded) - min(coded) == pytest.approx(0.24)
    equal = {m.centre[2] for m in aisle_scene(14).marks}
    assert equal == {1.1}


def test_the_aisle_drive_sees_two_or_three_marks_and_its_gap_none_over_a_metre():
    from vislandmark.synth.aisle import AislePath, aisle_drive, aisle_scene

    drive = aisle_drive(aisle_scene(14, gap_after=4, gap=1.0), AislePath(end=9.0), fps=10)
    seen = [_in_view(drive, i) for i in range(len(drive))]
    counts = np.array([len(s) for s in seen])
    assert np.median(counts[counts > 0]) >= 2 and counts.max() <= 3
    blind = drive.truth[counts == 0, 0]
    step = np.abs(np.diff(drive.truth[:, 0])).max()
    assert blind.max() - blind.min() >= 1.0 - 2 * step
    assert all(m.facing == pytest.approx(math.radians(270.0)) for m in drive.mark_map().marks)


def test_the_distractor_is_in_the_scene_but_not_on_the_map():
    from vislandmark.synth.aisle import aisle_drive, aisle_scene

    drive = aisle_drive(aisle_scene(8, distractor=3))
    ids = {m.id for m in drive.mark_map().marks}
    assert "X1" not in ids and {"W1", "Q0", "Q7"} <= ids
    assert any(m.id == "X1" for m in drive.scene.marks)
    assert {m.target for m in drive.mark_map().marks} == {"gray-squares-a", "wang-two-bar"}


def test_an_aisle_drive_reverses_with_its_heading_kept():
    from vislandmark.synth.aisle import AislePath, aisle_drive
    from vislandmark.tracking.motion import increments

    drive = aisle_drive(path=AislePath(end=4.0, back=2.0, forward_s=8.0, reverse_s=6.0), fps=10)
    d, _ = increments(drive.odometry_truth)
    assert d.min() < -0.005 and d.max() > 0.005
    assert np.abs(drive.truth[:, 2]).max() < math.radians(10.0)
    assert drive.truth[-1, 0] == pytest.approx(2.0, abs=0.05)
