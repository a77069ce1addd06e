"""The drive workflow of the README on the command line: the camera file beside the recording,
Ctrl-C during track and batch, the map's own target files, --add-target, a folder of images as a
drive (--fps, stamps from the names), and one overwrite rule (--force)."""

import json
import math
import os
import signal
from pathlib import Path

import cv2
import numpy as np
import pytest

pytest.importorskip("rosbags")

from vislandmark.apps.batch import run_batch  # noqa: E402
from vislandmark.apps.recording import record_drive  # noqa: E402
from vislandmark.apps.track import track  # noqa: E402
from vislandmark.apps.workers import RecognizerSpec  # noqa: E402
from vislandmark.cli import EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_OK, main  # noqa: E402
from vislandmark.pose import Camera, Mark, MarkMap  # noqa: E402
from vislandmark.sources.bags import BagSource, read_odometry  # noqa: E402
from vislandmark.synth.drive import simulate_drive  # noqa: E402
from vislandmark.targets import builtin_target, save_target  # noqa: E402

TABLE_4_1 = Path(__file__).parent / "data" / "table_4_1.csv"


@pytest.fixture(scope="module")
def drive_dir(tmp_path_factory):
    """A 2 s drive at 10 frames/s as demo-out/drive (MCAP folder), with map.yaml and the
    drive's camera (mount height) beside it as camera.yaml."""
    drive = simulate_drive(2.0, 10.0, seed=2)
    folder = tmp_path_factory.mktemp("demo-out")
    record_drive(drive, folder / "drive", "mcap")
    drive.mark_map().save(folder / "map.yaml")
    return drive, folder


def _poses(records):
    return [None if r.pose is None else (r.pose.x, r.pose.y) for r in records]


def _json_lines(text):
    return [json.loads(line) for line in text.splitlines() if line.startswith("{")]


def test_demo_drive_writes_the_camera_file_beside_the_map(tmp_path, monkeypatch, capsys):
    from vislandmark.cli import demo

    monkeypatch.setattr(demo, "DRIVE_SECONDS", 0.4)
    assert main(["demo", "--drive", "-o", str(tmp_path)]) == EXIT_OK
    camera = Camera.load(tmp_path / "camera.yaml")
    expected = simulate_drive(0.4, demo.DRIVE_FPS).camera
    assert camera.mount_height == pytest.approx(expected.mount_height)
    assert (camera.fx, camera.width, camera.height) == (
        expected.fx,
        expected.width,
        expected.height,
    )
    assert "camera.yaml" in capsys.readouterr().out
    # a second run refuses the drive it would replace, unless --force
    assert main(["demo", "--drive", "-o", str(tmp_path)]) == EXIT_BAD_INPUT
    assert "--force" in capsys.readouterr().err
    assert main(["demo", "--drive", "-o", str(tmp_path), "--force"]) == EXIT_OK


def test_track_uses_the_camera_file_beside_the_recording_and_says_so(drive_dir, capsys):
    drive, folder = drive_dir
    bag = folder / "drive"
    with_camera = list(
        track(bag, drive.mark_map(), camera=drive.camera, odometry=read_odometry(bag))
    )
    without = list(track(bag, drive.mark_map(), odometry=read_odometry(bag)))
    assert _poses(with_camera) != _poses(without)  # the camera file matters on this drive
    drive.camera.save(folder / "camera.yaml")
    try:
        status = main(["track", str(bag), "--map", str(folder / "map.yaml"), "--json"])
    finally:
        (folder / "camera.yaml").unlink()
    captured = capsys.readouterr()
    assert status == EXIT_OK
    assert f"using the camera file {folder / 'camera.yaml'} beside {bag}" in captured.err
    lines = _json_lines(captured.out)
    assert [None if r["pose"] is None else r["frame"] for r in lines] == [
        None if r.pose is None else r.frame for r in with_camera
    ]


def _interrupt_after(monkeypatch, module, frames: int):
    """Make the ``track`` that ``module`` calls send this process SIGINT after ``frames``
    records, as Ctrl-C would."""
    real = module.track

    def interrupted(*args, **kwargs):
        for i, rec in enumerate(real(*args, **kwargs)):
            if i == frames:
                os.kill(os.getpid(), signal.SIGINT)
            yield rec

    monkeypatch.setattr(module, "track", interrupted)


@pytest.mark.parametrize("name", ["t.mcap", "t.bag", "t"])
def test_ctrl_c_during_track_out_writes_the_bag_up_to_the_last_frame(
    drive_dir, tmp_path, monkeypatch, capsys, name
):
    from vislandmark.cli import track as track_command

    drive, folder = drive_dir
    _interrupt_after(monkeypatch, track_command, 5)
    out = tmp_path / name
    argv = ["track", str(folder / "drive"), "--map", str(folder / "map.yaml"), "--json"]
    status = main([*argv, "--camera", str(_camera_file(drive, tmp_path)), "-o", str(out)])
    captured = capsys.readouterr()
    assert status == EXIT_INTERRUPTED
    assert "Traceback" not in captured.err
    lines = _json_lines(captured.out)
    assert 5 <= len(lines) < len(drive)
    summary = captured.err.strip().splitlines()
    assert summary[-1].endswith(f"stopped by Ctrl-C; wrote {out}"), summary
    from rosbags.highlevel import AnyReader

    with AnyReader([out]) as reader:
        poses = [c for c in reader.connections if c.topic == "/vislandmark/pose"]
        written = sum(1 for _ in reader.messages(poses))
    assert written == sum(r["pose"] is not None for r in lines)
    assert not list(tmp_path.glob(".*partial*"))


def _camera_file(drive, folder):
    path = folder / "cam.yaml"
    drive.camera.save(path)
    return path


def test_an_error_raised_while_ctrl_c_is_handled_is_an_interruption(monkeypatch, tmp_path, capsys):
    import vislandmark as vl

    image = tmp_path / "a.png"
    cv2.imwrite(str(image), np.full((48, 64), 128, np.uint8))

    def kernel_interrupted(self, frame):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise SystemError("CPUDispatcher(<function match_areas>) returned a result") from None

    monkeypatch.setattr(vl.Recognizer, "recognize", kernel_interrupted)
    assert main(["recognize", str(image)]) == EXIT_INTERRUPTED
    assert capsys.readouterr().err == "vislandmark: interrupted\n"


def test_ctrl_c_during_batch_on_a_bag_counts_the_frames_to_go(drive_dir, tmp_path):
    _, folder = drive_dir
    bag = folder / "drive"
    total = BagSource(bag).total

    def ctrl_c(done, _total):
        if done == 3:
            os.kill(os.getpid(), signal.SIGINT)

    summary = run_batch(bag, RecognizerSpec(), tmp_path / "o.jsonl", progress=ctrl_c)
    assert summary.interrupted and summary.processed == 3 and summary.images == total
    assert f"interrupted with {total - 3} images to go" in summary.format()
    lines = (tmp_path / "o.jsonl").read_text().splitlines()
    assert len(lines) == 3 and all(json.loads(line)["frame"] == i for i, line in enumerate(lines))


def _renamed_outlet(folder):
    """The built-in outlet target as the file my-outlet.yaml, named my-outlet."""
    import dataclasses

    path = folder / "my-outlet.yaml"
    save_target(dataclasses.replace(builtin_target("outlet"), name="my-outlet"), path)
    return path


def _outlet_by_file(mark_map):
    """The map with its outlet marks' target named by the file my-outlet.yaml."""
    return MarkMap(
        tuple(
            Mark(
                m.id,
                "my-outlet.yaml" if m.target == "outlet" else m.target,
                m.x,
                m.y,
                m.height,
                m.facing,
            )
            for m in mark_map.marks
        )
    )


def test_a_map_mark_whose_target_is_a_file_is_recognised_by_it(drive_dir, tmp_path, capsys):
    drive, folder = drive_dir
    _renamed_outlet(tmp_path)
    _outlet_by_file(drive.mark_map()).save(tmp_path / "map.yaml")
    camera = _camera_file(drive, tmp_path)
    argv = ["--json", "--camera", str(camera)]
    assert main(["track", str(folder / "drive"), "--map", str(tmp_path / "map.yaml"), *argv]) == 0
    by_file = _json_lines(capsys.readouterr().out)
    assert main(["track", str(folder / "drive"), "--map", str(folder / "map.yaml"), *argv]) == 0
    by_name = _json_lines(capsys.readouterr().out)
    used = [m["id"] for r in by_file for m in r["marks"]]
    assert "O1" in used
    assert [r["pose"] for r in by_file] == [r["pose"] for r in by_name]


def test_track_with_a_taught_target_keeps_the_built_ins_the_map_uses(drive_dir, tmp_path, capsys):
    drive, folder = drive_dir
    target = _renamed_outlet(tmp_path)
    marks = tuple(
        Mark(m.id, "my-outlet" if m.target == "outlet" else m.target, m.x, m.y, m.height, m.facing)
        for m in drive.mark_map().marks
    )
    MarkMap(marks).save(tmp_path / "map.yaml")
    argv = ["track", str(folder / "drive"), "--map", str(tmp_path / "map.yaml"), "--json"]
    status = main([*argv, "--camera", str(_camera_file(drive, tmp_path)), "--target", str(target)])
    captured = capsys.readouterr()
    assert status == EXIT_OK, captured.err
    used = {m["id"] for r in _json_lines(captured.out) for m in r["marks"]}
    assert "O1" in used and len(used) >= 3


def test_add_target_looks_for_a_target_besides_the_built_ins(tmp_path, capsys):
    from vislandmark import synth

    image = tmp_path / "frame.png"
    cv2.imwrite(str(image), synth.render_lab("lab").image)
    target = _renamed_outlet(tmp_path)
    assert main(["recognize", str(image), "--json", "--add-target", str(target)]) == EXIT_OK
    found = {d["target"] for d in json.loads(capsys.readouterr().out)["detections"]}
    assert {"my-outlet", "outlet", "wang-two-bar"} <= found
    assert main(["recognize", str(image), "--json", "--target", str(target)]) == EXIT_OK
    found = {d["target"] for d in json.loads(capsys.readouterr().out)["detections"]}
    assert found == {"my-outlet"}
    status = main(["recognize", str(image), "--add-target", "outlet"])
    err = capsys.readouterr().err
    assert status == EXIT_BAD_INPUT and "also given by the built-in target outlet" in err


@pytest.fixture(scope="module")
def image_folder(drive_dir, tmp_path_factory):
    """The drive's frames as a folder of PNG files, and its odometry as CSV."""
    drive, _ = drive_dir
    folder = tmp_path_factory.mktemp("frames")
    for i, image in enumerate(drive.images()):
        cv2.imwrite(str(folder / f"f{i:03d}.png"), image)
    odo = drive.odometry
    rows = ["stamp,x,y,heading"] + [
        f"{float(t)!r},{float(x)!r},{float(y)!r},{math.degrees(h)!r}"
        for t, x, y, h in zip(odo.stamp, odo.x, odo.y, odo.heading)
    ]
    (folder.parent / f"{folder.name}.csv").write_text("\n".join(rows) + "\n")
    return drive, folder, folder.parent / f"{folder.name}.csv"


def test_a_folder_of_images_without_stamps_is_said_and_fps_stamps_it(
    image_folder, tmp_path, capsys
):
    drive, folder, odometry = image_folder
    camera = _camera_file(drive, tmp_path)
    argv = ["track", str(folder), "--map", str(tmp_path / "m.yaml"), "--camera", str(camera)]
    drive.mark_map().save(tmp_path / "m.yaml")
    assert main([*argv, "--json"]) == EXIT_OK
    err = capsys.readouterr().err
    assert "image files carry no recording time" in err and "--fps" in err
    assert main([*argv, "--json", "--fps", "10"]) == EXIT_OK
    captured = capsys.readouterr()
    assert "warning" not in captured.err
    stamps = [r["stamp"] for r in _json_lines(captured.out)]
    np.testing.assert_allclose(stamps, np.arange(len(drive)) / 10.0)
    # odometry of the recording's clock (1.7e9 s) cannot go with frames stamped from 0
    assert main([*argv, "--json", "--fps", "10", "--odom-csv", str(odometry)]) == EXIT_OK
    assert "they cannot be the recording's" in capsys.readouterr().err
    assert main(["track", str(folder / ".." / "nothing.mcap"), "--map", "m", "--fps", "5"]) == 2
    capsys.readouterr()


def test_frames_named_by_their_stamps_track_with_the_odometry(image_folder, tmp_path, capsys):
    drive, folder, odometry = image_folder
    named = tmp_path / "named"
    named.mkdir()
    for i, stamp in enumerate(drive.stamps):
        (named / f"{stamp:.6f}.png").write_bytes((folder / f"f{i:03d}.png").read_bytes())
    drive.mark_map().save(tmp_path / "m.yaml")
    camera = _camera_file(drive, tmp_path)
    argv = ["--map", str(tmp_path / "m.yaml"), "--camera", str(camera), "--json"]
    assert main(["track", str(named), *argv, "--odom-csv", str(odometry)]) == EXIT_OK
    captured = capsys.readouterr()
    assert "warning" not in captured.err
    lines = _json_lines(captured.out)
    np.testing.assert_allclose([r["stamp"] for r in lines], drive.stamps, atol=1e-6)
    bag = list(
        track(
            drive_bag_path(drive, tmp_path),
            drive.mark_map(),
            camera=drive.camera,
            odometry=read_odometry(odometry),
        )
    )
    assert sum(r["pose"] is not None for r in lines) == sum(r.pose is not None for r in bag)


def drive_bag_path(drive, folder):
    path = folder / "same.bag"
    record_drive(drive, path, "rosbag1")
    return path


@pytest.mark.parametrize("command", ["recognize", "locate", "track", "teach", "calibrate"])
def test_every_out_refuses_an_existing_file_unless_forced(command, drive_dir, tmp_path, capsys):
    drive, folder = drive_dir
    from vislandmark import synth

    image = tmp_path / "frame.png"
    cv2.imwrite(str(image), synth.render_lab("lab").image)
    out = tmp_path / ("out.mcap" if command == "track" else "out.txt")
    out.write_text("keep me")
    argv = {
        "recognize": ["recognize", str(image)],
        "locate": ["locate", str(image), "--map", str(folder / "map.yaml")],
        "track": ["track", str(folder / "drive"), "--map", str(folder / "map.yaml")],
        "teach": ["teach", str(image), "--box", "298,402,344,442", "--name", "mine"],
        "calibrate": ["calibrate", "response", "--table", str(TABLE_4_1)],
    }[command]
    assert main([*argv, "-o", str(out)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert (
        err == f"vislandmark: error: -o/--out {out}: already exists; give --force to replace it\n"
    )
    assert out.read_text() == "keep me"
    status = main([*argv, "-o", str(out), "--force"])
    capsys.readouterr()
    assert status in (EXIT_OK, 1) and out.read_text(errors="replace") != "keep me"


def test_record_drive_to_name_mcap_makes_one_mcap_file(tmp_path):
    drive = simulate_drive(0.2, 10.0)
    record_drive(drive, tmp_path / "aisle.mcap", "mcap")
    assert (tmp_path / "aisle.mcap").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["aisle.mcap"]
    assert len(list(BagSource(tmp_path / "aisle.mcap"))) == len(drive)


def test_a_bag_left_by_an_exception_is_not_there(tmp_path):
    from vislandmark.sources.bags import BagWriter

    for name in ("a.mcap", "b.bag", "c"):
        with pytest.raises(KeyboardInterrupt), BagWriter(tmp_path / name) as bag:
            msg = bag.type("std_msgs/msg/String")(data="x")
            bag.write("/x", 1.0, msg)
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


def test_the_target_file_of_a_map_mark_must_be_readable(drive_dir, tmp_path, capsys):
    drive, folder = drive_dir
    marks = (Mark("A", "missing.yaml", 0.0, 1.0), *drive.mark_map().marks)
    MarkMap(marks).save(tmp_path / "map.yaml")
    status = main(["track", str(folder / "drive"), "--map", str(tmp_path / "map.yaml")])
    err = capsys.readouterr().err
    assert status == EXIT_BAD_INPUT and err.count("\n") == 1
    assert f"--map {tmp_path / 'map.yaml'}:" in err and "missing.yaml" in err


def test_ctrl_c_inside_a_frame_lets_the_frame_finish(drive_dir, tmp_path, monkeypatch, capsys):
    import vislandmark as vl

    drive, folder = drive_dir
    real = vl.Recognizer.recognize
    calls = []

    def recognize(self, frame):
        calls.append(1)
        if len(calls) == 4:
            os.kill(os.getpid(), signal.SIGINT)  # as Ctrl-C inside a kernel: mid-frame
        return real(self, frame)

    monkeypatch.setattr(vl.Recognizer, "recognize", recognize)
    out = tmp_path / "t.mcap"
    argv = ["track", str(folder / "drive"), "--map", str(folder / "map.yaml"), "--json"]
    status = main([*argv, "--camera", str(_camera_file(drive, tmp_path)), "-o", str(out)])
    captured = capsys.readouterr()
    assert status == EXIT_INTERRUPTED and "Traceback" not in captured.err
    assert [r["frame"] for r in _json_lines(captured.out)] == [0, 1, 2, 3]
    assert out.is_file() and captured.err.strip().endswith(f"stopped by Ctrl-C; wrote {out}")


def test_ctrl_c_to_the_command_in_its_own_process(drive_dir, tmp_path):
    """A real SIGINT to ``vislandmark track --realtime -o t.mcap`` as it runs: exit 130, no
    traceback, and the bag holds a pose for every frame printed with one."""
    import subprocess
    import sys
    import time

    import vislandmark

    drive, folder = drive_dir
    out = tmp_path / "t.mcap"
    argv = ["track", str(folder / "drive"), "--map", str(folder / "map.yaml"), "--json"]
    argv += ["--camera", str(_camera_file(drive, tmp_path)), "--realtime", "-o", str(out)]
    environment = {
        **os.environ,
        "PYTHONPATH": str(Path(vislandmark.__file__).parents[1]),
        "VISLANDMARK_ENGINE": "numpy",
    }
    process = subprocess.Popen(
        [sys.executable, "-m", "vislandmark.cli", *argv],
        env=environment,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    printed = [process.stdout.readline() for _ in range(3)]
    assert all(line.startswith("{") for line in printed), printed
    time.sleep(0.05)
    process.send_signal(signal.SIGINT)
    rest, err = process.communicate(timeout=60)
    lines = _json_lines("".join(printed) + rest)
    assert process.returncode == EXIT_INTERRUPTED, err
    assert "Traceback" not in err and err.strip().endswith(f"stopped by Ctrl-C; wrote {out}")
    assert len(lines) < len(drive)
    from rosbags.highlevel import AnyReader

    with AnyReader([out]) as reader:
        poses = [c for c in reader.connections if c.topic == "/vislandmark/pose"]
        assert sum(1 for _ in reader.messages(poses)) == sum(r["pose"] is not None for r in lines)


def test_only_names_that_are_seconds_with_a_decimal_point_are_stamps():
    from vislandmark.sources.files import stamps_from_names

    assert stamps_from_names(["run/1700000000.125.png", "run/1700000000.2.png"]) == (
        1700000000.125,
        1700000000.2,
    )
    assert stamps_from_names(["0001.png", "0002.png"]) is None  # frame numbers
    assert stamps_from_names(["f1.5.png", "2.5.png"]) is None
    assert stamps_from_names(["2.5.png", "1.5.png"]) is None  # not increasing
    assert stamps_from_names([]) is None


def test_locate_recognises_a_map_mark_by_its_target_file(tmp_path, capsys):
    from vislandmark import synth

    image = tmp_path / "frame.png"
    cv2.imwrite(str(image), synth.render_lab("lab").image)
    scene, _, _ = synth.lab_scene("lab")
    original = scene.mark_map()
    assert any(m.target == "outlet" for m in original.marks)
    original.save(tmp_path / "by-name.yaml")
    (tmp_path / "maps").mkdir()
    _renamed_outlet(tmp_path / "maps")
    _outlet_by_file(original).save(tmp_path / "maps" / "by-file.yaml")
    results = []
    for path in (tmp_path / "by-name.yaml", tmp_path / "maps" / "by-file.yaml"):
        assert main(["locate", str(image), "--map", str(path), "--json"]) == EXIT_OK
        results.append(json.loads(capsys.readouterr().out))
    by_name, by_file = results
    assert by_file["pose"] == by_name["pose"] and by_file["pose"] is not None
    outlet = [d["mark"] for d in by_file["detections"] if d["target"] == "my-outlet.yaml"]
    assert outlet and outlet == [
        d["mark"] for d in by_name["detections"] if d["target"] == "outlet"
    ]
