"""Bags as frame sources: ROS 1 and ROS 2, raw and compressed images, odometry, errors."""

import math

import cv2
import numpy as np
import pytest

pytest.importorskip("rosbags")

from vislandmark.sources import CapturedFrame, SourceError  # noqa: E402
from vislandmark.sources.bags import (  # noqa: E402
    BagSource,
    BagWriter,
    encoded_size,
    is_bag,
    read_odometry,
)

FORMATS = ["rosbag1", "rosbag2", "mcap"]


def _name(tmp_path, fmt, stem="in"):
    return tmp_path / (f"{stem}.bag" if fmt == "rosbag1" else stem)


def _gray(seed, shape=(24, 32), dtype=np.uint8):
    rng = np.random.default_rng(seed)
    top = 255 if dtype == np.uint8 else 65535
    return rng.integers(0, top, size=shape, endpoint=True).astype(dtype)


def _raw(bag, stamp, image, encoding):
    h, w = image.shape[:2]
    data = np.ascontiguousarray(image).view(np.uint8).reshape(-1)
    return bag.type("sensor_msgs/msg/Image")(
        header=bag.header(stamp, "cam"),
        height=h,
        width=w,
        encoding=encoding,
        is_bigendian=0,
        step=data.size // h,
        data=data,
    )


def _compressed(bag, stamp, image, ext=".png"):
    ok, buf = cv2.imencode(ext, image)
    assert ok
    return bag.type("sensor_msgs/msg/CompressedImage")(
        header=bag.header(stamp, "cam"), format=ext[1:], data=np.frombuffer(buf, np.uint8)
    )


def _write(path, fmt, messages):
    with BagWriter(path, fmt) as bag:
        for topic, stamp, make in messages:
            bag.write(topic, stamp, make(bag))


@pytest.mark.parametrize("fmt", FORMATS)
def test_mono8_frames_keep_their_pixels_and_header_stamps(tmp_path, fmt):
    path = _name(tmp_path, fmt)
    images = [_gray(i) for i in range(3)]
    stamps = [100.25, 100.5, 100.75]
    # record time differs from the header stamp: the frame carries the header's
    _write(
        path,
        fmt,
        [
            ("/cam", s + 1.0, lambda b, s=s, im=im: _raw(b, s, im, "mono8"))
            for s, im in zip(stamps, images)
        ],
    )
    assert is_bag(path)
    with BagSource(path) as source:
        frames = list(source)
    assert all(isinstance(f, CapturedFrame) for f in frames)
    assert [f.index for f in frames] == [0, 1, 2]
    assert [f.timestamp for f in frames] == pytest.approx(stamps, abs=1e-9)
    assert all(f.name == "/cam" for f in frames)
    for f, im in zip(frames, images):
        assert f.image.dtype == np.uint8
        np.testing.assert_array_equal(f.image, im)
    assert source.stats.yielded == 3 and source.stats.corrupt == 0


@pytest.mark.parametrize("fmt", ["rosbag1", "mcap"])
def test_colour_and_yuv_encodings_become_opencv_gray(tmp_path, fmt):
    path = _name(tmp_path, fmt)
    bgr = np.stack([_gray(1), _gray(2), _gray(3)], axis=-1)
    rgb = bgr[..., ::-1].copy()
    yuv = cv2.cvtColor(bgr, cv2.COLOR_BGR2YUV)
    uyvy = np.empty((24, 32, 2), np.uint8)  # U Y V Y per pixel pair
    uyvy[..., 1] = yuv[..., 0]
    uyvy[:, 0::2, 0] = yuv[:, 0::2, 1]
    uyvy[:, 1::2, 0] = yuv[:, 0::2, 2]
    mono16 = _gray(4, dtype=np.uint16)
    _write(
        path,
        fmt,
        [
            ("/cam", 1.0, lambda b: _raw(b, 1.0, bgr, "bgr8")),
            ("/cam", 2.0, lambda b: _raw(b, 2.0, rgb, "rgb8")),
            ("/cam", 3.0, lambda b: _raw(b, 3.0, uyvy, "yuv422")),
            ("/cam", 4.0, lambda b: _raw(b, 4.0, mono16, "mono16")),
        ],
    )
    frames = list(BagSource(path, "/cam"))
    gray = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
    np.testing.assert_array_equal(frames[0].image, gray)
    np.testing.assert_array_equal(frames[1].image, gray)
    np.testing.assert_array_equal(frames[2].image, yuv[..., 0])
    assert frames[3].image.dtype == np.uint16
    np.testing.assert_array_equal(frames[3].image, mono16)


@pytest.mark.parametrize("fmt", FORMATS)
def test_compressed_png_and_jpeg(tmp_path, fmt):
    path = _name(tmp_path, fmt)
    gray = _gray(5)
    bgr = np.stack([gray, gray, gray], axis=-1)
    deep = _gray(6, dtype=np.uint16)
    _write(
        path,
        fmt,
        [
            ("/c", 1.0, lambda b: _compressed(b, 1.0, gray)),
            ("/c", 2.0, lambda b: _compressed(b, 2.0, bgr)),
            ("/c", 3.0, lambda b: _compressed(b, 3.0, deep)),
            ("/c", 4.0, lambda b: _compressed(b, 4.0, gray, ".jpg")),
        ],
    )
    frames = list(BagSource(path))
    np.testing.assert_array_equal(frames[0].image, gray)
    np.testing.assert_array_equal(frames[1].image, gray)
    assert frames[2].image.dtype == np.uint16
    np.testing.assert_array_equal(frames[2].image, deep)
    assert frames[3].image.shape == gray.shape and frames[3].image.dtype == np.uint8
    assert np.abs(frames[3].image.astype(int) - gray).mean() < 40


def test_topic_errors_name_the_image_topics(tmp_path):
    path = tmp_path / "two"
    _write(
        path,
        "mcap",
        [
            ("/left", 1.0, lambda b: _raw(b, 1.0, _gray(1), "mono8")),
            ("/right", 1.0, lambda b: _compressed(b, 1.0, _gray(2))),
            ("/odom", 1.0, lambda b: _odom(b, 1.0, 0, 0, 0)),
        ],
    )
    with pytest.raises(SourceError, match=r"2 image topics \(/left, /right\): choose one"):
        BagSource(path)
    with pytest.raises(SourceError, match=r"topic '/nope' is not in the bag; image topics: /left"):
        BagSource(path, "/nope")
    with pytest.raises(SourceError, match=r"'/odom' is nav_msgs/msg/Odometry, not image"):
        BagSource(path, "/odom")
    assert len(list(BagSource(path, "/right"))) == 1
    empty = tmp_path / "empty"
    _write(empty, "mcap", [("/odom", 1.0, lambda b: _odom(b, 1.0, 0, 0, 0))])
    with pytest.raises(SourceError, match="no image topic"):
        BagSource(empty)
    with pytest.raises(SourceError, match="not a bag"):
        BagSource(tmp_path / "missing.bag")


def test_too_many_pixels_and_corrupt_messages_are_dropped_not_fatal(tmp_path):
    path = tmp_path / "bad.bag"
    big = _gray(1, shape=(40, 40))
    png = _compressed
    drops = []

    def cut(b):
        msg = _raw(b, 2.0, _gray(2), "mono8")
        return type(msg)(**{**msg.__dict__, "data": msg.data[:100]})

    def garbage(b):
        return b.type("sensor_msgs/msg/CompressedImage")(
            header=b.header(4.0, "cam"), format="png", data=np.arange(50, dtype=np.uint8)
        )

    _write(
        path,
        "rosbag1",
        [
            ("/c", 1.0, lambda b: _raw(b, 1.0, big, "mono8")),
            ("/c", 2.0, cut),
            ("/c", 3.0, lambda b: _raw(b, 3.0, _gray(3), "32FC1")),
            ("/c", 4.0, lambda b: _raw(b, 4.0, _gray(4), "mono8")),
            ("/c", 5.0, lambda b: _raw(b, 5.0, _gray(5), "mono8")),
        ],
    )
    _cut_serialized(path, "/c", 4.0)
    source = BagSource(path, max_pixels=1000, on_drop=drops.append)
    frames = list(source)
    assert [f.index for f in frames] == [4]
    reasons = [d.reason for d in source.dropped]
    assert [d.index for d in source.dropped] == [0, 1, 2, 3] and drops == source.dropped
    assert "40x40 = 1600 pixels, more than the limit of 1000" in reasons[0]
    assert "needs 768 bytes, the message holds 100" in reasons[1]
    assert "encoding '32FC1' is not one of" in reasons[2]
    assert "message at 4.000000 s cannot be read" in reasons[3]
    assert source.stats.corrupt == 4 and source.stats.read == 5
    # compressed: refused from the encoded header, before decoding
    comp = tmp_path / "comp"
    _write(
        comp,
        "mcap",
        [
            ("/c", 1.0, lambda b: png(b, 1.0, big)),
            ("/c", 2.0, lambda b: png(b, 2.0, big, ".jpg")),
            ("/c", 3.0, garbage),
        ],
    )
    source = BagSource(comp, max_pixels=1000)
    assert list(source) == []
    reasons = [d.reason for d in source.dropped]
    assert all("40x40 = 1600 pixels, more than the limit of 1000" in r for r in reasons[:2])
    assert "cannot decode the png data (50 bytes)" in reasons[2]


def _cut_serialized(path, topic, stamp):
    """Rewrite the ROS 1 bag with the message at ``stamp`` cut to half its bytes."""
    from rosbags.rosbag1 import Reader, Writer

    out = path.with_name("cut.bag")
    with Reader(path) as reader, Writer(out) as writer:
        conns = {}
        for conn, t_ns, raw in reader.messages():
            if conn.id not in conns:
                conns[conn.id] = writer.add_connection(
                    conn.topic, conn.msgtype, msgdef=conn.msgdef.data, md5sum=conn.digest
                )
            if abs(t_ns * 1e-9 - stamp) < 1e-6:
                raw = raw[: len(raw) // 2]
            writer.write(conns[conn.id], t_ns, raw)
    out.replace(path)


def test_encoded_size_reads_png_and_jpeg_headers():
    image = _gray(1, shape=(30, 70))
    for ext in (".png", ".jpg"):
        assert encoded_size(cv2.imencode(ext, image)[1].tobytes()) == (70, 30)
    assert encoded_size(b"GIF89a") is None


def _odom(bag, stamp, x, y, heading):
    t = bag.type
    zero = t("geometry_msgs/msg/Vector3")(x=0.0, y=0.0, z=0.0)
    pose = t("geometry_msgs/msg/Pose")(
        position=t("geometry_msgs/msg/Point")(x=x, y=y, z=0.0),
        orientation=t("geometry_msgs/msg/Quaternion")(
            x=0.0, y=0.0, z=math.sin(heading / 2), w=math.cos(heading / 2)
        ),
    )
    return t("nav_msgs/msg/Odometry")(
        header=bag.header(stamp, "odom"),
        child_frame_id="base",
        pose=t("geometry_msgs/msg/PoseWithCovariance")(pose=pose, covariance=np.zeros(36)),
        twist=t("geometry_msgs/msg/TwistWithCovariance")(
            twist=t("geometry_msgs/msg/Twist")(linear=zero, angular=zero), covariance=np.zeros(36)
        ),
    )


@pytest.mark.parametrize("fmt", ["rosbag1", "rosbag2"])
def test_odometry_from_a_bag_gives_the_yaw(tmp_path, fmt):
    path = _name(tmp_path, fmt)
    rows = [(10.0, 0.0, 0.0, 0.0), (10.1, 0.05, 0.01, 0.3), (10.2, 0.1, 0.03, -2.9)]
    _write(path, fmt, [("/odom", r[0], lambda b, r=r: _odom(b, *r)) for r in rows])
    odo = read_odometry(path)
    np.testing.assert_allclose(np.column_stack(odo), rows, atol=1e-9)


def test_odometry_csv_in_degrees_and_its_errors(tmp_path):
    good = tmp_path / "odo.csv"
    good.write_text("stamp,x,y,heading\n1.0,0,0,0\n1.1,0.1,0,90\n1.2,0.1,0.1,-180\n")
    odo = read_odometry(good)
    np.testing.assert_allclose(odo.heading, [0, math.pi / 2, -math.pi])
    np.testing.assert_allclose(odo.x, [0, 0.1, 0.1])
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y,yaw\n1,0,0,0\n")
    with pytest.raises(SourceError, match="line 1 must be the header stamp,x,y,heading"):
        read_odometry(bad)
    bad.write_text("stamp,x,y,heading\n1,0,0,0\n2,0,zero,0\n")
    with pytest.raises(SourceError, match="line 3: expected four numbers"):
        read_odometry(bad)
    bad.write_text("stamp,x,y,heading\n2,0,0,0\n1,0,0,0\n")
    with pytest.raises(SourceError, match="line 3: stamps must increase"):
        read_odometry(bad)
    bad.write_text("stamp,x,y,heading\n2,0,0,0\n")
    with pytest.raises(SourceError, match="1 odometry samples: at least two"):
        read_odometry(bad)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """An MCAP bag of 20 frames of 320 x 400 (9 to a chunk of about 1 MiB), and its chunks as its
    own index lists them: (start offset, length, messages)."""
    from rosbags.rosbag2.storage_mcap import McapReader

    path = tmp_path_factory.mktemp("recorded") / "run"
    images = [_gray(i, (320, 400)) for i in range(20)]
    _write(
        path,
        "mcap",
        [
            ("/cam", 10.0 + 0.1 * i, lambda b, i=i, im=im: _raw(b, 10.0 + 0.1 * i, im, "mono8"))
            for i, im in enumerate(images)
        ],
    )
    (data,) = path.glob("*.mcap")
    index = McapReader(data)
    index.open()
    chunks = [
        (c.chunk_start_offset, c.chunk_length, sum(c.channel_count.values())) for c in index.chunks
    ]
    index.close()
    assert len(chunks) >= 3
    return path, data, images, chunks


def _cut_copy(tmp_path, recorded, size, bare):
    """The recording cut to ``size`` bytes: as a bag folder (its metadata.yaml kept) or as a
    bare .mcap file."""
    path, data, _, _ = recorded
    if bare:
        cut = tmp_path / "cut.mcap"
    else:
        cut = tmp_path / "cut"
        cut.mkdir()
        (cut / "metadata.yaml").write_text((path / "metadata.yaml").read_text())
        cut = cut / data.name
    cut.write_bytes(data.read_bytes()[:size])
    return cut if bare else cut.parent


@pytest.mark.parametrize("bare", [True, False], ids=["bare-mcap", "bag-folder"])
@pytest.mark.parametrize("where", ["chunk-end", "mid-chunk", "index", "summary"])
def test_a_cut_mcap_is_read_to_its_last_complete_message_with_one_warning(
    tmp_path, recorded, bare, where
):
    _, data, images, chunks = recorded
    start, length, _ = chunks[1]
    size, whole = {
        "chunk-end": (start + length, 2),  # killed between two chunks
        "mid-chunk": (start + length // 2, 1),  # killed while writing the second
        "index": (chunks[-1][0] + chunks[-1][1] + 40, len(chunks)),  # its message index
        "summary": (data.stat().st_size - 40, len(chunks)),  # while closing the file
    }[where]
    expected = sum(n for _, _, n in chunks[:whole])
    with pytest.warns(RuntimeWarning) as caught:
        with BagSource(_cut_copy(tmp_path, recorded, size, bare)) as source:
            frames = list(source)
    (warning,) = [str(w.message) for w in caught]
    assert "cut.mcap" in warning or "cut/" in warning
    assert f"read its {expected} complete messages" in warning
    if where == "mid-chunk":
        assert f"lost: a Chunk record cut after {size - start - 9} of its" in warning
    elif where == "index":
        assert "lost: a Message Index record cut after" in warning
    else:
        assert "no record is cut" in warning
    assert len(frames) == expected
    for frame, image in zip(frames, images):
        np.testing.assert_array_equal(frame.image, image)
    assert [f.index for f in frames] == list(range(expected))


def test_a_whole_mcap_reads_without_a_warning(recorded, recwarn):
    path, _, images, _ = recorded
    with BagSource(path) as source:
        assert len(list(source)) == len(images)
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]


def test_a_cut_mcap_warns_once_on_the_command_line(tmp_path, recorded, capsys):
    from vislandmark.cli import main

    _, _, _, chunks = recorded
    start, length, _ = chunks[1]
    cut = _cut_copy(tmp_path, recorded, start + length // 2, True)
    assert main(["watch", str(cut), "--json", "--target", "outlet"]) == 0
    out, err = capsys.readouterr()
    assert len(out.splitlines()) == chunks[0][2]
    warnings = [line for line in err.splitlines() if "warning" in line]
    assert len(warnings) == 1 and warnings[0].startswith("vislandmark: warning: ")
    assert "the recording is cut" in warnings[0] and "lost: a Chunk record" in warnings[0]
