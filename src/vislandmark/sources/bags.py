"""Recorded drives: camera frames and wheel odometry from ROS bags, and odometry CSV files.

:class:`BagSource` reads the image topic of a ROS 1 ``.bag``, a ROS 2 bag folder (sqlite3 or
MCAP storage) or a bare ``.mcap`` or ``.db3`` file through ``rosbags`` (the ``ros`` extra),
as gray :class:`~vislandmark.sources.CapturedFrame` stamped with each message's header stamp;
MCAP storage whose recorder was killed (no summary, no end magic) is read to its last complete
record, with one warning naming what was lost.
:func:`read_odometry` reads ``nav_msgs/Odometry`` from a bag, or a CSV of
``stamp,x,y,heading`` (seconds, metres, metres, degrees), as :class:`Odometry` arrays.
"""

from __future__ import annotations

import contextlib
import csv
import functools
import math
import os
import struct
import warnings
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from ..tracking.motion import Odometry
from .files import (
    MAX_PIXELS,
    check_max_pixels,
    decode,
    encoded_size,
    png_problem,
    too_many_pixels,
)
from .frames import CapturedFrame, Source, SourceError

IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
"""Message types :class:`BagSource` reads (ROS 1 names are normalised to these by rosbags)."""

ODOMETRY_TYPE = "nav_msgs/msg/Odometry"
"""Message type :func:`read_odometry` reads from a bag."""

ENCODINGS = ("mono8", "mono16", "bgr8", "rgb8", "bgra8", "rgba8", "yuv422", "uyvy", "yuyv")
"""``sensor_msgs/Image`` encodings converted to gray (mono16 stays uint16)."""

CSV_HEADER = ("stamp", "x", "y", "heading")
"""Columns of an odometry CSV: seconds, metres, metres, degrees counter-clockwise from +x."""


def is_bag(path: str | os.PathLike) -> bool:
    """Whether ``path`` names a bag: a ``.bag``, ``.mcap`` or ``.db3`` file, or a folder holding
    a ROS 2 ``metadata.yaml``."""
    p = Path(path)
    if p.is_dir():
        return (p / "metadata.yaml").is_file()
    return p.suffix.lower() in (".bag", ".mcap", ".db3") and p.is_file()


def _any_reader(path: Path):
    """An open-able ``rosbags`` reader over a bag, or a SourceError naming it."""
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise SourceError(
            str(path), "reading bags needs rosbags: pip install 'vislandmark[ros]'"
        ) from None
    if not is_bag(path):
        raise SourceError(
            str(path), "not a bag (a .bag, .mcap or .db3 file, or a ROS 2 bag folder)"
        )
    reader = AnyReader([path], default_typestore=get_typestore(Stores.LATEST))
    _read_cut_mcap(reader)
    return reader


def _read_cut_mcap(reader) -> None:
    """Let ``reader`` (an AnyReader, not yet open) read MCAP storage that a killed recorder
    left without its summary and end magic, to its last complete record
    (:func:`_cut_mcap_reader`)."""
    from rosbags.rosbag2.reader import DirectoryReader
    from rosbags.rosbag2.storage_mcap import McapReader

    cut = _cut_mcap_reader()
    for bag in getattr(reader, "readers", ()):
        storage = getattr(bag, "storage", None)
        if type(storage) is McapReader:
            bag.storage = cut(storage.path)
        elif isinstance(storage, DirectoryReader):
            storage.STORAGE_PLUGINS = {**storage.STORAGE_PLUGINS, "mcap": cut}


MCAP_MAGIC = b"\x89MCAP0\r\n"
MCAP_RECORDS = {
    0x01: "Header",
    0x03: "Schema",
    0x04: "Channel",
    0x05: "Message",
    0x06: "Chunk",
    0x07: "Message Index",
    0x08: "Chunk Index",
    0x09: "Attachment",
    0x0C: "Metadata",
    0x0F: "Data End",
}
"""The MCAP record opcodes of the data section, by name (the specification's framing: an
opcode byte, a uint64 little-endian length, then that many bytes)."""


@functools.cache
def _cut_mcap_reader():
    """rosbags' MCAP storage reader that reads a file cut short (no summary, no footer, no end
    magic: a recorder killed) to its last complete record through rosbags' own non-indexed
    scan, with one :class:`RuntimeWarning` naming the file and what was lost; a whole file
    reads as before."""
    from rosbags.rosbag2.errors import ReaderError
    from rosbags.rosbag2.storage_mcap import McapReader

    class CutMcapReader(McapReader):
        def _open(self) -> None:
            try:
                super()._open()
            except ReaderError as exc:
                if "end magic" not in str(exc):
                    raise
                self.schemas.clear()
                self.channels.clear()
                self.connections.clear()
                self._open_cut()

        def _open_cut(self) -> None:
            bio = self.bio
            size = bio.seek(0, 2)
            pos, lost = self.data_start, ""
            while pos < size:
                bio.seek(pos)
                head = bio.read(9)
                if len(head) < 9:
                    lost = f"the {size - pos} bytes of a record's opcode and length"
                    break
                op, length = head[0], struct.unpack("<Q", head[1:])[0]
                if op == 0x0F:  # Data End: the summary was being written
                    break
                kind = MCAP_RECORDS.get(op, f"0x{op:02x}")
                if pos + 9 + length > size:
                    lost = f"a {kind} record cut after {size - pos - 9} of its {length} bytes" + (
                        " (the messages in it)" if op == 0x06 else ""
                    )
                    break
                pos += 9 + length
            self.data_end = pos
            self.meta_scan()
            stats = self.statistics
            counts = stats.channel_message_counts
            self.connections = [c._replace(msgcount=counts.get(c.id, 0)) for c in self.connections]
            n = stats.message_count
            self.metadata = self.metadata._replace(
                duration=stats.end_time - stats.start_time + 1 if n else 0,
                start_time=stats.start_time if n else 2**63 - 1,
                end_time=stats.end_time + 1 if n else 0,
                message_count=n,
            )
            warnings.warn(
                f"{self.path}: the recording is cut (no footer, no end magic: its recorder "
                f"stopped before closing it); read its {n} complete messages, up to byte {pos} "
                f"of {size}; " + (f"lost: {lost}" if lost else "no record is cut"),
                RuntimeWarning,
                stacklevel=2,
            )

    return CutMcapReader


def _open(reader, path: Path) -> None:
    try:
        reader.open()
    except Exception as exc:  # rosbags raises several unrelated types for unreadable bags
        raise SourceError(str(path), f"cannot read the bag: {exc}") from None


def _choose(connections, topic: str | None, types: tuple[str, ...], what: str, path: Path):
    """The connections of ``topic`` (or of the only topic of ``types``), or a SourceError."""
    topics = sorted({c.topic for c in connections if c.msgtype in types})
    if topic is None:
        if len(topics) != 1:
            found = ", ".join(topics) if topics else "none"
            raise SourceError(
                str(path),
                f"{len(topics)} {what} topics ({found}): choose one"
                if topics
                else f"no {what} topic (found {found})",
            )
        topic = topics[0]
    chosen = [c for c in connections if c.topic == topic]
    if not chosen or any(c.msgtype not in types for c in chosen):
        kind = f"is {chosen[0].msgtype}, not {what}" if chosen else "is not in the bag"
        raise SourceError(
            str(path), f"topic {topic!r} {kind}; {what} topics: {', '.join(topics) or 'none'}"
        )
    return topic, chosen


def _stamp(msg, fallback_ns: int) -> float:
    """The header stamp, seconds (the bag's receive time when the header is zero)."""
    stamp = msg.header.stamp
    seconds = stamp.sec + stamp.nanosec * 1e-9
    return seconds if seconds > 0 else fallback_ns * 1e-9


class BagSource(Source):
    """The frames of one image topic of a bag, gray, stamped with their header stamps.

    Parameters
    ----------
    path : str or path
        A ROS 1 ``.bag``, a ROS 2 bag folder (sqlite3 or MCAP), or a ``.mcap`` / ``.db3`` file.
    topic : str or None
        The image topic; None takes the only ``sensor_msgs/Image`` or ``CompressedImage`` topic.
    max_pixels : int, keyword only
        Messages declaring more pixels than this are dropped before decoding.
    on_drop : callable or None, keyword only
        Called with each :class:`~vislandmark.sources.Dropped` as it happens.

    Notes
    -----
    Each frame's ``timestamp`` is its header stamp, seconds (the recording time when the header
    stamp is zero); ``index`` counts the topic's messages from 0, dropped ones included; ``name``
    is the topic. ``sensor_msgs/Image`` in the :data:`ENCODINGS` is converted to uint8 gray
    (mono16 is kept as uint16); ``CompressedImage`` (PNG, JPEG, ...) is decoded by OpenCV. A
    message that cannot be decoded, is cut short, has another encoding or too many pixels is
    a dropped frame, listed in :attr:`dropped` with the reason.

    Raises
    ------
    SourceError
        The bag is missing or unreadable, ``rosbags`` is not installed, or the topic is missing,
        not an image, or not given when there are several image topics.
    """

    kind = "bag"

    def __init__(
        self,
        path: str | os.PathLike,
        topic: str | None = None,
        *,
        max_pixels: int = MAX_PIXELS,
        on_drop=None,
    ) -> None:
        self.path = Path(path)
        super().__init__(os.fspath(path), bits=8, on_drop=on_drop)
        self.max_pixels = check_max_pixels(max_pixels)
        self._reader = _any_reader(self.path)
        _open(self._reader, self.path)
        try:
            self.topic, self._connections = _choose(
                self._reader.connections, topic, IMAGE_TYPES, "image", self.path
            )
        except SourceError:
            self._reader.close()
            raise
        self.total = sum(c.msgcount for c in self._connections)

    def close(self) -> None:
        """Close the bag."""
        if not self._closed and getattr(self, "_reader", None) is not None:
            self._reader.close()
        super().close()

    def _frames(self) -> Iterator[CapturedFrame]:
        from rosbags.image import image_to_cvimage

        for index, (conn, t_ns, raw) in enumerate(self._reader.messages(self._connections)):
            try:
                msg = self._reader.deserialize(raw, conn.msgtype)
            except Exception as exc:  # a corrupt message, whatever the serializer raises
                self._drop(index, f"message at {t_ns * 1e-9:.6f} s cannot be read: {exc}")
                continue
            stamp = _stamp(msg, t_ns)
            if conn.msgtype.endswith("CompressedImage"):
                image, why = _decode_compressed(msg, self.max_pixels)
            else:
                image, why = _convert_raw(msg, self.max_pixels, image_to_cvimage)
            if image is None:
                self._drop(index, f"frame at {stamp:.6f} s: {why}")
                continue
            yield CapturedFrame(index, stamp, image, self.topic)


def _convert_raw(msg, max_pixels: int, to_cv) -> tuple[np.ndarray | None, str]:
    """A ``sensor_msgs/Image`` as gray, or None and why not."""
    width, height, enc = int(msg.width), int(msg.height), str(msg.encoding).lower()
    if width * height > max_pixels:
        return None, too_many_pixels(width, height, max_pixels)
    if enc not in ENCODINGS:
        return None, f"encoding {msg.encoding!r} is not one of {', '.join(ENCODINGS)}"
    per_pixel = {"mono8": 1, "mono16": 2, "bgr8": 3, "rgb8": 3, "bgra8": 4, "rgba8": 4}.get(enc, 2)
    need = width * per_pixel * height
    if width == 0 or height == 0 or len(msg.data) < need or int(msg.step) != width * per_pixel:
        return None, (
            f"{enc} {width}x{height} with step {msg.step} needs {need} bytes, "
            f"the message holds {len(msg.data)}"
        )
    try:
        if enc == "mono16":
            image = to_cv(msg)
        else:
            image = to_cv(msg, "mono8")
    except Exception as exc:  # rosbags.image and cv2 errors for malformed data
        return None, f"cannot convert {enc}: {exc}"
    return np.ascontiguousarray(image), ""


def _decode_compressed(msg, max_pixels: int) -> tuple[np.ndarray | None, str]:
    """A ``sensor_msgs/CompressedImage`` decoded to gray, or None and why not."""
    data = np.asarray(msg.data, dtype=np.uint8)
    size = encoded_size(data[:65536].tobytes())
    if size is not None and size[0] * size[1] > max_pixels:
        return None, too_many_pixels(size[0], size[1], max_pixels)
    cut = png_problem(data)
    if cut:
        return None, cut
    image = decode(data, cv2.IMREAD_ANYDEPTH | cv2.IMREAD_ANYCOLOR)
    if image is None:
        return None, f"cannot decode the {msg.format or 'compressed'} data ({data.size} bytes)"
    if image.shape[0] * image.shape[1] > max_pixels:
        return None, too_many_pixels(image.shape[1], image.shape[0], max_pixels)
    if image.ndim == 3:
        code = cv2.COLOR_BGRA2GRAY if image.shape[2] == 4 else cv2.COLOR_BGR2GRAY
        image = cv2.cvtColor(image, code)
    if image.dtype not in (np.uint8, np.uint16):
        return None, f"decoded pixels of type {image.dtype}, not 8 or 16 bits"
    return image, ""


def read_odometry(path: str | os.PathLike, topic: str | None = None) -> Odometry:
    """Odometry poses from a bag's ``nav_msgs/Odometry`` topic or from a CSV file.

    Parameters
    ----------
    path : str or path
        A bag (see :class:`BagSource`), or a ``.csv`` file whose header is ``stamp,x,y,heading``:
        seconds, metres, metres, and the heading in **degrees** counter-clockwise from +x.
    topic : str or None
        The odometry topic of a bag; None takes the only ``nav_msgs/Odometry`` topic.

    Returns
    -------
    Odometry
        Sorted by stamp (header stamps, seconds); heading in radians from the quaternion's yaw
        (or the CSV's degrees). Samples with a repeated stamp keep the first.

    Raises
    ------
    SourceError
        The file is missing or unreadable, the topic is missing or not odometry, the CSV's
        header or a value is wrong (naming the line), or fewer than two samples.
    """
    p = Path(path)
    if p.suffix.lower() == ".csv":
        stamp, x, y, heading = _read_csv(p)
    else:
        reader = _any_reader(p)
        _open(reader, p)
        try:
            _, conns = _choose(reader.connections, topic, (ODOMETRY_TYPE,), "odometry", p)
            rows = []
            for conn, t_ns, raw in reader.messages(conns):
                try:
                    msg = reader.deserialize(raw, conn.msgtype)
                except Exception as exc:  # a corrupt message
                    raise SourceError(
                        str(p), f"odometry message at {t_ns * 1e-9:.6f} s: {exc}"
                    ) from None
                pos, q = msg.pose.pose.position, msg.pose.pose.orientation
                yaw = math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))
                rows.append((_stamp(msg, t_ns), pos.x, pos.y, yaw))
        finally:
            reader.close()
        stamp, x, y, heading = (np.array(c, dtype=float) for c in zip(*rows)) if rows else [[]] * 4
    stamp = np.asarray(stamp, dtype=float)
    if len(stamp) < 2:
        raise SourceError(str(p), f"{len(stamp)} odometry samples: at least two are needed")
    order = np.argsort(stamp, kind="stable")
    keep = np.concatenate([[True], np.diff(stamp[order]) > 0])
    order = order[keep]
    return Odometry(
        stamp[order], np.asarray(x)[order], np.asarray(y)[order], np.asarray(heading)[order]
    )


def _read_csv(path: Path):
    """The four columns of an odometry CSV, heading converted to radians."""
    try:
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError) as exc:
        raise SourceError(str(path), f"cannot read: {exc}") from None
    rows = [r for r in rows if r and any(c.strip() for c in r)]
    header = tuple(c.strip().lower() for c in rows[0]) if rows else ()
    if header != CSV_HEADER:
        raise SourceError(
            str(path),
            f"line 1 must be the header {','.join(CSV_HEADER)} (seconds, metres, metres, "
            f"degrees), got {','.join(header) or 'nothing'}",
        )
    values = []
    for line, row in enumerate(rows[1:], start=2):
        try:
            nums = [float(c) for c in row]
        except ValueError:
            nums = []
        if len(nums) != 4 or not all(math.isfinite(v) for v in nums):
            raise SourceError(str(path), f"line {line}: expected four numbers, got {row!r}")
        values.append(nums)
    if not values:
        return [], [], [], []
    arr = np.array(values)
    if np.any(np.diff(arr[:, 0]) <= 0):
        line = int(np.flatnonzero(np.diff(arr[:, 0]) <= 0)[0]) + 3
        raise SourceError(str(path), f"line {line}: stamps must increase")
    return arr[:, 0], arr[:, 1], arr[:, 2], np.radians(arr[:, 3])


BAG_FORMATS = ("mcap", "rosbag2", "rosbag1")
"""What :class:`BagWriter` writes: a ROS 2 bag folder with MCAP or sqlite3 storage, or a ROS 1
``.bag`` file."""


def _remove_tree(folder: Path) -> None:
    """Remove ``folder`` and what it holds, if it is there (a bag being written: a few files,
    no links), without importing ``shutil`` at start-up."""
    if not folder.is_dir():
        return
    for root, folders, files in os.walk(folder, topdown=False):
        for name in files:
            with contextlib.suppress(OSError):
                os.unlink(os.path.join(root, name))
        for name in folders:
            with contextlib.suppress(OSError):
                os.rmdir(os.path.join(root, name))
    with contextlib.suppress(OSError):
        os.rmdir(folder)


class BagWriter:
    """A new bag to write messages into, through ``rosbags``; a context manager.

    The bag is written beside ``path`` under a hidden name (``.NAME.partial``) and moved to
    ``path`` when it is closed; a ``with`` block left by an exception (Ctrl-C included)
    removes it, so that ``path`` holds a whole bag or nothing.

    Parameters
    ----------
    path : str or path
        Must not exist. ``"rosbag1"`` writes this file (named ``*.bag``); ``"mcap"`` writes one
        MCAP file when the name ends ``.mcap``, otherwise a ROS 2 bag folder of this name;
        ``"rosbag2"`` a ROS 2 bag folder with sqlite3 storage (readers open the folder).
    format : {"mcap", "rosbag2", "rosbag1"} or None
        None: ``"rosbag1"`` for a path ending ``.bag``, otherwise ``"mcap"``.

    Examples
    --------
    ``with BagWriter("run") as bag: bag.write("/pose", stamp, bag.new("geometry_msgs/msg/..."))``
    """

    def __init__(self, path: str | os.PathLike, format: str | None = None) -> None:
        try:
            from rosbags.rosbag1 import Writer as Writer1
            from rosbags.rosbag2 import StoragePlugin
            from rosbags.rosbag2 import Writer as Writer2
            from rosbags.typesys import Stores, get_typestore
        except ImportError:
            raise SourceError(
                os.fspath(path), "writing bags needs rosbags: pip install 'vislandmark[ros]'"
            ) from None
        self.path = Path(path)
        if format is None:
            format = "rosbag1" if self.path.suffix.lower() == ".bag" else "mcap"
        if format not in BAG_FORMATS:
            raise ValueError(f"The parameter `format` must be one of {BAG_FORMATS}, got {format!r}")
        if os.path.lexists(self.path):
            raise SourceError(str(self.path), "already exists: a bag is written only as new")
        self.format = format
        self._single = format == "mcap" and self.path.suffix.lower() == ".mcap"
        self._staging = self.path.with_name(f".{self.path.name}.partial")
        inner = self._staging / (self.path.stem if self._single else self.path.name)
        try:
            _remove_tree(self._staging)
            self._staging.mkdir()
        except OSError as exc:
            raise SourceError(str(self.path), f"cannot write the bag: {exc}") from None
        self._written = inner
        if format == "rosbag1":
            self.typestore = get_typestore(Stores.ROS1_NOETIC)
            self._writer = Writer1(inner)
            self._serialize = self.typestore.serialize_ros1
        else:
            self.typestore = get_typestore(Stores.LATEST)
            plugin = StoragePlugin.MCAP if format == "mcap" else StoragePlugin.SQLITE3
            self._writer = Writer2(inner, version=9, storage_plugin=plugin)
            self._serialize = self.typestore.serialize_cdr
        self._connections: dict[str, object] = {}
        try:
            self._writer.open()
        except Exception as exc:  # rosbags writer errors and OSError
            self._discard()
            raise SourceError(str(self.path), f"cannot write the bag: {exc}") from None

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, kind, value, traceback) -> None:
        if kind is None:
            self.close()
        else:
            self._discard()

    def close(self) -> None:
        """Finish the bag (its index and metadata) and move it to :attr:`path`."""
        if self._writer is None:
            return
        try:
            self._writer.close()
            self._writer = None
            written = self._written
            if self._single:
                (written,) = written.glob("*.mcap")
            if os.path.lexists(self.path):
                raise SourceError(str(self.path), "appeared while the bag was written; kept it")
            os.replace(written, self.path)
        finally:
            self._discard()

    def _discard(self) -> None:
        """Stop writing and remove what was written under the hidden name."""
        writer, self._writer = self._writer, None
        if writer is not None:
            with contextlib.suppress(Exception):
                writer.close()
        _remove_tree(self._staging)

    def type(self, msgtype: str):
        """The message class of ``msgtype`` (``"sensor_msgs/msg/Image"``)."""
        return self.typestore.types[msgtype]

    def header(self, stamp: float, frame_id: str):
        """A ``std_msgs/Header`` at ``stamp`` seconds."""
        sec = math.floor(stamp)
        nsec = min(int(round((stamp - sec) * 1e9)), 999_999_999)
        time = self.type("builtin_interfaces/msg/Time")(sec=int(sec), nanosec=nsec)
        fields = self.type("std_msgs/msg/Header").__dataclass_fields__
        if "seq" in fields:
            return self.type("std_msgs/msg/Header")(seq=0, stamp=time, frame_id=frame_id)
        return self.type("std_msgs/msg/Header")(stamp=time, frame_id=frame_id)

    def write(self, topic: str, stamp: float, msg) -> None:
        """Write ``msg`` on ``topic`` at ``stamp`` seconds (the bag's record time)."""
        conn = self._connections.get(topic)
        if conn is None:
            conn = self._writer.add_connection(topic, msg.__msgtype__, typestore=self.typestore)
            self._connections[topic] = conn
        self._writer.write(conn, int(round(stamp * 1e9)), self._serialize(msg, msg.__msgtype__))
