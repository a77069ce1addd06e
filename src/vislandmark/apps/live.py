"""The live view: a drive's frames, detections, poses and map served to Foxglove as it runs.

:class:`LiveView` serves Foxglove's own schemas over its WebSocket protocol
(``foxglove.sdk.v1``, through ``foxglove-sdk``, the ``live`` extra) and, when asked, writes
the same channels as a Foxglove MCAP file. It is fed by the hooks of :func:`~vislandmark.apps.
track.track` (``on_record``) and :func:`~vislandmark.apps.watching.watch` (``on_frame``), so
that it sees what the tracker sees, frame by frame.

The channels (README, "Live view"; docs/formats.md, "The live view's channels"):

============================ ========================= =================================
topic                        schema                    what
============================ ========================= =================================
``/camera/image``            foxglove.CompressedImage  the frame, JPEG, ``image_rate``/s
``/camera/annotations``      foxglove.ImageAnnotations its detections, with each image
``/vislandmark/pose``        foxglove.PoseInFrame      the claimed pose
``/vislandmark/odometry``    foxglove.Odometry         the pose with its covariance
``/vislandmark/hypotheses``  foxglove.PosesInFrame     the poses while none is claimed
``/vislandmark/uncertainty`` foxglove.SceneUpdate      99 % ellipse, protection radius
``/vislandmark/marks``       foxglove.SceneUpdate      the marks, by when last used
``/vislandmark/path``        foxglove.SceneUpdate      the claimed positions so far
``/tf``                      foxglove.FrameTransform   ``map -> base_link``
``/vislandmark/state``       foxglove.Log              the tracker's state as text
============================ ========================= =================================

Without a map (:func:`watch`), only the image, its annotations and the state are served.

Nothing is built for a channel no client subscribes to (and that no recording takes): with no
client connected and no recording, a frame costs the view a few microseconds.
"""

from __future__ import annotations

import math
import os
import socket
import time
from collections.abc import Callable
from pathlib import Path

from .._validate import check_type
from ..pose import MarkMap
from ..sources.frames import CapturedFrame, SourceError
from ..tracking import TrackRecord

INSTALL_HINT = (
    "the live view needs foxglove-sdk, which is not installed: pip install 'vislandmark[live]'"
)
"""What is said when the ``live`` extra is missing."""

try:
    import foxglove
    from foxglove import channels as fc
    from foxglove.mcap import MCAPWriteOptions
except ImportError as exc:  # the extra is optional; the one line says how to have it
    raise ImportError(INSTALL_HINT) from exc

from . import live_messages as lm  # noqa: E402 (needs foxglove, imported above)

__all__ = [
    "DEFAULT_HOST",
    "DEFAULT_PORT",
    "DRAIN_S",
    "IMAGE_RATE",
    "INSTALL_HINT",
    "PROTOCOL",
    "TOPICS",
    "LiveView",
]

DEFAULT_HOST = "127.0.0.1"
"""Where the view is served unless told otherwise: this machine only."""

DEFAULT_PORT = 8765
"""Foxglove's usual port."""

IMAGE_RATE = 10.0
"""Images per second at most, by default."""

DRAIN_S = 0.2
"""Seconds the server is given at the end to send its clients the last messages."""

PROTOCOL = "foxglove.sdk.v1"
"""The WebSocket subprotocol the server speaks."""

TOPICS = {
    "image": ("/camera/image", fc.CompressedImageChannel),
    "annotations": ("/camera/annotations", fc.ImageAnnotationsChannel),
    "state": ("/vislandmark/state", fc.LogChannel),
    "pose": ("/vislandmark/pose", fc.PoseInFrameChannel),
    "odometry": ("/vislandmark/odometry", fc.OdometryChannel),
    "hypotheses": ("/vislandmark/hypotheses", fc.PosesInFrameChannel),
    "uncertainty": ("/vislandmark/uncertainty", fc.SceneUpdateChannel),
    "marks": ("/vislandmark/marks", fc.SceneUpdateChannel),
    "path": ("/vislandmark/path", fc.SceneUpdateChannel),
    "tf": ("/tf", fc.FrameTransformChannel),
}
"""Channel -> (topic, Foxglove channel class); the first three are served without a map."""

_FRAME_CHANNELS = ("image", "annotations", "state")


class LiveView:
    """A Foxglove view of a drive, served live and/or written as a Foxglove MCAP.

    Parameters
    ----------
    mark_map : MarkMap, optional
        The map the tracker uses: its marks, the pose channels and the path are served. Without
        one, only the frames, their detections and the state (a :func:`watch`).
    serve : (str, int) or None, keyword only
        Host and port of the WebSocket server (port 0: any free port, then :attr:`port`);
        None serves nothing. Default ``("127.0.0.1", 8765)``.
    record : str or path, optional, keyword only
        A new ``.mcap`` file that receives every channel (Foxglove schemas, protobuf
        encoded, chunks uncompressed; not a ROS 2 bag).
    image_rate : float, keyword only
        Images (and their annotations, the marks and the path) per second at most, > 0: per
        second of the frames' stamps, and while a client watches the image also per second
        of the wall clock, so that a fast run is not slowed by its view.
    name : str, keyword only
        The server's name, as Foxglove shows it.
    clock : callable, keyword only
        The wall clock of the rate cap, seconds.

    Raises
    ------
    ValueError
        ``image_rate`` not a number > 0; ``serve`` not a host and a port 0-65535.
    SourceError
        ``record`` not a new ``.mcap`` file that can be written.
    OSError
        The server cannot listen on ``serve`` (the port taken, the host not this
        machine's).

    Notes
    -----
    Use it as a context manager, or call :meth:`close`: the server stops (its clients see the
    connection close) and the recording is finished.
    """

    def __init__(
        self,
        mark_map: MarkMap | None = None,
        *,
        serve: tuple[str, int] | None = (DEFAULT_HOST, DEFAULT_PORT),
        record: str | os.PathLike | None = None,
        image_rate: float = IMAGE_RATE,
        name: str = "vislandmark",
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        check_type(mark_map, "mark_map", MarkMap, optional=True)
        rate_ok = isinstance(image_rate, (int, float)) and not isinstance(image_rate, bool)
        if not rate_ok or not math.isfinite(image_rate) or image_rate <= 0:
            raise ValueError(
                f"The parameter `image_rate` must be a number > 0 (images per second), got "
                f"{image_rate!r}"
            )
        self.mark_map = mark_map
        self.interval = 1.0 / float(image_rate)
        self._clock = clock
        self._last_image: tuple[float, float] | None = None
        self._last_seen: dict[str, float] = {}
        self._path: list[tuple[float, float]] = []
        self._server = self._writer = None
        self._watchers = _Watchers(TOPICS["image"][0])
        self._context = foxglove.Context()
        names = TOPICS if mark_map is not None else _FRAME_CHANNELS
        self._channels = {
            key: TOPICS[key][1](TOPICS[key][0], context=self._context) for key in names
        }
        self.record_path = None if record is None else _new_mcap(record)
        try:
            if self.record_path is not None:
                self._writer = _open_mcap(self.record_path, self._context)
            if serve is not None:
                self._server = _start_server(serve, name, self._context, self._watchers)
        except BaseException:
            self.close()
            raise
        self.host = None if serve is None else serve[0]

    @property
    def port(self) -> int | None:
        """The port served on, or None when not serving."""
        return None if self._server is None else self._server.port

    @property
    def url(self) -> str | None:
        """``ws://HOST:PORT``, what Foxglove's Open connection takes, or None."""
        if self._server is None:
            return None
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"ws://{host}:{self.port}"

    @property
    def subscribed(self) -> set[str]:
        """The topics that at least one client subscribes to now."""
        # a copy first: the server's thread updates the counts
        return {topic for topic, n in list(self._watchers.counts.items()) if n > 0}

    @property
    def topics(self) -> dict[str, str]:
        """Topic -> Foxglove schema name of every channel served."""
        return {ch.topic(): ch.schema_name() for ch in self._channels.values()}

    def __enter__(self) -> LiveView:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Stop the server (its clients see the connection close) and finish the recording.
        With clients subscribed, the server is given :data:`DRAIN_S` to send them what was
        logged last; it has stopped listening when this returns. Closing again does
        nothing."""
        server, self._server = self._server, None
        writer, self._writer = self._writer, None
        try:
            if server is not None:
                if self.subscribed:
                    time.sleep(DRAIN_S)
                port = server.port
                server.stop()
                _wait_until_closed(self.host, port)
        finally:
            if writer is not None:
                writer.close()

    def _wants(self, key: str) -> bool:
        channel = self._channels.get(key)
        return channel is not None and channel.has_sinks()

    def _log(self, key: str, message, ns: int) -> None:
        self._channels[key].log(message, log_time=ns)

    def _image_due(self, stamp: float) -> bool:
        """Whether the frame stamped ``stamp`` takes the image's turn (:attr:`interval`)."""
        now = self._clock()
        if self._last_image is not None:
            last_stamp, last_wall = self._last_image
            if 0.0 <= stamp - last_stamp < self.interval:
                return False
            if self._watchers.image and now - last_wall < self.interval:
                return False
        self._last_image = (stamp, now)
        return True

    def _frame(self, frame: CapturedFrame, due: bool, detections, kinds, labels, ts, ns):
        """The image and its annotations, when it is their turn and someone takes them."""
        if not due:
            return
        if self._wants("image"):
            self._log("image", lm.image_message(frame, ts), ns)
        if self._wants("annotations"):
            self._log("annotations", lm.annotations_message(detections, kinds, labels, ts), ns)

    def on_frame(self, frame: CapturedFrame, recognition=None) -> None:
        """The hook of :func:`watch`: the frame, and its detections when it was recognised
        (green, or orange in conflict with another target's)."""
        ts, ns = lm.timestamp(frame.timestamp)
        due = self._image_due(frame.timestamp)
        found = () if recognition is None else recognition.detections
        kinds = ["conflict" if d.conflicts else "found" for d in found]
        self._frame(frame, due, found, kinds, [d.target for d in found], ts, ns)
        if recognition is not None and self._wants("state"):
            self._log("state", lm.recognition_log(frame, found, ts), ns)

    def on_record(self, record: TrackRecord, frame: CapturedFrame) -> None:
        """The hook of :func:`track`: the frame with its detections, the pose, the hypotheses,
        the marks and the path, and the state.

        Raises
        ------
        ValueError
            The view has no map.
        """
        if self.mark_map is None:
            raise ValueError("LiveView.on_record needs the view's mark_map, and it has none")
        stamp = record.stamp
        ts, ns = lm.timestamp(stamp)
        pose = record.pose
        self._remember(record)
        due = self._image_due(stamp)
        kinds, labels = lm.detection_kinds(record), lm.record_labels(record)
        self._frame(frame, due, record.detections, kinds, labels, ts, ns)
        if pose is not None:
            if self._wants("pose"):
                self._log("pose", lm.pose_message(pose, ts), ns)
            if self._wants("odometry"):
                self._log("odometry", lm.odometry_message(pose, ts), ns)
            if self._wants("tf"):
                self._log("tf", lm.transform_message(pose, ts), ns)
        if self._wants("hypotheses"):
            self._log("hypotheses", lm.hypotheses_message(record, ts), ns)
        if self._wants("uncertainty"):
            self._log("uncertainty", lm.uncertainty_message(record, ts), ns)
        if due and self._wants("marks"):
            self._log("marks", lm.marks_message(self.mark_map, self._last_seen, stamp, ts), ns)
        if due and self._wants("path"):
            self._log("path", lm.path_message(self._path, ts), ns)
        if self._wants("state"):
            self._log("state", lm.record_log(record, ts), ns)

    def _remember(self, record: TrackRecord) -> None:
        """The marks the claimed pose used, when; its position on the path."""
        if record.pose is None:
            return
        for mark in record.marks:
            if mark is not None:
                self._last_seen[mark.id] = record.stamp
        x, y = record.pose.x, record.pose.y
        if not self._path or math.dist(self._path[-1], (x, y)) >= lm.PATH_STEP_M:
            self._path.append((x, y))


class _Watchers:
    """The server's listener: how many clients subscribe to each topic now."""

    def __init__(self, image_topic: str) -> None:
        self.image_topic = image_topic
        self.counts: dict[str, int] = {}

    @property
    def image(self) -> bool:
        """Whether a client watches the image."""
        return self.counts.get(self.image_topic, 0) > 0

    def on_subscribe(self, client, channel) -> None:
        self.counts[channel.topic] = self.counts.get(channel.topic, 0) + 1

    def on_unsubscribe(self, client, channel) -> None:
        self.counts[channel.topic] = max(self.counts.get(channel.topic, 0) - 1, 0)


def _wait_until_closed(host: str, port: int, timeout: float = 1.0) -> None:
    """Return once nothing listens on ``(host, port)`` any more (the server stops in its own
    thread), or after ``timeout`` seconds."""
    end = time.monotonic() + timeout
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    while time.monotonic() < end:
        with socket.socket(family, socket.SOCK_STREAM) as probe:
            probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                probe.bind((host, port))
                return
            except OSError:
                pass
        time.sleep(0.002)


def _new_mcap(path: str | os.PathLike) -> Path:
    """``path`` checked as a new ``.mcap`` file in an existing folder."""
    path = Path(path)
    if path.suffix.lower() != ".mcap":
        raise SourceError(str(path), "a live recording is a Foxglove MCAP file, NAME.mcap")
    if path.exists():
        raise SourceError(str(path), "already exists: a recording is written only as new")
    if not path.parent.is_dir():
        raise SourceError(str(path), f"there is no folder {path.parent} to write it in")
    return path


def _open_mcap(path: Path, context):
    """The Foxglove MCAP writer of ``path``, or SourceError naming it and the cause."""
    try:
        options = MCAPWriteOptions(compression=None)
        return foxglove.open_mcap(path, context=context, writer_options=options)
    except Exception as exc:  # the SDK raises its own error type for a file that fails
        raise SourceError(str(path), f"cannot be written: {exc}") from None


def _start_server(serve: tuple[str, int], name: str, context, listener):
    """The WebSocket server on ``serve``, or OSError saying why it cannot listen there."""
    host, port = serve
    if not isinstance(host, str) or not host:
        raise ValueError(f"The parameter `serve` must be (host, port), got {serve!r}")
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise ValueError(f"The parameter `serve` needs a port 0-65535, got {port!r}")
    try:
        return foxglove.start_server(
            name=name, host=host, port=port, context=context, server_listener=listener
        )
    except Exception as exc:  # the SDK raises its own error type for a socket that fails
        shown = f"[{host}]" if ":" in host else host
        raise OSError(f"cannot serve the live view on {shown}:{port}: {exc}") from None
