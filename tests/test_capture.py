import io
import json
import shlex
import shutil
import subprocess
import sys
import threading
import time

import cv2
import numpy as np
import pytest

import vislandmark as vl
import vislandmark.cli
from vislandmark import synth
from vislandmark.apps import watch
from vislandmark.sources import (
    CapturedFrame,
    DeviceSource,
    Dropped,
    ImageFileError,
    ImageSource,
    ProgressBar,
    SourceError,
    VideoSource,
    device_frame,
    fit_frame,
    list_images,
    natural_key,
    open_source,
    read_image,
)

SCENES = ("lab", "fig6.2", "outlet-3.5m", "switch-3.9m", "machine-1.5m", "clutter")


@pytest.fixture(scope="module")
def frames():
    return [synth.render_lab(name, seed=i).image for i, name in enumerate(SCENES)]


@pytest.fixture(scope="module")
def recognizer():
    return vl.Recognizer(vl.builtin_targets())


def write_video(path, images, fps=10.0):
    writer = cv2.VideoWriter(
        str(path), cv2.CAP_FFMPEG, cv2.VideoWriter_fourcc(*"FFV1"), fps, (512, 480), False
    )
    assert writer.isOpened(), "this OpenCV build writes no FFV1"
    for image in images:
        writer.write(image)
    writer.release()
    return path


@pytest.fixture(scope="module")
def video(tmp_path_factory, frames):
    return write_video(tmp_path_factory.mktemp("video") / "run.avi", frames)


@pytest.fixture(scope="module")
def folder(tmp_path_factory, frames):
    root = tmp_path_factory.mktemp("folder")
    for i, image in enumerate(frames):
        cv2.imwrite(str(root / f"f{i * 5}.png"), image)  # f0, f5, f10...: natural order
    (root / "notes.txt").write_text("not an image")
    return root


def detections_json(result):
    return [d.to_json() for d in result.detections]


# ------------------------------------------------------------------------------------------
# Files and folders


def test_video_every_frame_read_and_recognised_as_directly(video, frames, recognizer):
    results = []
    with open_source(video) as source:
        assert isinstance(source, VideoSource)
        assert (source.total, source.fps) == (len(frames), 10.0)
        summary = watch(source, recognizer, on_result=lambda f, r, ms: results.append((f, r)))
    assert (summary.frames, summary.processed, summary.dropped) == (6, 6, ())
    assert [f.index for f, _ in results] == list(range(6))
    assert [f.timestamp for f, _ in results] == pytest.approx([i / 10 for i in range(6)])
    for (frame, result), image in zip(results, frames):
        assert np.array_equal(frame.image, image)  # FFV1 is lossless
        assert detections_json(result) == detections_json(recognizer.recognize(image))
    expected = {}
    for image in frames:
        for d in recognizer.recognize(image).detections:
            expected[d.target] = expected.get(d.target, 0) + 1
    assert summary.detections == expected and sum(expected.values()) > 6
    assert summary.stats == vl.sources.SourceStats(read=6, yielded=6)


def test_folder_in_natural_order_skips_other_files(folder, frames, recognizer):
    source = open_source(folder)
    assert isinstance(source, ImageSource) and source.total == len(frames)
    got = list(source)
    assert [f.name.rsplit("/", 1)[1] for f in got] == [f"f{i * 5}.png" for i in range(6)]
    assert all(np.array_equal(f.image, image) for f, image in zip(got, frames))
    assert source.stats.read == source.stats.yielded == 6
    pattern = list(open_source(str(folder / "f1*.png")))
    assert [f.name.rsplit("/", 1)[1] for f in pattern] == ["f10.png", "f15.png"]
    assert list_images(folder) == [f.name for f in got]


def test_corrupt_image_in_folder_is_reported_with_its_index(tmp_path, folder, frames):
    shutil.copytree(folder, tmp_path / "run")
    (tmp_path / "run" / "f10.png").write_bytes(b"\x89PNG\r\n\x1a\n broken")
    (tmp_path / "run" / "f20.png").write_bytes(b"")
    seen = []
    source = open_source(tmp_path / "run", on_drop=seen.append)
    got = list(source)
    assert [f.index for f in got] == [0, 1, 3, 5]
    assert [d.index for d in source.dropped] == [2, 4] and seen == source.dropped
    assert "f10.png: a truncated PNG" in source.dropped[0].reason
    assert source.stats == vl.sources.SourceStats(read=6, yielded=4, corrupt=2)


def test_truncated_video_gives_the_readable_frames_then_a_report(
    tmp_path, video, frames, recognizer
):
    data = video.read_bytes()
    cut = tmp_path / "cut.avi"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    summary = watch(cut, recognizer)
    assert summary.frames >= 2 and summary.frames < 6
    (gap,) = summary.dropped
    assert (gap.index, gap.count) == (summary.frames, 6 - summary.frames)
    assert "could not be decoded" in gap.reason and "declares" in gap.reason
    assert summary.stats.read == 6 and summary.corrupt == 6 - summary.frames
    assert "dropped frame" in summary.format()


def test_end_of_file_ends_cleanly_and_releases(video):
    opened = []

    def factory(target, api):
        opened.append(cv2.VideoCapture(target, api))
        return opened[-1]

    source = open_source(video, capture_factory=factory)
    assert len(list(source)) == 6 and not opened[0].isOpened()
    with pytest.raises(SourceError, match="closed"):
        next(iter(source))


def test_missing_paths_and_non_videos_are_named(tmp_path):
    with pytest.raises(SourceError, match=r"nothere\.avi: no such file"):
        open_source(tmp_path / "nothere.avi")
    (tmp_path / "empty").mkdir()
    with pytest.raises(SourceError, match="empty: folder holds no images"):
        open_source(tmp_path / "empty")
    with pytest.raises(SourceError, match=r"\*\.png: the pattern matches no files"):
        open_source(str(tmp_path / "*.png"))
    (tmp_path / "junk.avi").write_bytes(b"RIFF nonsense")
    with pytest.raises(SourceError, match=r"junk\.avi: not a readable video"):
        open_source(tmp_path / "junk.avi")
    with pytest.raises(ValueError, match="`bits` must be 8 or 10"):
        open_source(tmp_path, bits=12)
    with pytest.raises(ValueError, match="`size`"):
        open_source(0, size=(512,))


def test_read_image_depths(tmp_path):
    ten = (np.arange(480 * 512) % 1024).astype(np.uint16).reshape(480, 512)
    cv2.imwrite(str(tmp_path / "ten.png"), ten)
    assert np.array_equal(read_image(tmp_path / "ten.png", bits=10), ten)
    assert np.array_equal(read_image(tmp_path / "ten.png"), ten)
    with pytest.raises(ImageFileError, match=r"ten\.png: uint16 image where 8-bit") as info:
        read_image(tmp_path / "ten.png", bits=8)
    assert info.value.path == str(tmp_path / "ten.png") and "bits=10" in info.value.reason
    cv2.imwrite(str(tmp_path / "over.png"), np.full((4, 4), 1100, np.uint16))
    with pytest.raises(ImageFileError, match=r"over\.png: reading 1100 is above 1023"):
        read_image(tmp_path / "over.png", bits=10)
    colour = np.zeros((10, 12, 3), np.uint8)
    cv2.imwrite(str(tmp_path / "c.png"), colour)
    assert read_image(tmp_path / "c.png").shape == (10, 12)
    with pytest.raises(ImageFileError, match=r"c\.png: uint8 image where 10-bit"):
        read_image(tmp_path / "c.png", bits=10)
    with pytest.raises(ValueError, match="`bits` must be 8, 10 or None"):
        read_image(tmp_path / "c.png", bits=12)


def test_natural_key():
    names = ["f10.png", "F2.png", "f1.png", "g.png"]
    assert sorted(names, key=natural_key) == ["f1.png", "F2.png", "f10.png", "g.png"]


# ------------------------------------------------------------------------------------------
# Cameras through a stand-in for cv2.VideoCapture

FOURCC = {name: cv2.VideoWriter_fourcc(*name) for name in ("GREY", "YUYV", "Y16 ", "MJPG")}


class FakeCamera:
    """Plays a V4L2 camera: offers modes, answers set/get as a driver, fails reads on cue."""

    def __init__(self, modes, *, fail=(), opened=True, scene=None, log=None):
        self.modes = modes  # {fourcc: [(w, h), ...]}
        self.fourcc = next(iter(modes))
        self.width, self.height = modes[self.fourcc][0]
        self.convert_rgb = 1
        self.fail = set(fail)  # read calls (0-based, over this object) that fail
        self.calls = 0
        self.opened = opened
        self.released = False
        self.scene = scene
        self.sets = []
        if log is not None:
            log.append(self)

    def isOpened(self):
        return self.opened

    def set(self, prop, value):
        self.sets.append((prop, value))
        if prop == cv2.CAP_PROP_FOURCC:
            name = next((k for k, v in FOURCC.items() if v == int(value)), None)
            if name in self.modes:
                self.fourcc = name
                self.width, self.height = self.modes[name][0]
        elif prop in (cv2.CAP_PROP_FRAME_WIDTH, cv2.CAP_PROP_FRAME_HEIGHT):
            want = dict(self.sets)
            w = want.get(cv2.CAP_PROP_FRAME_WIDTH, self.width)
            h = want.get(cv2.CAP_PROP_FRAME_HEIGHT, self.height)
            self.width, self.height = min(
                self.modes[self.fourcc], key=lambda m: abs(m[0] - w) + abs(m[1] - h)
            )
        elif prop == cv2.CAP_PROP_CONVERT_RGB:
            self.convert_rgb = int(value)
        return True

    def get(self, prop):
        return {
            cv2.CAP_PROP_FOURCC: float(FOURCC[self.fourcc]),
            cv2.CAP_PROP_FRAME_WIDTH: float(self.width),
            cv2.CAP_PROP_FRAME_HEIGHT: float(self.height),
            cv2.CAP_PROP_FPS: 30.0,
        }.get(prop, 0.0)

    def read(self):
        call = self.calls
        self.calls += 1
        if call in self.fail or not self.opened:
            return False, None
        gray = self.picture()
        if self.fourcc == "GREY":
            return True, gray
        if self.fourcc == "Y16 ":
            return True, gray.astype(np.uint16) << 8
        if self.fourcc == "YUYV":
            yuyv = np.full((self.height, self.width, 2), 128, np.uint8)
            yuyv[..., 0] = gray
            return True, yuyv if not self.convert_rgb else cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR)
        return True, cv2.imencode(".jpg", gray)[1].reshape(1, -1)

    def picture(self):
        v, u = np.mgrid[0 : self.height, 0 : self.width]
        return ((u + v) % 256).astype(np.uint8)

    def release(self):
        self.released = True
        self.opened = False


def factory_of(*cameras, log=None):
    """A factory handing out the given cameras in turn, recording (target, api)."""
    queue = list(cameras)
    calls = [] if log is None else log

    def factory(target, api):
        calls.append((target, api))
        return queue.pop(0) if len(queue) > 1 else queue[0]

    return factory


def test_camera_asks_for_gray_at_512x480_and_reports_the_mode():
    camera = FakeCamera({"YUYV": [(640, 480), (320, 240)], "GREY": [(640, 480), (1280, 720)]})
    calls = []
    source = open_source("0", capture_factory=factory_of(camera, log=calls))
    assert isinstance(source, DeviceSource) and calls == [(0, cv2.CAP_V4L2)]
    assert source.mode == (640, 480, "GREY") and source.fps == 30.0
    assert (cv2.CAP_PROP_FRAME_WIDTH, 512) in camera.sets
    assert (cv2.CAP_PROP_FRAME_HEIGHT, 480) in camera.sets
    assert camera.convert_rgb == 0 and source.total is None
    frame = next(iter(source))
    assert frame.image.shape == (480, 512) and frame.image.dtype == np.uint8
    full = FakeCamera({"GREY": [(640, 480)]}).picture()
    assert np.array_equal(frame.image, full[:, 64:576])  # centre crop, no scaling
    source.close()
    assert camera.released


def test_camera_falls_back_to_yuyv_and_takes_its_y_plane():
    camera = FakeCamera({"YUYV": [(1280, 720), (640, 480)]})
    with open_source("/dev/video3", capture_factory=factory_of(camera)) as source:
        assert source.mode == (640, 480, "YUYV") and source.name == "/dev/video3"
        image = next(iter(source)).image
    assert np.array_equal(image, FakeCamera({"GREY": [(640, 480)]}).picture()[:, 64:576])


def test_camera_ten_bits_from_y16():
    camera = FakeCamera({"YUYV": [(512, 480)], "Y16 ": [(512, 480)]})
    with open_source(1, bits=10, capture_factory=factory_of(camera)) as source:
        assert source.mode[2] == "Y16"
        image = next(iter(source)).image
    assert image.dtype == np.uint16 and int(image.max()) == 255 << 2
    no_ten = FakeCamera({"YUYV": [(640, 480)]})
    with pytest.raises(SourceError, match=r"/dev/video1: 10-bit frames need a Y10 or Y16"):
        open_source(1, bits=10, capture_factory=factory_of(no_ten))
    assert no_ten.released


def test_failed_reads_are_retried_with_backoff_and_counted():
    camera = FakeCamera({"GREY": [(512, 480)]}, fail={2, 3, 4})
    waits = []
    source = open_source(
        0, retries=3, backoff=0.01, capture_factory=factory_of(camera), sleep=waits.append
    )
    got = [f.index for _, f in zip(range(4), source)]
    assert got == [0, 1, 2, 3]
    assert waits == pytest.approx([0.01, 0.02, 0.04])
    assert source.stats.retries == 3 and source.stats.reconnects == 0


def test_lost_camera_reconnects():
    first = FakeCamera({"GREY": [(512, 480)]}, fail={3, 4, 5})
    second = FakeCamera({"GREY": [(512, 480)]})
    source = open_source(0, retries=2, backoff=0, capture_factory=factory_of(first, second))
    got = [f.index for _, f in zip(range(5), source)]
    assert got == [0, 1, 2, 3, 4]
    assert first.released and second.calls == 2
    assert source.stats.reconnects == 1 and source.stats.retries == 2


def test_lost_camera_without_reconnect_raises_naming_it():
    camera = FakeCamera({"GREY": [(512, 480)]}, fail={2, 3, 4, 5})
    source = open_source(
        0, retries=1, backoff=0, reconnect=False, capture_factory=factory_of(camera)
    )
    with pytest.raises(SourceError, match=r"/dev/video0: read failed 2 times in a row"):
        list(source)
    assert camera.released


def test_camera_gone_for_good_ends_watch_with_the_summary(recognizer):
    first = FakeCamera({"GREY": [(512, 480)]}, fail=set(range(2, 100)))
    dead = FakeCamera({"GREY": [(512, 480)]}, opened=False)
    source = open_source(0, retries=1, backoff=0, capture_factory=factory_of(first, dead))
    summary = watch(source, recognizer)
    assert summary.frames == 2 and summary.stats.reconnects == 1
    assert summary.error.startswith("/dev/video0: lost, and 2 attempts to open it again failed")
    assert "(no such device" in summary.error


def test_missing_and_busy_devices_name_the_device_and_the_cause():
    with pytest.raises(SourceError, match=r"^/dev/video97: no such device"):
        open_source("/dev/video97")
    with pytest.raises(SourceError, match=r"^/dev/video42: no such device") as info:
        open_source(
            42, capture_factory=factory_of(FakeCamera({"GREY": [(512, 480)]}, opened=False))
        )
    assert isinstance(info.value, OSError) and info.value.source == "/dev/video42"
    busy = FakeCamera({"GREY": [(512, 480)]}, fail=set(range(10)))
    with pytest.raises(SourceError, match=r"/dev/video0: opened but gave no frame .*busy"):
        open_source(0, retries=2, backoff=0, capture_factory=factory_of(busy))
    assert busy.released


def test_damaged_camera_frame_is_dropped_with_its_index():
    class Broken(FakeCamera):
        def read(self):
            ok, image = super().read()
            return (True, np.zeros((1, 7), np.uint8)) if self.calls == 3 else (ok, image)

    source = open_source(0, capture_factory=factory_of(Broken({"YUYV": [(512, 480)]})))
    got = [f.index for _, f in zip(range(4), source)]
    assert got == [0, 1, 3, 4]
    assert source.dropped[0].index == 2 and "7 bytes" in source.dropped[0].reason


def test_device_frame_layouts():
    gray = (np.arange(480 * 640) % 251).astype(np.uint8).reshape(480, 640)
    yuyv = np.stack([gray, np.full_like(gray, 128)], axis=2)
    want = gray[:, 64:576]
    assert np.array_equal(device_frame(yuyv, "YUYV", 8, (512, 480)), want)
    assert np.array_equal(device_frame(yuyv.reshape(480, 1280), "YUYV", 8, (512, 480)), want)
    row = yuyv.reshape(1, -1)
    assert np.array_equal(device_frame(row, "YUYV", 8, (512, 480), (640, 480)), want)
    y10 = gray.astype(np.uint16) << 2
    assert np.array_equal(device_frame(y10, "Y10", 10, (512, 480)), want.astype(np.uint16) << 2)
    assert np.array_equal(device_frame(y10, "Y10", 8, (512, 480)), want)
    with pytest.raises(ValueError, match="8-bit GREY frame where 10-bit"):
        device_frame(gray, "GREY", 10, (512, 480))


def test_fit_frame_crops_to_the_aspect_then_resizes():
    wide = np.zeros((720, 1280), np.uint8)
    wide[:, 256:1024] = 200  # the centred 768 x 720 window
    out = fit_frame(wide, (512, 480))
    assert out.shape == (480, 512) and int(out.min()) == 200
    tall = np.zeros((1000, 512), np.uint8)
    tall[260:740] = 9
    assert int(fit_frame(tall, (512, 480)).min()) == 9


# ------------------------------------------------------------------------------------------
# Watching


def test_watch_every_and_max_frames(video, recognizer):
    summary = watch(video, recognizer, every=2, max_frames=5)
    assert (summary.frames, summary.processed) == (5, 3)


def test_ctrl_c_ends_watch_cleanly_with_the_summary(folder, recognizer):
    def stop(frame, result, ms):
        if frame.index == 2:
            raise KeyboardInterrupt

    summary = watch(folder, recognizer, on_result=stop)
    assert summary.interrupted and summary.frames == 3 and "interrupted" in summary.format()


def test_progress_bar_only_when_asked_or_on_a_terminal(folder, recognizer):
    stream = io.StringIO()
    watch(folder, recognizer, progress=True, stream=stream)
    text = stream.getvalue()
    assert text.startswith("\r") and "6/6 100%" in text and text.endswith("\n")
    quiet = io.StringIO()
    watch(folder, recognizer, stream=quiet)  # a StringIO is no terminal
    assert quiet.getvalue() == ""
    assert not ProgressBar(None, enabled=True).enabled


def test_watch_argument_errors(video, recognizer):
    with pytest.raises(ValueError, match="`every` must be an integer >= 1"):
        watch(video, recognizer, every=0)
    with pytest.raises(TypeError, match="`recognizer` must be a Recognizer"):
        watch(video, object())


def test_frame_and_report_types_are_frozen():
    frame = CapturedFrame(0, 0.0, np.zeros((2, 2), np.uint8))
    with pytest.raises(AttributeError):
        frame.index = 1
    with pytest.raises(AttributeError):
        Dropped(0, "x").count = 2


# ------------------------------------------------------------------------------------------
# The watch command


def test_watch_command_prints_json_lines_and_the_summary(video, capsys):
    import json

    assert vl.cli.main(["watch", str(video), "--json"]) == 0
    out, err = capsys.readouterr()
    lines = [json.loads(line) for line in out.splitlines()]
    assert [obj["frame"] for obj in lines] == list(range(6))
    assert set(lines[0]) == {
        "frame",
        "stamp",
        "image",
        "width",
        "height",
        "detections",
        "elapsed_ms",
    }
    assert "6 frames, 6 recognised" in err


def test_watch_command_missing_device_exits_2_with_one_line(capsys):
    status = vl.cli.main(["watch", "/dev/video97"])
    out, err = capsys.readouterr()
    assert status == 2 and out == ""
    assert err == err.splitlines()[0] + "\n" and "/dev/video97: no such device" in err
    assert vl.cli.main(["watch", "0", "--every", "0"]) == 2
    assert "--every must be 1 or more" in capsys.readouterr().err


def test_watch_command_truncated_video_exits_2_after_the_summary(tmp_path, video, capsys):
    data = video.read_bytes()
    (tmp_path / "cut.avi").write_bytes(data[: len(data) // 2])
    assert vl.cli.main(["watch", str(tmp_path / "cut.avi")]) == 2
    out, err = capsys.readouterr()
    assert "dropped frame" in out and "could not be read" in err.splitlines()[-1]


def test_sources_exports_every_name_of_its_all_and_the_apps_the_watch_loop():
    assert {"read_image", "ImageFileError", "ProgressBar", "open_source"} <= set(vl.sources.__all__)
    for name in vl.sources.__all__:
        assert getattr(vl.sources, name) is not None, name
    assert "watch" not in vl.sources.__all__ and "watch" in vl.apps.__all__


class _WatchedCapture:
    """A real video capture that records whether it was released while another thread was
    inside ``read`` (what aborts FFmpeg's threaded decoder)."""

    def __init__(self, target, api):
        self._cap = cv2.VideoCapture(target, api)
        self._reading = threading.Lock()
        self.released_while_reading = False

    def read(self):
        with self._reading:
            time.sleep(0.002)  # a slow decoder: the consumer is ahead of it
            return self._cap.read()

    def release(self):
        if self._reading.locked():
            self.released_while_reading = True
        with self._reading:
            self._cap.release()

    def __getattr__(self, name):
        return getattr(self._cap, name)


@pytest.mark.parametrize("prefetch", [1, 4])
def test_a_reader_that_goes_away_stops_the_reading_thread_before_the_video_is_released(
    video, recognizer, prefetch
):
    captures = []

    def factory(target, api):
        captures.append(_WatchedCapture(target, api))
        return captures[-1]

    seen = []

    def on_result(frame, result, elapsed_ms):
        seen.append(frame.index)
        if len(seen) == 2:
            raise BrokenPipeError(32, "Broken pipe")

    for _ in range(5):
        seen.clear()
        with pytest.raises(BrokenPipeError):
            watch(
                open_source(video, capture_factory=factory),
                recognizer,
                prefetch=prefetch,
                on_result=on_result,
            )
        assert seen == [0, 1]
    assert captures and not any(c.released_while_reading for c in captures)
    assert not any(c.isOpened() for c in captures)


def test_watch_piped_into_head_exits_quietly_with_every_line_before_it(tmp_path, video):
    """``vislandmark watch VIDEO --json --every 2 | head -2``: the lines of frames 0 and 2,
    exit 0, no error on stderr, each time (a closed pipe once aborted or hung the process)."""
    script = (
        f"{shlex.quote(sys.executable)} -m vislandmark.cli watch {shlex.quote(str(video))} "
        "--json --every 2 --no-progress | head -2"
    )
    for _ in range(2):
        run = subprocess.run(
            ["bash", "-o", "pipefail", "-c", script], capture_output=True, text=True, timeout=120
        )
        assert run.returncode == 0, run.stderr
        for word in ("Traceback", "Assertion", "Broken", "error"):
            assert word not in run.stderr, run.stderr
        lines = [json.loads(line) for line in run.stdout.splitlines()]
        assert [line["frame"] for line in lines] == [0, 2]
