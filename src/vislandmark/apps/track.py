"""A pose for every frame of a recorded drive: recognition, then the tracker.

:func:`track` runs each frame through the recognizer and hands its detections to one
:class:`~vislandmark.tracking.Tracker` (thesis App. A and §7.2): the odometry moves its pose
hypotheses between frames, each frame's detections are associated with the map jointly, and a
pose is claimed only while one hypothesis holds nearly all the weight (see
:mod:`vislandmark.tracking.tracker`). Where repeated marks leave several poses possible, the record
says ``"ambiguous"`` and lists them.

:func:`write_track` writes the records as a bag: ``geometry_msgs/PoseWithCovarianceStamped`` on
``/vislandmark/pose`` and one ``visualization_msgs/ImageMarker`` per detection on
``/vislandmark/detections``, stamped like the frames.
"""

from __future__ import annotations

import dataclasses
import math
import os
import warnings
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

import numpy as np

from .._validate import check_type
from ..pose import DEFAULT_GATE, DEFAULT_SIGMA, Camera, MarkMap, Pose
from ..recognition import Recognizer
from ..sources import MAX_PIXELS, CapturedFrame, open_source
from ..sources.bags import BagWriter, read_odometry
from ..targets import builtin_targets, load_target
from ..tracking import AssociationModel, Odometry, Tracker, TrackRecord
from ..tracking.integrity import DEFAULT_RISK, covering_covariance
from ..tracking.sightings import target_sizes

__all__ = [
    "DETECTIONS_TOPIC",
    "POSE_TOPIC",
    "TrackRecord",
    "fitted_frames",
    "map_recognizer",
    "map_targets",
    "track",
    "write_track",
]

POSE_TOPIC = "/vislandmark/pose"
"""Topic of :func:`write_track`'s poses."""

DETECTIONS_TOPIC = "/vislandmark/detections"
"""Topic of :func:`write_track`'s detections."""


def map_targets(mark_map: MarkMap, targets=None, *, folder=None) -> list:
    """The targets a map's marks use: by name from ``targets`` (default the built-in ones), or,
    for a mark whose ``target`` is a target file (``my-outlet.yaml``, relative to ``folder``,
    the map file's folder), loaded from it under that name, which its detections then carry.

    Raises
    ------
    ValueError
        A mark's target is none of ``targets`` nor a readable target file; the message names
        the mark, its target and the known targets.
    """
    known = list(builtin_targets() if targets is None else targets)
    by_name = {t.name: t for t in known}
    for m in mark_map.marks:
        if m.target in by_name:
            continue
        if m.target.endswith((".yaml", ".yml")):
            path = Path(folder or ".") / m.target
            by_name[m.target] = dataclasses.replace(load_target(path), name=m.target)
            continue
        raise ValueError(
            f"map mark {m.id!r} uses target {m.target!r}, which no target defines (known: "
            f"{', '.join(sorted(by_name))}); give its target file with --target"
        )
    wanted = {m.target for m in mark_map.marks}
    return [t for name, t in by_name.items() if name in wanted]


def map_recognizer(mark_map: MarkMap, camera: Camera, targets=None) -> Recognizer:
    """The recognizer of the targets a map's marks use (:func:`map_targets`), for the pixels'
    aspect of ``camera``."""
    return Recognizer(map_targets(mark_map, targets), pixel_aspect=camera.fy / camera.fx)


def fitted_frames(
    frames, camera: Camera, *, topic: str | None, max_pixels: int, note, camera_name=None
) -> Iterator[tuple[CapturedFrame, Camera]]:
    """Each frame of ``frames`` (a source as it is; a path opened, ``topic`` its image topic,
    frames larger than ``max_pixels`` pixels refused) with ``camera`` for its size: itself, or
    scaled to a frame of another resolution and the same aspect ratio (said through ``note``
    at each change of size). ``camera_name`` is what the messages call the camera.

    Raises
    ------
    ValueError
        A frame of another aspect ratio than the camera's.
    """
    if isinstance(frames, (str, os.PathLike)):
        frames = open_source(frames, topic=topic, max_pixels=max_pixels)
    what = camera_name or f"the camera ({camera.name or 'unnamed'})"
    fitted = camera
    for frame in frames:
        if frame.image.shape != (fitted.height, fitted.width):
            height, width = frame.image.shape
            scaled = camera.for_frame(width, height, source=what)
            if scaled is not camera:
                note(
                    f"{what} is calibrated for {camera.width}x{camera.height} pixels; frame "
                    f"{frame.index} is {width}x{height}, the same aspect ratio: using it "
                    f"scaled by {width / camera.width:g}"
                )
            fitted = scaled
        yield frame, fitted


def track(
    frames,
    mark_map: MarkMap,
    *,
    camera: Camera | None = None,
    recognizer: Recognizer | None = None,
    odometry: Odometry | str | os.PathLike | None = None,
    prior: Pose | None = None,
    sigma: float = DEFAULT_SIGMA,
    gate: float = DEFAULT_GATE,
    topic: str | None = None,
    max_pixels: int = MAX_PIXELS,
    on_note: Callable[[str], None] | None = None,
    camera_name: str | None = None,
    on_record: Callable[[TrackRecord, CapturedFrame], None] | None = None,
    ranges: bool = False,
    **tracker_options,
) -> Iterator[TrackRecord]:
    """Track the vehicle through a sequence of frames: one :class:`TrackRecord` per frame.

    Parameters
    ----------
    frames : iterable of CapturedFrame, or str or path
        A source (:class:`~vislandmark.sources.bags.BagSource`, :func:`~vislandmark.sources.
        open_source`), or a bag, video, folder or pattern to open.
    mark_map : MarkMap
    camera : Camera, keyword only
        Default :meth:`Camera.thesis`. Frames of another size with its aspect ratio are used
        through :meth:`Camera.scaled` (said once through ``on_note``), of another aspect
        refused. With its ``mount_height``, the marks' heights tell them apart.
    recognizer : Recognizer, keyword only
        Default :func:`map_recognizer`: the built-in targets the map uses.
    odometry : Odometry, str or path, keyword only
        Odometry poses (:func:`~vislandmark.sources.bags.read_odometry`, or a file it reads).
    prior : Pose, keyword only
        Start pose and covariance; without it the tracker starts from the data.
    sigma, gate : float, keyword only
        Bearing noise, radians (:data:`~vislandmark.pose.DEFAULT_SIGMA`), and the association
        gate, chi-square for one degree of freedom (a ``model`` overrides both).
    topic : str, keyword only
        The image topic when ``frames`` names a bag.
    max_pixels : int, keyword only
        When ``frames`` names a source: images declaring more pixels are dropped undecoded.
    on_note : callable, keyword only
        Called with a line when the camera is rescaled to the frames (:func:`warnings.warn`).
    camera_name : str, keyword only
        What messages call the camera (its file); default ``the camera (NAME)``.
    on_record : callable, keyword only
        Called with each record and its frame before the record is yielded (a live view).
    ranges : bool, keyword only
        Measure each detection's range from its target's ``size`` (the tracker's ``sizes``).
    **tracker_options
        The rest of :class:`~vislandmark.tracking.Tracker`'s keywords: ``model``, ``noise``,
        ``adaptive``, ``confidence``, ``integrity_risk``, ``listed``, ...

    Yields
    ------
    TrackRecord
        ``pose`` is None while no pose is claimed (``state`` says why).

    Raises
    ------
    ValueError
        A frame of another aspect ratio than the camera's; a map target not recognised.
    """
    check_type(mark_map, "mark_map", MarkMap)
    camera = Camera.thesis() if camera is None else check_type(camera, "camera", Camera)
    recognizer = map_recognizer(mark_map, camera) if recognizer is None else recognizer
    tracker_options.setdefault("model", AssociationModel(sigma=sigma, gate=gate))
    tracker_options.setdefault("sizes", target_sizes(recognizer.targets) if ranges else None)
    tracker = _tracker(mark_map, camera, recognizer, odometry, prior, tracker_options)
    note = on_note if on_note is not None else (lambda m: warnings.warn(m, stacklevel=4))
    for frame, fitted in fitted_frames(
        frames, camera, topic=topic, max_pixels=max_pixels, note=note, camera_name=camera_name
    ):
        detections = recognizer.recognize(frame.image).detections
        record = tracker.step(detections, frame.timestamp, frame=frame.index, camera=fitted)
        if on_record is not None:
            on_record(record, frame)
        yield record


def _tracker(mark_map, camera, recognizer, odometry, prior, options) -> Tracker:
    """The tracker of :func:`track`: the odometry read where it names a file, the
    recognizer's targets the recognised ones."""
    if isinstance(odometry, (str, os.PathLike)):
        odometry = read_odometry(odometry)
    names = getattr(recognizer, "targets", None)
    recognized = [t.name for t in names] if names is not None else None
    return Tracker(
        mark_map, camera, odometry=odometry, prior=prior, recognized=recognized, **options
    )


def write_track(
    records: Iterable[TrackRecord],
    path: str | os.PathLike,
    format: str | None = None,
    *,
    frame_id: str = "map",
    camera_frame: str = "camera",
    integrity_risk: float = DEFAULT_RISK,
) -> int:
    """Write tracked poses and detections as a bag for rviz2 or Foxglove to replay.

    ``/vislandmark/pose``: ``geometry_msgs/PoseWithCovarianceStamped`` in ``frame_id`` (z 0,
    yaw quaternion; covariance of x, y and yaw, m^2, m rad, rad^2, in the 6 x 6 row-major layout),
    one per record with a pose; where the record has a protection radius, the position's
    covariance is widened until its circle of probability 1 - ``integrity_risk`` holds it
    (:func:`~vislandmark.tracking.integrity.covering_covariance`). ``/vislandmark/detections``:
    one ``visualization_msgs/ImageMarker`` per detection in ``camera_frame``, a CIRCLE at its
    centre (pixels) of the box's half-width, ``ns`` ``"used"`` (green) or ``"unused"`` (red),
    ``id`` the detection's index, lasting 0.1 s. Both stamped with the frame's stamp.

    Parameters
    ----------
    records : iterable of TrackRecord
    path : str or path
        What to create, new: ``NAME.bag`` a ROS 1 bag file; ``NAME.mcap`` one MCAP file (ROS 2
        messages, as ``ros2 bag play NAME.mcap`` and Foxglove read it); any other name a ROS 2
        bag folder (:class:`~vislandmark.sources.bags.BagWriter`: MCAP storage, or sqlite3
        with ``format="rosbag2"``). Written whole or not at all: records that end in an
        exception (Ctrl-C included) leave no bag.
    format : {"mcap", "rosbag2", "rosbag1"} or None
        None: from the name.
    integrity_risk : float, keyword only
        The risk the records' protection radii were computed for (the tracker's).

    Returns
    -------
    int
        Poses written.
    """
    return _write_track(records, Path(path), format, frame_id, camera_frame, integrity_risk)


def _write_track(records, path, format, frame_id, camera_frame, integrity_risk) -> int:
    count = 0
    with BagWriter(path, format) as bag:
        t = {
            k: bag.type(f"{k}")
            for k in (
                "geometry_msgs/msg/PoseWithCovarianceStamped",
                "geometry_msgs/msg/PoseWithCovariance",
                "geometry_msgs/msg/Pose",
                "geometry_msgs/msg/Point",
                "geometry_msgs/msg/Quaternion",
                "visualization_msgs/msg/ImageMarker",
                "std_msgs/msg/ColorRGBA",
                "builtin_interfaces/msg/Duration",
            )
        }
        green = t["std_msgs/msg/ColorRGBA"](r=0.1, g=0.9, b=0.2, a=1.0)
        red = t["std_msgs/msg/ColorRGBA"](r=0.9, g=0.1, b=0.1, a=1.0)
        clear = t["std_msgs/msg/ColorRGBA"](r=0.0, g=0.0, b=0.0, a=0.0)
        dur = t["builtin_interfaces/msg/Duration"]
        life = (
            dur(sec=0, nanosec=100_000_000)
            if "nanosec" in dur.__dataclass_fields__
            else dur(sec=0, nsec=100_000_000)
        )
        for rec in records:
            if rec.pose is not None:
                p = rec.pose
                cov = np.zeros((6, 6))
                idx = [0, 1, 5]
                cov[np.ix_(idx, idx)] = (
                    p.covariance
                    if rec.protection_m is None
                    else covering_covariance(p.covariance, rec.protection_m, integrity_risk)
                )
                msg = t["geometry_msgs/msg/PoseWithCovarianceStamped"](
                    header=bag.header(rec.stamp, frame_id),
                    pose=t["geometry_msgs/msg/PoseWithCovariance"](
                        pose=t["geometry_msgs/msg/Pose"](
                            position=t["geometry_msgs/msg/Point"](x=p.x, y=p.y, z=0.0),
                            orientation=t["geometry_msgs/msg/Quaternion"](
                                x=0.0, y=0.0, z=math.sin(p.heading / 2), w=math.cos(p.heading / 2)
                            ),
                        ),
                        covariance=cov.reshape(-1),
                    ),
                )
                bag.write(POSE_TOPIC, rec.stamp, msg)
                count += 1
            for i, d in enumerate(rec.detections):
                used = rec.marks[i] is not None
                x0, _, x1, _ = d.box
                marker = t["visualization_msgs/msg/ImageMarker"](
                    header=bag.header(rec.stamp, camera_frame),
                    ns="used" if used else "unused",
                    id=i,
                    type=0,
                    action=0,
                    position=t["geometry_msgs/msg/Point"](
                        x=float(d.center[0]), y=float(d.center[1]), z=0.0
                    ),
                    scale=max(float(x1 - x0) / 2, 2.0),
                    outline_color=green if used else red,
                    filled=0,
                    fill_color=clear,
                    lifetime=life,
                    points=[],
                    outline_colors=[],
                )
                bag.write(DETECTIONS_TOPIC, rec.stamp, marker)
    return count
