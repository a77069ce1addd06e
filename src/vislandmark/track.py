"""A pose for every frame of a recorded drive: recognition, association, resection and odometry.

:func:`track` runs each frame through the recognizer, turns the detections into bearings, and
keeps one :class:`~vislandmark.pose.PoseFilter` over the drive (thesis App. A and §7.2):

1. Before the filter has started, a frame whose ``start_marks`` (four) marks
   :func:`~vislandmark.pose.locate` resolves without a prior starts it (or ``prior`` does).
2. Between frames the filter is predicted by the odometry's increment (interpolated at the
   frames' stamps); without odometry it stands still and its covariance grows with time.
3. Each frame's detections are associated with the map from the predicted pose
   (:func:`~vislandmark.pose.associate`), each bearing is gated, and the frame's bearings take
   one joint, iterated update (:meth:`~vislandmark.pose.PoseFilter.update_many`): one or two
   marks are enough to carry the pose.
4. When three or more detections are seen and the filter refuses most, or associates none,
   :func:`~vislandmark.pose.resect` (from the frame alone) re-anchors it.

The filter learns the odometry's errors: with odometry it carries its heading drift (radians
per metre driven, the error of a wheel-diameter difference; prior :data:`BIAS_STD`, 5°/m) and
its distance scale (prior :data:`SCALE_STD`, 5 %) as states, which the innovations' *mean*
moves, so that a steady drift or a wrong wheel size is taken off the odometry instead of the
pose lagging behind it; a re-anchoring resection replaces the pose and keeps them. Motion
noise also adapts to the odometry: the squared normalised innovations (NIS, expected 1) are
averaged over the last frames, and the filter's ``slip``, ``turn_slip`` and ``drift`` are scaled
by a factor that grows while the average NIS is above 1 and shrinks while it is below, so
odometry worse than the defaults widens the filter instead of letting it lag.

:func:`write_track` writes the records as a bag: ``geometry_msgs/PoseWithCovarianceStamped`` on
``/vislandmark/pose`` and one ``visualization_msgs/ImageMarker`` per detection on
``/vislandmark/detections``, stamped like the frames.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass

import numpy as np

from .pose import (
    DEFAULT_GATE,
    DEFAULT_SIGMA,
    Camera,
    DegenerateGeometry,
    InconsistentBearings,
    MarkMap,
    Pose,
    PoseFilter,
    associate,
    locate,
    resect,
)
from .recognition import Recognizer
from .sources import MAX_PIXELS, CapturedFrame, open_source
from .sources.bags import BagWriter, Odometry, read_odometry
from .targets import builtin_targets

SLIP = 0.02
"""Base forward-distance noise of the filter, m / sqrt(m)."""

TURN_SLIP = 0.02
"""Base turn noise, rad / sqrt(rad)."""

DRIFT = math.radians(1.0)
"""Base heading noise per distance, rad / sqrt(m)."""

BIAS_STD = math.radians(5.0)
"""Prior standard deviation of the odometry's heading drift, rad / m: the filter learns it."""

BIAS_WALK = math.radians(0.5)
"""How far the odometry's heading drift may wander, rad / m per sqrt(m) driven."""

SCALE_STD = 0.05
"""Prior standard deviation of the odometry's distance scale error, fraction: learnt too."""

STILL_NOISE = (0.1, 0.1, 0.05)
"""Without odometry: the random walk of a vehicle that may move, in x, y (m / sqrt(s)) and
heading (rad / sqrt(s))."""

ADAPT_RANGE = (1.0, 400.0)
"""Bounds of the motion-noise factor (on the variances)."""

ADAPT_RATE = 0.15
"""How fast the factor follows the average NIS, per frame with a bearing."""

POSE_TOPIC = "/vislandmark/pose"
"""Topic of :func:`write_track`'s poses."""

DETECTIONS_TOPIC = "/vislandmark/detections"
"""Topic of :func:`write_track`'s detections."""


@dataclass(frozen=True)
class TrackRecord:
    """The outcome of one frame of :func:`track`.

    Attributes
    ----------
    frame : int
        The frame's index in its source.
    stamp : float
        Its stamp, seconds.
    pose : Pose or None
        None only before the filter has started.
    method : str
        ``"start"`` (the filter started here), ``"resect"`` (re-anchored by resection),
        ``"update"`` (predicted and updated by bearings), ``"predict"`` (no bearing used) or
        ``"none"`` (not started).
    detections : tuple
        The recognizer's detections, best first.
    bearings : tuple of float
        Each detection's bearing, radians.
    marks : tuple of (str or None)
        The map id each detection was used as, or None.
    reasons : tuple of str
        Per detection: empty when used, otherwise why not.
    """

    frame: int
    stamp: float
    pose: Pose | None
    method: str
    detections: tuple
    bearings: tuple[float, ...]
    marks: tuple[str | None, ...]
    reasons: tuple[str, ...]

    @property
    def used(self) -> tuple[int, ...]:
        """Indexes of the detections the pose used."""
        return tuple(i for i, m in enumerate(self.marks) if m is not None)

    def to_json(self) -> dict:
        """``{"stamp", "frame", "method", "pose", "marks", "unused"}``; ``pose`` is the object
        ``vislandmark locate --json`` prints (metres, degrees), or null."""
        detail = [
            {
                "target": d.target,
                "center": [round(float(c), 2) for c in d.center],
                "bearing_deg": round(math.degrees(b), 3),
            }
            for d, b in zip(self.detections, self.bearings)
        ]
        return {
            "stamp": round(self.stamp, 6),
            "frame": self.frame,
            "method": self.method,
            "pose": pose_json(self.pose),
            "marks": [{"id": m, **detail[i]} for i, m in enumerate(self.marks) if m is not None],
            "unused": [
                {**detail[i], "reason": r}
                for i, r in enumerate(self.reasons)
                if self.marks[i] is None
            ],
        }


def pose_json(pose: Pose | None) -> dict | None:
    """A pose as JSON: x, y (metres, 4 decimals), heading_deg (3), std of the three."""
    if pose is None:
        return None
    sx, sy, sh = pose.std
    return {
        "x": round(pose.x, 4),
        "y": round(pose.y, 4),
        "heading_deg": round(math.degrees(pose.heading), 3),
        "std": {"x": round(sx, 4), "y": round(sy, 4), "heading_deg": round(math.degrees(sh), 3)},
    }


class _Motion:
    """Odometry increments between two stamps, in the vehicle frame."""

    def __init__(self, odometry: Odometry) -> None:
        self.t = np.asarray(odometry.stamp, dtype=float)
        self.x = np.asarray(odometry.x, dtype=float)
        self.y = np.asarray(odometry.y, dtype=float)
        self.h = np.unwrap(np.asarray(odometry.heading, dtype=float))

    def between(self, t0: float, t1: float) -> tuple[float, float]:
        """(d_forward metres, d_turn radians) from t0 to t1 (clamped to the odometry's span)."""
        ts = np.array([t0, t1])
        x, y, h = (np.interp(ts, self.t, v) for v in (self.x, self.y, self.h))
        dx, dy, dturn = x[1] - x[0], y[1] - y[0], h[1] - h[0]
        mid = h[0] + dturn / 2
        return float(dx * math.cos(mid) + dy * math.sin(mid)), float(dturn)


def _frames_of(frames, topic: str | None, max_pixels: int) -> Iterable[CapturedFrame]:
    if isinstance(frames, (str, os.PathLike)):
        return open_source(frames, topic=topic, max_pixels=max_pixels)
    return frames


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
    adaptive: bool = True,
    slip: float = SLIP,
    turn_slip: float = TURN_SLIP,
    drift: float = DRIFT,
    start_marks: int = 4,
    bias_std: float = BIAS_STD,
    bias_walk: float = BIAS_WALK,
    scale_std: float = SCALE_STD,
    topic: str | None = None,
    max_pixels: int = MAX_PIXELS,
    on_note: Callable[[str], None] | None = None,
    camera_name: str | None = None,
) -> Iterator[TrackRecord]:
    """Track the vehicle through a sequence of frames: one :class:`TrackRecord` per frame.

    Parameters
    ----------
    frames : iterable of CapturedFrame, or str or path
        A source (:class:`~vislandmark.sources.bags.BagSource`, :func:`~vislandmark.sources.
        open_source`), or a bag, video, folder or pattern to open.
    mark_map : MarkMap
    camera : Camera, keyword only
        Default :meth:`Camera.thesis`. Frames of its size are used as they are; of another
        size with the same aspect ratio, through :meth:`Camera.scaled` (said once through
        ``on_note``); of another aspect ratio, refused.
    recognizer : Recognizer, keyword only
        Default: the built-in targets the map uses.
    odometry : Odometry, str or path, keyword only
        Odometry poses (:func:`~vislandmark.sources.bags.read_odometry`, or a file it reads).
    prior : Pose, keyword only
        Start pose and covariance; without it the filter starts at the first frame that
        resolves three marks.
    sigma : float, keyword only
        Bearing noise, radians (:data:`~vislandmark.pose.DEFAULT_SIGMA`).
    gate : float, keyword only
        Association and update gate, chi-square 1 dof.
    adaptive : bool, keyword only
        Scale the motion noise by the innovations (see the module's notes).
    slip, turn_slip, drift : float, keyword only
        Base motion noise of :class:`~vislandmark.pose.PoseFilter`.
    bias_std, bias_walk : float, keyword only
        The odometry's heading drift, learnt by the filter: its prior standard deviation
        (rad / m) and how far it may wander (rad / m per sqrt(m) driven); ``bias_std=0``
        leaves it out. Without odometry there is no drift to learn.
    scale_std : float, keyword only
        The odometry's distance scale error, learnt likewise: its prior standard deviation,
        fraction; 0 leaves it out.
    start_marks : int, keyword only
        Marks a resection from one frame alone needs to start or re-anchor the track, >= 3.
        Three bearings fit any pose exactly, so a false detection among three goes unseen;
        with four the residual test can catch it.
    topic : str, keyword only
        The image topic when ``frames`` names a bag.
    max_pixels : int, keyword only
        When ``frames`` names a source: images declaring more pixels are dropped undecoded.
    on_note : callable, keyword only
        Called with a one-line message when the camera is rescaled to the frames; default
        :func:`warnings.warn`.
    camera_name : str, keyword only
        What messages call the camera (its file); default ``the camera (NAME)``.

    Yields
    ------
    TrackRecord
        Once the filter has started, every record has a pose.

    Raises
    ------
    ValueError
        A frame whose aspect ratio is not the camera's.
    """
    if not isinstance(mark_map, MarkMap):
        raise TypeError(f"The parameter `mark_map` must be a MarkMap, got {mark_map!r}")
    camera = Camera.thesis() if camera is None else camera
    if not isinstance(camera, Camera):
        raise TypeError(f"The parameter `camera` must be a Camera, got {camera!r}")
    if prior is not None and not isinstance(prior, Pose):
        raise TypeError(f"The parameter `prior` must be a Pose, got {prior!r}")
    if isinstance(start_marks, bool) or not isinstance(start_marks, int) or start_marks < 3:
        raise ValueError(f"The parameter `start_marks` must be an int >= 3, got {start_marks!r}")
    if recognizer is None:
        wanted = {m.target for m in mark_map.marks}
        targets = [t for t in builtin_targets() if t.name in wanted] or builtin_targets()
        recognizer = Recognizer(targets, pixel_aspect=camera.fy / camera.fx)
    if isinstance(odometry, (str, os.PathLike)):
        odometry = read_odometry(odometry)
    motion = _Motion(odometry) if odometry is not None else None
    base = np.array([slip, turn_slip, drift], dtype=float)
    factor, nis = ADAPT_RANGE[0], 1.0

    def new_filter(pose: Pose) -> PoseFilter:
        return PoseFilter(
            pose,
            slip=slip,
            turn_slip=turn_slip,
            drift=drift,
            gate=gate,
            bias_std=bias_std if motion is not None else 0.0,
            bias_walk=bias_walk,
            scale_std=scale_std if motion is not None else 0.0,
        )

    filt: PoseFilter | None = None
    last_stamp = None
    source = _frames_of(frames, topic, max_pixels)
    given, fitted = camera, camera
    what = camera_name or f"the camera ({camera.name or 'unnamed'})"
    note = on_note if on_note is not None else (lambda m: warnings.warn(m, stacklevel=3))
    for frame in source:
        image = frame.image
        if image.shape != (camera.height, camera.width):
            height, width = image.shape
            camera = given.for_frame(width, height, source=what)
            if camera is not fitted and camera is not given:
                note(
                    f"{what} is calibrated for {given.width}x{given.height} pixels; frame "
                    f"{frame.index} is {width}x{height}, the same aspect ratio: using it "
                    f"scaled by {width / given.width:g}"
                )
            fitted = camera
        detections = tuple(recognizer.recognize(image).detections)
        if detections:
            uv = np.array([d.center for d in detections], dtype=float)
            bearings = camera.bearings(uv[:, 0], uv[:, 1])
        else:
            bearings = np.zeros(0)
        n = len(detections)
        marks: list[str | None] = [None] * n
        reasons = [""] * n
        method = "none"
        if filt is None and prior is not None:
            filt = new_filter(prior)
            method = "start"
        elif filt is not None:
            if motion is not None:
                filt.predict(*motion.between(last_stamp, frame.timestamp))
            else:
                dt = abs(frame.timestamp - last_stamp)
                filt.inflate(np.diag(np.square(STILL_NOISE)) * dt)
        last_stamp = frame.timestamp
        if filt is None:
            loc = locate(detections, camera, mark_map, sigma=sigma, gate=gate)
            if loc.pose is not None and loc.method == "resect" and loc.pose.dof >= start_marks - 3:
                filt = new_filter(loc.pose)
                method = "start"
                marks = [m.id if s == "used" else None for m, s in zip(loc.marks, loc.status)]
                reasons = list(loc.reasons)
            else:
                why = "the track has not started: " + (
                    loc.message or f"{len(loc.used)} marks resolved, {start_marks} are needed"
                )
                reasons = [r or why for r in loc.reasons]
            yield TrackRecord(
                frame.index,
                frame.timestamp,
                None if filt is None else filt.pose,
                method,
                detections,
                tuple(bearings.tolist()),
                tuple(marks),
                tuple(reasons),
            )
            continue
        pairs = [(d.target, float(b)) for d, b in zip(detections, bearings)]
        found = associate(pairs, mark_map, filt.pose, camera, sigma=sigma, gate=gate)
        chosen = [a for a in found if a.mark is not None]
        for a in found:
            reasons[a.index] = a.reason
        innovations = []
        accepted = []
        if method != "start":
            method = "predict"
        records = (
            filt.update_many([a.bearing for a in chosen], [a.mark.xy for a in chosen], sigma)
            if chosen
            else []
        )
        for a, record in zip(chosen, records):
            innovations.append(record.mahalanobis2)
            if record.accepted:
                accepted.append(a)
                marks[a.index] = a.mark.id
            elif record.mahalanobis2 > gate:
                reasons[a.index] = (
                    f"refused by the gate ({math.sqrt(record.mahalanobis2):.1f} sigma)"
                )
            else:
                reasons[a.index] = "refused: it disagrees with the frame's other bearings"
        if accepted and method == "predict":
            method = "update"
        if n >= 3 and (not chosen or 2 * len(accepted) < len(chosen)):
            anchored = _reanchor(
                detections, bearings, chosen, camera, mark_map, sigma, gate, start_marks
            )
            if anchored is not None:
                pose, ids = anchored
                filt.reset(pose)
                marks = list(ids)
                reasons = [r if ids[i] is None else "" for i, r in enumerate(reasons)]
                method = "resect"
        if adaptive and innovations:
            nis = 0.7 * nis + 0.3 * float(np.mean(innovations))
            factor *= math.exp(ADAPT_RATE * math.log(max(nis, 1e-3)))
            factor = min(max(factor, ADAPT_RANGE[0]), ADAPT_RANGE[1])
            filt.slip, filt.turn_slip, filt.drift = (base * math.sqrt(factor)).tolist()
        yield TrackRecord(
            frame.index,
            frame.timestamp,
            filt.pose,
            method,
            detections,
            tuple(bearings.tolist()),
            tuple(marks),
            tuple(reasons),
        )


def _reanchor(detections, bearings, chosen, camera, mark_map, sigma, gate, start_marks):
    """A resection from this frame alone: (pose, map id per detection), or None."""
    if len(chosen) >= start_marks:
        try:
            pose = resect(
                bearings[[a.index for a in chosen]],
                np.array([a.mark.xy for a in chosen]),
                sigma,
            )
        except (DegenerateGeometry, InconsistentBearings):
            pose = None
        if pose is not None:
            ids: list[str | None] = [None] * len(detections)
            for k, a in enumerate(chosen):
                if k not in pose.rejected:
                    ids[a.index] = a.mark.id
            return pose, ids
    loc = locate(detections, camera, mark_map, sigma=sigma, gate=gate)
    if loc.pose is None or loc.method != "resect" or loc.pose.dof < start_marks - 3:
        return None
    return loc.pose, [m.id if s == "used" else None for m, s in zip(loc.marks, loc.status)]


def write_track(
    records: Iterable[TrackRecord],
    path: str | os.PathLike,
    format: str | None = None,
    *,
    frame_id: str = "map",
    camera_frame: str = "camera",
) -> int:
    """Write tracked poses and detections as a bag for rviz2 or Foxglove to replay.

    ``/vislandmark/pose``: ``geometry_msgs/PoseWithCovarianceStamped`` in ``frame_id`` (z 0,
    yaw quaternion; covariance of x, y and yaw, m^2, m rad, rad^2, in the 6 x 6 row-major layout),
    one per record with a pose. ``/vislandmark/detections``: one ``visualization_msgs/
    ImageMarker`` per detection in ``camera_frame``, a CIRCLE at its centre (pixels) of the
    box's half-width, ``ns`` ``"used"`` (green) or ``"unused"`` (red), ``id`` the detection's
    index, lasting 0.1 s. Both stamped with the frame's stamp.

    Parameters
    ----------
    records : iterable of TrackRecord
    path : str or path
        A new bag (:class:`~vislandmark.sources.bags.BagWriter`; ``.bag``: ROS 1).
    format : {"mcap", "rosbag2", "rosbag1"} or None

    Returns
    -------
    int
        Poses written.
    """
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
                cov[np.ix_(idx, idx)] = p.covariance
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
