"""The live view: a Foxglove WebSocket client on 127.0.0.1 sees the channels, their schemas and
a message on each, and the server close; the Foxglove MCAP; the command line's --live,
--live-record and --realtime; the one line without the extra."""

import asyncio
import json
import math
import os
import signal
import socket
import struct
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

pytest.importorskip("foxglove")
pytest.importorskip("rosbags")
websockets = pytest.importorskip("websockets")

from vislandmark.apps import watch  # noqa: E402
from vislandmark.apps.live import PROTOCOL, LiveView  # noqa: E402
from vislandmark.apps.pacing import Pacer, paced  # noqa: E402
from vislandmark.apps.recording import record_drive  # noqa: E402
from vislandmark.apps.track import map_recognizer, track  # noqa: E402
from vislandmark.cli import main  # noqa: E402
from vislandmark.sources.bags import read_odometry  # noqa: E402
from vislandmark.synth.drive import simulate_drive  # noqa: E402

TRACK_SCHEMAS = {
    "/camera/image": "foxglove.CompressedImage",
    "/camera/annotations": "foxglove.ImageAnnotations",
    "/vislandmark/state": "foxglove.Log",
    "/vislandmark/pose": "foxglove.PoseInFrame",
    "/vislandmark/odometry": "foxglove.Odometry",
    "/vislandmark/hypotheses": "foxglove.PosesInFrame",
    "/vislandmark/uncertainty": "foxglove.SceneUpdate",
    "/vislandmark/marks": "foxglove.SceneUpdate",
    "/vislandmark/path": "foxglove.SceneUpdate",
    "/tf": "foxglove.FrameTransform",
}
WATCH_SCHEMAS = {k: TRACK_SCHEMAS[k] for k in ("/camera/image", "/camera/annotations")}
WATCH_SCHEMAS["/vislandmark/state"] = "foxglove.Log"
JPEG = b"\xff\xd8\xff"


@pytest.fixture(scope="module")
def drive(tmp_path_factory):
    """A 3 s drive at 15 frames/s (45 frames) as a ROS 1 bag, and its map file."""
    root = tmp_path_factory.mktemp("live")
    d = simulate_drive(3.0, 15.0, seed=3)
    record_drive(d, root / "raw.bag", "rosbag1")
    d.mark_map().save(root / "map.yaml")
    return d, root


def _track(d, root, view):
    path = root / "raw.bag"
    return list(
        track(
            path,
            d.mark_map(),
            camera=d.camera,
            odometry=read_odometry(path),
            on_record=view.on_record,
        )
    )


def _client(port: int, subscribed: threading.Event, out: dict) -> None:
    """A Foxglove client: the advertised channels, every one subscribed, every message kept
    as (topic, log time ns, payload) until the server closes."""

    async def run():
        url = f"ws://127.0.0.1:{port}"
        async with websockets.connect(url, subprotocols=[PROTOCOL], open_timeout=5) as ws:
            out["subprotocol"] = ws.subprotocol
            channels = {}
            while len(channels) < len(TRACK_SCHEMAS):
                msg = json.loads(await asyncio.wait_for(ws.recv(), 5))
                if msg["op"] == "advertise":
                    channels.update({c["id"]: c for c in msg["channels"]})
            out["channels"] = list(channels.values())
            subs = [{"id": i, "channelId": c} for i, c in enumerate(channels)]
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            topic_of = {i: channels[c]["topic"] for i, c in enumerate(channels)}
            subscribed.set()
            try:
                while True:
                    data = await asyncio.wait_for(ws.recv(), 10)
                    if isinstance(data, bytes) and data[0] == 1:
                        sub, log_time = struct.unpack_from("<IQ", data, 1)
                        out["messages"].append((topic_of[sub], log_time, data[13:]))
            except websockets.ConnectionClosed:
                out["closed"] = True

    try:
        asyncio.run(run())
    except Exception as exc:  # handed to the test, which fails on it
        out["error"] = exc


def _wait(condition, timeout=5.0):
    end = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < end, "timed out"
        time.sleep(0.01)


def test_a_client_sees_every_channel_a_message_on_each_and_the_server_close(drive):
    d, root = drive
    view = LiveView(d.mark_map(), serve=("127.0.0.1", 0))
    assert view.url == f"ws://127.0.0.1:{view.port}"
    out = {"messages": [], "closed": False}
    subscribed = threading.Event()
    client = threading.Thread(target=_client, args=(view.port, subscribed, out), daemon=True)
    client.start()
    try:
        assert subscribed.wait(5), out.get("error")
        _wait(lambda: view.subscribed == set(TRACK_SCHEMAS))
        records = _track(d, root, view)
    finally:
        view.close()
    client.join(5)
    assert not client.is_alive() and "error" not in out
    assert out["subprotocol"] == PROTOCOL and out["closed"]
    advertised = {c["topic"]: c["schemaName"] for c in out["channels"]}
    assert advertised == TRACK_SCHEMAS
    assert {c["encoding"] for c in out["channels"]} == {"protobuf"}
    by_topic = {t: [(ns, p) for topic, ns, p in out["messages"] if topic == t] for t in advertised}
    assert all(by_topic.values()), [t for t, m in by_topic.items() if not m]
    # a message of each frame's state, stamped with the frame; the pose's of each claimed pose,
    # carrying its x and y as protobuf doubles
    stamps = [round(r.stamp * 1e9) for r in records]
    assert [ns for ns, _ in by_topic["/vislandmark/state"]] == stamps
    posed = [r for r in records if r.pose is not None]
    assert len(posed) >= 5
    poses = by_topic["/vislandmark/pose"]
    assert [ns for ns, _ in poses] == [round(r.stamp * 1e9) for r in posed]
    for (_, payload), r in zip(poses, posed):
        assert struct.pack("<d", r.pose.x) in payload and struct.pack("<d", r.pose.y) in payload
    # while no pose is claimed, the hypotheses carried; none once one is
    hypotheses = dict(by_topic["/vislandmark/hypotheses"])
    carried = [r for r in records if r.pose is None and r.hypotheses]
    assert carried
    for r in carried:
        assert all(struct.pack("<d", h.x) in hypotheses[round(r.stamp * 1e9)] for h in r.hypotheses)
    assert all(struct.pack("<d", r.pose.x) not in hypotheses[round(r.stamp * 1e9)] for r in posed)
    # the odometry's 6 x 6 covariance (x, y, z, roll, pitch, yaw), as packed doubles
    (_, odometry), last = by_topic["/vislandmark/odometry"][-1], posed[-1]
    full = np.zeros((6, 6))
    full[np.ix_([0, 1, 5], [0, 1, 5])] = last.pose.covariance
    assert full.astype("<f8").tobytes() in odometry
    assert all(JPEG in p for _, p in by_topic["/camera/image"])
    marks = by_topic["/vislandmark/marks"][-1][1]
    assert all(m.id.encode() in marks for m in d.mark_map().marks)
    assert b"tracking" in by_topic["/vislandmark/state"][-1][1]
    # images at most 10 a second of the recording's time
    times = [ns for ns, _ in by_topic["/camera/image"]]
    assert all(b - a >= 1e8 - 1 for a, b in zip(times, times[1:]))
    with pytest.raises(OSError):
        socket.create_connection(("127.0.0.1", view.port), timeout=1).close()


def _mcap(path):
    """{topic: (schema name, [(log time ns, payload)])} of an MCAP file with uncompressed
    chunks, read from its records (the format's specification, not the writer)."""
    data = path.read_bytes()
    magic = b"\x89MCAP0\r\n"
    assert data[:8] == magic and data[-8:] == magic
    schemas, channels, messages = {}, {}, []

    def string(buf, at):
        (n,) = struct.unpack_from("<I", buf, at)
        return buf[at + 4 : at + 4 + n].decode(), at + 4 + n

    def records(buf):
        at = 0
        while at < len(buf):
            op, n = struct.unpack_from("<BQ", buf, at)
            yield op, buf[at + 9 : at + 9 + n]
            at += 9 + n

    def read(buf):
        for op, body in records(buf):
            if op == 0x03:
                (sid,) = struct.unpack_from("<H", body)
                schemas[sid], _ = string(body, 2)
            elif op == 0x04:
                cid, sid = struct.unpack_from("<HH", body)
                channels[cid] = (string(body, 4)[0], sid)
            elif op == 0x05:
                cid, _, log_time = struct.unpack_from("<HIQ", body)
                messages.append((cid, log_time, body[22:]))
            elif op == 0x06:
                compression, at = string(body, 28)
                assert compression == ""
                (n,) = struct.unpack_from("<Q", body, at)
                read(body[at + 8 : at + 8 + n])
            elif op == 0x02:
                return

    read(data[8:-8])
    out = {topic: (schemas[sid], []) for topic, sid in channels.values()}
    for cid, log_time, payload in messages:
        out[channels[cid][0]][1].append((log_time, payload))
    return out


def test_live_record_writes_the_channels_as_a_foxglove_mcap(drive, tmp_path):
    d, root = drive
    path = tmp_path / "view.mcap"
    with LiveView(d.mark_map(), serve=None, record=path) as view:
        assert view.url is None
        records = _track(d, root, view)
    got = _mcap(path)
    assert {t: s for t, (s, _) in got.items()} == TRACK_SCHEMAS
    assert all(m for _, m in got.values())
    assert len(got["/vislandmark/state"][1]) == len(records)
    # at most 10 images a second of the recording, none left out beyond that: with frames
    # 1/15 s apart, every second one
    times = [ns / 1e9 for ns, _ in got["/camera/image"][1]]
    gaps = [b - a for a, b in zip(times, times[1:])]
    assert min(gaps) >= 0.1 - 1e-9 and max(gaps) <= 0.1 + 1 / 15 + 1e-6
    assert len(times) == math.ceil(len(records) / 2)
    assert [ns for ns, _ in got["/camera/annotations"][1]] == [
        ns for ns, _ in got["/camera/image"][1]
    ]
    with pytest.raises(OSError, match="already exists"):
        LiveView(d.mark_map(), serve=None, record=path)


def test_watch_feeds_the_frame_channels(drive, tmp_path):
    d, root = drive
    path = tmp_path / "watch.mcap"
    recognizer = map_recognizer(d.mark_map(), d.camera)
    seen = []
    with LiveView(serve=None, record=path) as view:

        def on_frame(frame, recognition):
            seen.append((frame.index, recognition is not None))
            view.on_frame(frame, recognition)

        summary = watch(root / "raw.bag", recognizer, every=3, on_frame=on_frame)
        with pytest.raises(ValueError, match="mark_map"):
            view.on_record(None, None)
    # every frame comes to the hook, with its recognition on every third
    assert seen == [(i, i % 3 == 0) for i in range(45)]
    got = _mcap(path)
    assert {t: s for t, (s, _) in got.items()} == WATCH_SCHEMAS
    assert len(got["/vislandmark/state"][1]) == summary.processed == 15
    assert all(JPEG in p for _, p in got["/camera/image"][1])


def test_watch_live_record_on_the_command_line(drive, tmp_path, capsys):
    _, root = drive
    path = tmp_path / "watch.mcap"
    argv = ["watch", str(root / "raw.bag"), "--every", "5", "--live-record", str(path)]
    assert main(argv) == 0
    assert f"recording the live view to {path}" in capsys.readouterr().err
    got = _mcap(path)
    assert {t: s for t, (s, _) in got.items()} == WATCH_SCHEMAS
    assert len(got["/vislandmark/state"][1]) == 9


def test_detections_and_marks_take_the_colours_the_readme_gives():
    from types import SimpleNamespace as NS

    from vislandmark.apps import live_messages as lm

    dets = [NS(conflicts=()), NS(conflicts=()), NS(conflicts=(1,)), NS(conflicts=(0,))]
    record = NS(detections=dets, marks=[NS(id="A"), None, None, NS(id="B")])
    assert lm.detection_kinds(record) == ["used", "unused", "conflict", "used"]

    def has(colour, rgba):
        return all(struct.pack("<d", c) in colour.encode() for c in rgba if c)

    green, yellow, gray = (0.10, 0.85, 0.25, 1.0), (0.95, 0.80, 0.10, 1.0), (0.55, 0.55, 0.60, 0.6)
    assert has(lm.mark_colour(10.0, 10.0), green)
    halfway = [g + (y - g) / 2 for g, y in zip(green, yellow)]
    assert has(lm.mark_colour(7.5, 10.0), halfway)
    assert has(lm.mark_colour(4.9, 10.0), gray) and has(lm.mark_colour(None, 10.0), gray)


def test_the_pacer_holds_each_frame_to_its_stamp():
    now = [100.0]
    slept = []

    def sleep(s):
        slept.append(round(s, 6))
        now[0] += s

    pacer = Pacer(clock=lambda: now[0], sleep=sleep)
    assert pacer.wait(5.0) == 0.0  # the first passes and sets the clock
    assert pacer.wait(5.5) == pytest.approx(0.5)
    now[0] += 2.0  # work slower than the recording: no wait, the clock kept
    assert pacer.wait(6.0) == 0.0
    assert pacer.wait(8.0) == pytest.approx(0.5)
    assert pacer.wait(1.0) == 0.0  # the stamps start over: so does the clock
    assert pacer.wait(1.25) == pytest.approx(0.25)
    assert slept == [0.5, 0.5, 0.25]
    with pytest.raises(ValueError, match="speed"):
        Pacer(0)
    frames = [type("F", (), {"timestamp": t})() for t in (0.0, 0.05, 0.1)]
    start = time.perf_counter()
    assert list(paced(frames)) == frames
    assert time.perf_counter() - start >= 0.1 - 1e-3


def _argv(root, *more):
    return ["track", str(root / "raw.bag"), "--map", str(root / "map.yaml"), *more]


def test_track_live_serves_records_and_stops_the_server(drive, tmp_path, capsys):
    _, root = drive
    path = tmp_path / "cli.mcap"
    assert main(_argv(root, "--json", "--live", "127.0.0.1:0", "--live-record", str(path))) == 0
    err = capsys.readouterr().err.splitlines()
    served = next(line for line in err if "live view on ws://127.0.0.1:" in line)
    port = int(served.split("ws://127.0.0.1:")[1].split()[0])
    with pytest.raises(OSError):
        socket.create_connection(("127.0.0.1", port), timeout=1).close()
    assert len(_mcap(path)["/vislandmark/state"][1]) == 45


def test_ctrl_c_ends_with_130_the_server_stopped_and_the_recording_whole(drive, tmp_path):
    _, root = drive
    path, err = tmp_path / "cut.mcap", tmp_path / "err.txt"
    argv = _argv(root, "--live", "0", "--realtime", "--live-record", str(path))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    with err.open("w") as stderr:
        run = subprocess.Popen(
            [sys.executable, "-m", "vislandmark.cli", *argv],
            stdout=subprocess.PIPE,
            stderr=stderr,
            env=env,
            text=True,
        )
        _wait(lambda: "ws://127.0.0.1:" in err.read_text(), timeout=30)
        time.sleep(0.5)
        run.send_signal(signal.SIGINT)
        out, _ = run.communicate(timeout=20)
    assert run.returncode == 130
    lines = err.read_text().splitlines()
    assert len(lines) == 2 and "recording the live view" in lines[1]
    port = int(lines[0].split("ws://127.0.0.1:")[1].split()[0])
    with pytest.raises(OSError):
        socket.create_connection(("127.0.0.1", port), timeout=1).close()
    # stopped part way at the recorded rate: the frames printed are those recorded
    printed = [line for line in out.splitlines() if line.startswith("frame ")]
    assert 0 < len(printed) < 45 and f"{len(printed)} frames" in out.splitlines()[-1]
    states = _mcap(path)["/vislandmark/state"][1]
    assert len(printed) <= len(states) <= len(printed) + 1


def test_watch_realtime_plays_the_recording_at_its_rate(drive, capsys):
    _, root = drive
    start = time.perf_counter()
    assert main(["watch", str(root / "raw.bag"), "--max-frames", "9", "--realtime"]) == 0
    assert time.perf_counter() - start >= 8 / 15
    assert "9 frames" in capsys.readouterr().out


@pytest.mark.parametrize(
    "more, says",
    [
        (["--live", "nowhere"], "--live: expected [HOST:]PORT"),
        (["--live", "127.0.0.1:70000"], "--live: expected [HOST:]PORT"),
        (["--live", "0", "--live-rate", "0"], "--live-rate must be a number more than 0"),
        (["--live-record", "view.bag"], "--live-record: "),
    ],
)
def test_bad_live_options_are_one_line(drive, more, says, capsys):
    _, root = drive
    assert main(_argv(root, *more)) == 2
    err = capsys.readouterr().err
    assert says in err and len(err.splitlines()) == 1


def test_a_taken_port_and_an_existing_recording_are_one_line(drive, tmp_path, capsys):
    _, root = drive
    # a source that cannot be read is said before anything is served
    argv = ["track", str(tmp_path / "none.bag"), "--map", str(root / "map.yaml"), "--live", "0"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "none.bag" in err and len(err.splitlines()) == 1
    (tmp_path / "old.mcap").write_bytes(b"")
    assert main(_argv(root, "--live-record", str(tmp_path / "old.mcap"))) == 2
    err = capsys.readouterr().err
    assert "--live-record: " in err and "already exists" in err and len(err.splitlines()) == 1
    with LiveView(serve=("127.0.0.1", 0)) as taken:
        port = taken.port
        assert main(_argv(root, "--live", f"127.0.0.1:{port}")) == 2
    err = capsys.readouterr().err
    assert f"--live: cannot serve the live view on 127.0.0.1:{port}" in err
    assert len(err.splitlines()) == 1


@pytest.mark.parametrize("command", ["track", "watch"])
def test_without_the_extra_one_line_says_how_to_install_it(drive, command, capsys, monkeypatch):
    _, root = drive
    monkeypatch.setitem(sys.modules, "foxglove", None)
    for name in ("vislandmark.apps.live", "vislandmark.apps.live_messages"):
        monkeypatch.delitem(sys.modules, name, raising=False)
    argv = [command, str(root / "raw.bag"), "--live", "0"]
    if command == "track":
        argv += ["--map", str(root / "map.yaml")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "pip install 'vislandmark[live]'" in err and len(err.splitlines()) == 1


def test_a_claim_draws_its_protection_radius_and_says_it():
    import math

    import numpy as np

    from vislandmark.apps import live_messages as lm
    from vislandmark.pose import Pose
    from vislandmark.synth.aisle import AislePath, aisle_drive, aisle_scene
    from vislandmark.tracking import Tracker

    d = aisle_drive(aisle_scene(14, heights="coded"), AislePath())
    prior = Pose(*d.truth[0], np.diag([0.01, 0.01, math.radians(2) ** 2]))
    record = Tracker(d.mark_map(), d.camera, odometry=d.odometry, prior=prior).step(
        d.truth_detections(0), d.stamps[0]
    )
    assert record.protection_m is not None
    ts, _ = lm.timestamp(record.stamp)
    import dataclasses
    import struct

    drawn = lm.uncertainty_message(record, ts).encode()
    plain = lm.uncertainty_message(dataclasses.replace(record, protection_m=None), ts).encode()
    east = struct.pack("<d", record.pose.x + record.protection_m)  # the circle's point at 0°
    assert east in drawn and east not in plain and len(drawn) > len(plain)
    assert f"protection {record.protection_m:.2f} m" in lm.record_text(record)
