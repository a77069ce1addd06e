"""track on a simulated drive written as a bag: poses against the truth, records, output bag."""

import dataclasses
import json
import math

import numpy as np
import pytest
from consistency import inside_share_ok

pytest.importorskip("rosbags")

from vislandmark.apps.recording import record_drive  # noqa: E402
from vislandmark.apps.track import POSE_TOPIC, track, write_track  # noqa: E402
from vislandmark.pose import Camera, Pose  # noqa: E402
from vislandmark.recognition import Recognizer  # noqa: E402
from vislandmark.sources import CapturedFrame  # noqa: E402
from vislandmark.sources.bags import BagSource, read_odometry  # noqa: E402
from vislandmark.synth.drive import simulate_drive  # noqa: E402
from vislandmark.targets import builtin_targets  # noqa: E402


@pytest.fixture(scope="module")
def drive_bag(tmp_path_factory):
    """A 6 s drive at 15 frames/s (90 frames) with 3 % scale error and 3°/m heading drift."""
    drive = simulate_drive(6.0, 15.0, scale_error=0.03, heading_drift=math.radians(3.0), seed=2)
    path = tmp_path_factory.mktemp("drive") / "drive.bag"
    record_drive(drive, path, "rosbag1")
    return drive, path


@pytest.fixture(scope="module")
def records(drive_bag):
    drive, path = drive_bag
    return list(track(path, drive.mark_map(), camera=drive.camera, odometry=read_odometry(path)))


def _errors(drive, records, first=0):
    est = np.array([[r.pose.x, r.pose.y, r.pose.heading] for r in records])
    truth = drive.truth[first : first + len(est)]
    e = np.hypot(*(est[:, :2] - truth[:, :2]).T)
    dh = (est[:, 2] - truth[:, 2] + math.pi) % (2 * math.pi) - math.pi
    return e, np.degrees(np.abs(dh))


def _nees(drive, records):
    """Squared Mahalanobis distance of each claimed pose's error under its own covariance."""
    out = []
    for r in records:
        e = r.pose.vector - drive.truth[r.frame]
        e[2] = (e[2] + math.pi) % (2 * math.pi) - math.pi
        out.append(float(e @ np.linalg.solve(r.pose.covariance, e)))
    return np.array(out)


def test_every_frame_has_a_pose_close_to_the_truth(drive_bag, records):
    drive, _ = drive_bag
    assert len(records) == len(drive)
    start = next(i for i, r in enumerate(records) if r.pose is not None)
    assert records[start].method == "start" and start < len(records) // 2
    assert all(r.pose is not None and r.state == "tracking" for r in records[start:])
    assert all(why for r in records[:start] for why in r.reasons)
    # every claimed pose holds its covariance (chi-square, 3 dof: 7.81 is its 95 % point), as a
    # consistent filter would at least 99 % of the time
    nees = _nees(drive, records[start:])
    assert inside_share_ok(nees) and nees.max() < 16.3
    settled = start + 22  # 1.5 s after the start
    e, eh = _errors(drive, records[settled:], settled)
    assert np.median(e) < 0.03 and np.percentile(e, 95) < 0.08
    assert np.median(eh) < 0.3 and np.percentile(eh, 95) < 0.5
    dead = np.hypot(*(drive.dead_reckoning()[:, :2] - drive.truth[:, :2]).T)
    assert dead.max() > 3 * np.percentile(e, 95)
    assert [r.frame for r in records] == list(range(len(drive)))
    np.testing.assert_allclose([r.stamp for r in records], drive.stamps, atol=1e-6)
    assert sum(r.method == "update" for r in records) > len(records) / 2


def test_the_json_record_carries_the_locate_pose_object(records):
    rec = next(r for r in records if r.used)
    assert records[0].to_json()["pose"] is None
    out = json.loads(json.dumps(rec.to_json()))
    assert set(out) == {
        "stamp",
        "frame",
        "state",
        "method",
        "pose",
        "hypotheses",
        "candidates",
        "marks",
        "unused",
    }
    assert set(out["pose"]) == {"x", "y", "heading_deg", "std", "protection_m"}
    assert set(out["pose"]["std"]) == {"x", "y", "heading_deg"}
    assert out["pose"]["protection_m"] >= 3 * max(out["pose"]["std"]["x"], out["pose"]["std"]["y"])
    assert out["pose"]["heading_deg"] == pytest.approx(math.degrees(rec.pose.heading), abs=1e-3)
    assert [m["id"] for m in out["marks"]] == [m.id for m in rec.marks if m is not None]
    assert all(u["reason"] for r in records for u in r.to_json()["unused"])
    assert {"target", "center", "bearing_deg"} <= set(out["marks"][0])


def test_without_odometry_a_prior_starts_the_track(drive_bag):
    drive, path = drive_bag
    x, y, h = drive.truth[0]
    prior = Pose(x + 0.1, y - 0.1, h + 0.02, np.diag([0.04, 0.04, 0.01]))
    frames = [f for f, _ in zip(BagSource(path), range(30))]
    recs = list(track(frames, drive.mark_map(), camera=drive.camera, prior=prior))
    assert recs[0].method == "start" and all(r.pose is not None for r in recs)
    e, _ = _errors(drive, recs)
    assert e[0] < math.hypot(0.1, 0.1)
    assert inside_share_ok(_nees(drive, recs))


def test_a_camera_of_another_aspect_is_refused_and_one_of_the_same_is_rescaled(drive_bag):
    drive, _ = drive_bag
    frames = [CapturedFrame(0, 0.0, np.zeros((480, 512), np.uint8), "f")]
    wrong = Camera(640, 512, 900.0, 900.0, 319.5, 255.5)
    with pytest.raises(
        ValueError, match=r"calibrated for 640x512 pixels but the frames are 512x480"
    ):
        list(track(frames, drive.mark_map(), camera=wrong, camera_name="cam.yaml"))
    # the drive's own camera at twice the resolution: scaled back, said once, same poses
    big = drive.camera.scaled(1024, 960)
    assert big.scaled(512, 480) == drive.camera
    notes = []
    frames = [
        CapturedFrame(i, float(s), drive.image(i), "f") for i, s in enumerate(drive.stamps[:30])
    ]
    got = list(track(frames, drive.mark_map(), camera=big, on_note=notes.append))
    want = list(track(frames, drive.mark_map(), camera=drive.camera))
    assert len(notes) == 1 and "same aspect ratio" in notes[0] and "scaled by 0.5" in notes[0]
    assert [r.pose for r in got] == [r.pose for r in want]


def test_before_the_start_records_say_why(drive_bag):
    drive, _ = drive_bag
    blank = [CapturedFrame(i, float(i), np.full((480, 512), 90, np.uint8), "f") for i in range(2)]
    recs = list(track(blank, drive.mark_map()))
    assert [r.pose for r in recs] == [None, None] and recs[0].method == "none"
    assert recs[0].to_json()["pose"] is None


@pytest.mark.parametrize("name", ["out.mcap", "out.bag"])
def test_write_track_reads_back(tmp_path, drive_bag, records, name):
    from rosbags.highlevel import AnyReader

    path = tmp_path / name
    with_pose = [r for r in records if r.pose is not None]
    assert write_track(records, path) == len(with_pose)
    with AnyReader([path]) as reader:
        by_topic = {c.topic: c for c in reader.connections}
        poses = [
            reader.deserialize(raw, c.msgtype)
            for c, _, raw in reader.messages([by_topic[POSE_TOPIC]])
        ]
        marks = [
            reader.deserialize(raw, c.msgtype)
            for c, _, raw in reader.messages([by_topic["/vislandmark/detections"]])
        ]
    assert by_topic[POSE_TOPIC].msgtype == "geometry_msgs/msg/PoseWithCovarianceStamped"
    assert len(poses) == len(with_pose)
    p, r = poses[5], with_pose[5]
    assert p.pose.pose.position.x == pytest.approx(r.pose.x)
    assert 2 * math.atan2(p.pose.pose.orientation.z, p.pose.pose.orientation.w) == pytest.approx(
        r.pose.heading
    )
    written = p.pose.covariance.reshape(6, 6)
    assert written[5, 5] == pytest.approx(r.pose.covariance[2, 2])
    # the position's covariance holds the protection radius: its 1 - 1e-3 circle covers it
    smallest = np.linalg.eigvalsh(written[:2, :2])[0]
    assert math.sqrt(-2 * math.log(1e-3) * smallest) >= r.protection_m * (1 - 1e-9)
    assert np.all(np.linalg.eigvalsh(written[:2, :2] - r.pose.covariance[:2, :2]) >= -1e-12)
    stamp = p.header.stamp.sec + p.header.stamp.nanosec * 1e-9
    assert stamp == pytest.approx(r.stamp, abs=1e-6)
    assert len(marks) == sum(len(r.detections) for r in records)
    assert {m.ns for m in marks} <= {"used", "unused"}


class _Perturbed:
    """The drive's recognizer, its detections' centres moved by N(0, px) pixels sideways, and
    from frame ``single`` on, one detection kept of each frame's."""

    def __init__(self, mark_map, px, single=None, seed=0):
        wanted = {m.target for m in mark_map.marks}
        self.recognizer = Recognizer([t for t in builtin_targets() if t.name in wanted])
        self.rng, self.px, self.single, self.frame = np.random.default_rng(seed), px, single, 0

    def recognize(self, image):
        out = self.recognizer.recognize(image)
        dets = [
            dataclasses.replace(d, center=(d.center[0] + self.rng.normal(0, self.px), d.center[1]))
            for d in out.detections
        ]
        if self.single is not None and self.frame >= self.single:
            dets = dets[:1]
        self.frame += 1
        return dataclasses.replace(out, detections=tuple(dets))


@pytest.mark.parametrize(
    "px, focal, single",
    [(1.6, 1.0, None), (0.0, 1.01, None), (0.0, 1.0, 60)],
    ids=["bearing noise 0.1 deg", "focal length 1 % off", "one mark a frame"],
)
def test_the_defaults_hold_with_real_looking_bearings(drive_bag, px, focal, single):
    """0.1° of bearing noise (1.6 px), a 1 % focal-length error, or one mark a frame from
    frame 60 on: every claimed pose holds its covariance, and once the filter has settled
    (the second half) the position is within the aims. The heading's p95 is held to 1°: the
    pose starts from the first two marks (frame 3) and the marks hang in one corner, so its
    heading is told from its sideways position only slowly."""
    drive, path = drive_bag
    c = drive.camera
    camera = Camera(
        c.width, c.height, c.fx * focal, c.fy * focal, c.cx, c.cy, mount_height=c.mount_height
    )
    recognizer = _Perturbed(drive.mark_map(), px, single)
    recs = list(
        track(
            BagSource(path),
            drive.mark_map(),
            camera=camera,
            recognizer=recognizer,
            odometry=read_odometry(path),
        )
    )
    half = len(recs) // 2
    assert all(r.pose is not None for r in recs[half:])
    if single is not None:
        assert all(len(r.used) <= 1 for r in recs[single:]) and sum(
            len(r.used) == 1 for r in recs[single:]
        ) > 0.8 * (len(recs) - single)
    e, eh = _errors(drive, recs[half:], half)
    assert np.median(e) < 0.03 and np.percentile(e, 95) < 0.08
    assert np.percentile(eh, 95) < 1.0
    claimed = [r for r in recs if r.pose is not None]
    assert inside_share_ok(_nees(drive, claimed))
