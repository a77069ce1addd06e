"""The vehicle's path through the command line: bags into watch, batch and track, the output
bag against the truth, and the checks that keep a wrong camera, noise or image from passing."""

import json
import math
import re
import struct
import zlib

import cv2
import numpy as np
import pytest

pytest.importorskip("rosbags")

import vislandmark as vl  # noqa: E402
from vislandmark.apps import RecognizerSpec, pool_size, run_batch  # noqa: E402
from vislandmark.apps.recording import record_drive  # noqa: E402
from vislandmark.apps.track import POSE_TOPIC  # noqa: E402
from vislandmark.cli import (
    build_parser,  # noqa: E402
    main,  # noqa: E402
)
from vislandmark.pose import DEFAULT_SIGMA, Camera  # noqa: E402
from vislandmark.sources import ImageFileError, read_image  # noqa: E402
from vislandmark.synth import render_lab, simulate_drive  # noqa: E402


@pytest.fixture(scope="module")
def drive(tmp_path_factory):
    """A 5 s drive at 15 frames/s as a ROS 1 bag (raw mono8) and an MCAP bag (PNG), and its map."""
    root = tmp_path_factory.mktemp("vehicle")
    d = simulate_drive(5.0, 15.0, seed=3)
    record_drive(d, root / "raw.bag", "rosbag1")
    record_drive(d, root / "png", "mcap", compressed=True)
    d.mark_map().save(root / "map.yaml")
    return d, root


def _lines(text):
    return [json.loads(line) for line in text.splitlines() if line.startswith("{")]


@pytest.mark.parametrize("bag", ["raw.bag", "png"])
def test_watch_reads_a_bag_with_frame_and_header_stamp(drive, bag, capsys):
    d, root = drive
    assert main(["watch", str(root / bag), "--json", "--max-frames", "10"]) == 0
    lines = _lines(capsys.readouterr().out)
    assert [o["frame"] for o in lines] == list(range(10))
    assert [o["stamp"] for o in lines] == pytest.approx(d.stamps[:10], abs=1e-6)
    assert "timestamp" not in lines[0] and all(o["detections"] for o in lines)


@pytest.mark.parametrize("bag", ["raw.bag", "png"])
def test_recognize_reads_every_frame_of_a_bag_as_watch_does(drive, bag, capsys):
    d, root = drive
    assert main(["recognize", str(root / bag), "--json"]) == 0
    lines = _lines(capsys.readouterr().out)
    assert [o["frame"] for o in lines] == list(range(len(d.stamps)))
    assert [o["stamp"] for o in lines] == pytest.approx(d.stamps, abs=1e-6)
    assert all(o["image"] == str(root / bag) for o in lines)
    assert main(["watch", str(root / bag), "--json"]) == 0
    watched = _lines(capsys.readouterr().out)
    for seen, recognised in zip(watched, lines, strict=True):
        assert seen["detections"] == recognised["detections"]
    assert main(["recognize", str(root / bag)]) == 0
    assert "[frame 0, " in capsys.readouterr().out


def test_recognize_refuses_a_topic_without_a_bag_and_names_a_bad_bag(drive, tmp_path, capsys):
    _, root = drive
    cv2.imwrite(str(tmp_path / "a.png"), np.zeros((20, 20), np.uint8))
    assert main(["recognize", str(tmp_path / "a.png"), "--topic", "/cam"]) == 2
    assert "--topic: no input is a bag" in capsys.readouterr().err
    assert main(["recognize", str(root / "raw.bag"), "--topic", "/odom"]) == 2
    err = capsys.readouterr().err
    assert "/odom" in err and len(err.splitlines()) == 1


def test_a_topic_is_refused_for_what_is_not_a_bag(drive, tmp_path, capsys):
    _, root = drive
    cv2.imwrite(str(tmp_path / "a.png"), np.zeros((20, 20), np.uint8))
    assert main(["watch", str(tmp_path), "--topic", "/cam"]) == 2
    assert "not a bag, so it has no topic '/cam'" in capsys.readouterr().err
    assert main(["watch", str(root / "raw.bag"), "--topic", "/odom"]) == 2
    err = capsys.readouterr().err
    assert "'/odom' is nav_msgs/msg/Odometry, not image" in err and len(err.splitlines()) == 1


def test_track_writes_a_bag_whose_poses_follow_the_truth(drive, tmp_path, capsys):
    d, root = drive
    out = tmp_path / "run.mcap"
    argv = ["track", str(root / "raw.bag"), "--map", str(root / "map.yaml"), "--json"]
    assert main([*argv, "-o", str(out)]) == 0
    captured = capsys.readouterr()
    lines = _lines(captured.out)
    assert [o["frame"] for o in lines] == list(range(len(d)))
    first = next(i for i, o in enumerate(lines) if o["pose"] is not None)
    assert all(o["pose"] is not None for o in lines[first:])
    assert set(lines[-1]) == {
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
    assert lines[-1]["state"] == "tracking" and lines[-1]["hypotheses"] >= 1
    assert set(lines[-1]["pose"]) == {"x", "y", "heading_deg", "std", "protection_m"}
    assert "frames/s" in captured.err

    from rosbags.highlevel import AnyReader

    with AnyReader([out]) as reader:
        conns = [c for c in reader.connections if c.topic == POSE_TOPIC]
        poses = []
        for conn, _, raw in reader.messages(conns):
            msg = reader.deserialize(raw, conn.msgtype)
            stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            p, q = msg.pose.pose.position, msg.pose.pose.orientation
            poses.append((stamp, p.x, p.y, 2 * math.atan2(q.z, q.w), msg.pose.covariance[0]))
    poses = np.array(poses)
    assert len(poses) == len(d) - first
    np.testing.assert_allclose(poses[:, 0], d.stamps[first:], atol=1e-6)
    error = np.hypot(poses[:, 1] - d.truth[first:, 0], poses[:, 2] - d.truth[first:, 1])
    dh = (poses[:, 3] - d.truth[first:, 2] + math.pi) % (2 * math.pi) - math.pi
    # each pose within 3 sigma of its own stated x and y standard deviations
    std = np.sqrt(poses[:, 4])
    assert np.median(error) < 0.04 and np.all(np.abs(poses[:, 1] - d.truth[first:, 0]) < 3 * std)
    assert np.all(poses[:, 4] > 0)
    heading_std = np.radians([o["pose"]["std"]["heading_deg"] for o in lines[first:]])
    assert np.all(np.abs(dh) < 3 * heading_std)
    # the same poses as the JSON lines (printed to 4 decimals)
    xs = np.array([o["pose"]["x"] for o in lines[first:]])
    np.testing.assert_allclose(xs, poses[:, 1], atol=1e-4)


def test_track_with_odometry_from_a_csv_and_errors_as_one_line(drive, tmp_path, capsys):
    d, root = drive
    odo = d.odometry
    csv = tmp_path / "odom.csv"
    rows = [f"{t:.6f},{x:.6f},{y:.6f},{math.degrees(h):.6f}" for t, x, y, h in zip(*odo)]
    csv.write_text("stamp,x,y,heading\n" + "\n".join(rows) + "\n")
    argv = ["track", str(root / "png"), "--map", str(root / "map.yaml"), "--json"]
    assert main([*argv, "--odom-csv", str(csv)]) == 0
    lines = _lines(capsys.readouterr().out)
    assert lines[-1]["pose"] is not None
    last = lines[-1]["pose"]
    assert math.hypot(last["x"] - d.truth[-1, 0], last["y"] - d.truth[-1, 1]) < 0.1
    assert main([*argv, "--sigma", "0"]) == 2
    assert "--sigma 0.0" in capsys.readouterr().err
    assert main(["track", str(root / "png"), "--map", str(tmp_path / "none.yaml")]) == 2
    assert len(capsys.readouterr().err.splitlines()) == 1


def test_batch_reads_a_bag_frame_by_frame_and_resumes(drive, tmp_path):
    d, root = drive
    out = tmp_path / "bag.jsonl"
    summary = run_batch(root / "raw.bag", RecognizerSpec(), out, progress=False)
    lines = _lines(out.read_text())
    assert summary.processed == len(d) == len(lines) and not summary.errors
    assert list(lines[0])[:3] == ["image", "frame", "stamp"]
    assert [o["stamp"] for o in lines] == pytest.approx(d.stamps, abs=1e-6)
    again = run_batch(root / "raw.bag", RecognizerSpec(), out, progress=False)
    assert (again.skipped, again.processed) == (len(d), 0)


# ---------------------------------------------------------------------------------------------
# No silent wrong answer


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    root = tmp_path_factory.mktemp("lab")
    scene, view, _ = vl.synth.lab_scene("lab")
    cv2.imwrite(str(root / "lab.png"), render_lab("lab").image)
    scene.mark_map().save(root / "map.yaml")
    return root, view.camera


def test_locate_refuses_a_camera_of_another_aspect_naming_file_and_sizes(lab, capsys):
    root, camera = lab
    wrong = Camera(640, 512, 900.0, 900.0, 319.5, 255.5)
    wrong.save(root / "wrong.yaml")
    argv = ["locate", str(root / "lab.png"), "--map", str(root / "map.yaml")]
    assert main([*argv, "--camera", str(root / "wrong.yaml")]) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.splitlines()) == 1
    assert "wrong.yaml" in err and "640x512" in err and "512x480" in err


def test_locate_rescales_a_camera_of_the_same_aspect_and_says_so(lab, capsys):
    root, camera = lab
    camera.scaled(1024, 960).save(root / "big.yaml")
    argv = ["locate", str(root / "lab.png"), "--map", str(root / "map.yaml"), "--json"]
    assert main(argv) == 0
    want = json.loads(capsys.readouterr().out)
    assert main([*argv, "--camera", str(root / "big.yaml")]) == 0
    out, err = capsys.readouterr()
    got = json.loads(out)
    assert "big.yaml is calibrated for 1024x960" in err and "scaled by 0.5" in err
    assert len(err.splitlines()) == 1
    assert got["pose"] is not None and got["pose"] == want["pose"]


def test_scaled_camera_keeps_every_bearing():
    cam = Camera(640, 480, 700.0, 710.0, 321.0, 239.0, (0.1, -0.05, 0.001, 0.0))
    half = cam.scaled(320, 240)
    u, v = np.array([10.0, 320.0, 600.0]), np.array([5.0, 240.0, 470.0])
    np.testing.assert_allclose(
        half.bearings((u + 0.5) / 2 - 0.5, (v + 0.5) / 2 - 0.5), cam.bearings(u, v), atol=1e-12
    )
    with pytest.raises(ValueError, match="aspect ratios differ"):
        cam.scaled(320, 200)
    assert cam.for_frame(640, 480) is cam


def test_one_bearing_noise_default_for_locate_track_and_demo():
    parser = build_parser()
    for argv in (
        ["locate", "x.png", "--map", "m.yaml"],
        ["track", "x.bag", "--map", "m.yaml"],
        ["demo"],
    ):
        assert math.radians(parser.parse_args(argv).sigma) == pytest.approx(DEFAULT_SIGMA)


def test_the_demo_map_holds_every_mark_the_demo_names(tmp_path, capsys):
    assert main(["demo", "-o", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    mapped = {m.id for m in vl.MarkMap.load(tmp_path / "map.yaml").marks}
    table = [line for line in out.splitlines() if re.match(r"  [a-z]", line)][1:]
    named = set()
    for line in table:
        last = line.split()[-1] if "(" not in line else None
        if last is not None:
            named.add(last)
        named.update(re.findall(r"feature of (\w+)", line))
    assert named and named <= mapped
    assert f"bearing noise of {math.degrees(DEFAULT_SIGMA):g}°" in out
    # a scene without mapped marks writes no map, and still exits 0
    assert main(["demo", "-o", str(tmp_path / "c"), "--scene", "clutter"]) == 0
    assert "no map" in capsys.readouterr().out


def test_batch_resume_retries_the_images_that_failed(tmp_path):
    folder = tmp_path / "run"
    folder.mkdir()
    image = render_lab("lab").image
    for i in range(3):
        cv2.imwrite(str(folder / f"f{i}.png"), image)
    (folder / "f1.png").write_bytes(b"not a png")
    out = tmp_path / "out.jsonl"
    first = run_batch(folder, RecognizerSpec(), out, workers=1, progress=False)
    assert len(first.errors) == 1
    cv2.imwrite(str(folder / "f1.png"), image)
    second = run_batch(folder, RecognizerSpec(), out, workers=1, progress=False)
    assert (second.skipped, second.processed, second.retried) == (2, 1, 1)
    assert not second.errors and "1 retried after an error" in second.format()
    lines = _lines(out.read_text())
    assert len(lines) == 3 and not any("error" in o for o in lines)
    assert sorted(o["image"].rsplit("/", 1)[1] for o in lines) == ["f0.png", "f1.png", "f2.png"]


def test_the_pool_is_sized_to_the_job():
    assert pool_size(8, 60, 0.003) == 1  # 60 small images: this process
    assert pool_size(8, 2000, 0.003) == 2
    assert pool_size(2, 10_000, 0.05) == 2
    assert pool_size(1, 10_000, 0.05) == 1


def _png_header(width, height):
    def chunk(kind, data):
        return (
            struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
        )

    return b"\x89PNG\r\n\x1a\n" + chunk(
        b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    )


def test_images_declaring_too_many_pixels_are_refused_before_decoding(tmp_path, capsys):
    bomb = tmp_path / "bomb.png"
    bomb.write_bytes(_png_header(100_000, 100_000) + b"\x00" * 64)
    with pytest.raises(ImageFileError, match=r"100000x100000 = 10000000000 pixels, more than"):
        read_image(bomb)
    small = tmp_path / "small.jpg"
    cv2.imwrite(str(small), np.zeros((30, 70), np.uint8))
    with pytest.raises(ImageFileError, match="70x30 = 2100 pixels"):
        read_image(small, max_pixels=2000)
    tiff = tmp_path / "small.tif"
    cv2.imwrite(str(tiff), np.zeros((30, 70), np.uint8))
    with pytest.raises(ImageFileError, match="70x30 = 2100 pixels"):
        read_image(tiff, max_pixels=2000)
    assert read_image(small, max_pixels=2100).shape == (30, 70)
    assert main(["recognize", str(small), "--json"]) == 0
    capsys.readouterr()
    assert main(["locate", str(small), "--map", str(tmp_path / "x.yaml")]) == 2
    capsys.readouterr()
    lab_map = tmp_path / "map.yaml"
    vl.synth.lab_scene("lab")[0].mark_map().save(lab_map)
    assert main(["locate", str(small), "--map", str(lab_map), "--max-pixels", "100"]) == 2
    assert "more than the limit of 100" in capsys.readouterr().err
