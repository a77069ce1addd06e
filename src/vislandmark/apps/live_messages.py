"""The live view's messages: Foxglove schemas built from a frame, its detections and its record.

Each function builds one message of ``foxglove.messages`` (the ``live`` extra) and does nothing
else, so that :class:`~vislandmark.apps.live.LiveView` only decides what is sent when. Frames
are ``map`` (the floor frame of the mark map, metres, z up) and ``base_link`` (the vehicle, x
ahead); image annotations are in the image's pixels.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from foxglove import messages as fm

from ..pose import Mark, MarkMap, Pose
from ..sources.frames import CapturedFrame
from ..tracking import TrackRecord

MAP_FRAME = "map"
"""The floor frame of the mark map."""

BODY_FRAME = "base_link"
"""The vehicle's frame, placed in ``map`` by the claimed pose."""

CAMERA_FRAME = "camera"
"""The frame of the image and its annotations."""

JPEG_QUALITY = 80
"""Quality of the image channel's JPEG, 0-100."""

ELLIPSE_CHI2 = 9.2103
"""Chi-square for two degrees of freedom at 99 %: the uncertainty ellipse's scale."""

SEEN_FADE_S = 5.0
"""Seconds over which a mark's colour fades from just used to long unseen."""

PATH_STEP_M = 0.02
"""The path keeps a claimed position once it is this far from the last one kept, metres."""

COLOURS = {
    "used": (0.10, 0.85, 0.25, 1.0),
    "unused": (0.90, 0.15, 0.15, 1.0),
    "conflict": (1.00, 0.60, 0.00, 1.0),
    "found": (0.10, 0.85, 0.25, 1.0),
    "seen": (0.10, 0.85, 0.25, 1.0),
    "faded": (0.95, 0.80, 0.10, 1.0),
    "unseen": (0.55, 0.55, 0.60, 0.6),
    "pose": (0.15, 0.45, 1.00, 1.0),
    "path": (0.15, 0.45, 1.00, 0.9),
    "ellipse": (0.15, 0.45, 1.00, 0.9),
    "protection": (0.85, 0.20, 0.85, 0.9),
}
"""RGBA, 0-1, of each kind of detection, mark and line (README, "Live view")."""

_XY_YAW = (np.array([0, 1, 5])[:, None] * 6 + np.array([0, 1, 5])).reshape(-1)
"""Where x, y and yaw's 3 x 3 covariance goes in the flat 6 x 6 one."""

_ELLIPSE_ANGLES = np.linspace(0.0, 2.0 * math.pi, 48, endpoint=False)


def timestamp(stamp: float) -> tuple[fm.Timestamp, int]:
    """A frame's stamp (seconds; a negative one taken as 0) as a Foxglove timestamp and as
    integer nanoseconds, the channels' log time."""
    ns = max(0, round(stamp * 1e9))
    return fm.Timestamp(ns // 1_000_000_000, ns % 1_000_000_000), ns


def colour(kind: str) -> fm.Color:
    """The Foxglove colour of ``kind`` (:data:`COLOURS`)."""
    r, g, b, a = COLOURS[kind]
    return fm.Color(r=r, g=g, b=b, a=a)


def _quaternion(yaw: float) -> fm.Quaternion:
    return fm.Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def _pose(x: float, y: float, z: float = 0.0, yaw: float = 0.0) -> fm.Pose:
    return fm.Pose(position=fm.Vector3(x=x, y=y, z=z), orientation=_quaternion(yaw))


def image_message(frame: CapturedFrame, ts: fm.Timestamp) -> fm.CompressedImage:
    """The frame as a JPEG (10-bit readings shifted to 8)."""
    image = frame.image
    if image.dtype != np.uint8:
        image = (np.asarray(image, np.uint16) >> 2).astype(np.uint8)
    ok, data = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
    if not ok:
        raise ValueError(f"frame {frame.index}: the image could not be encoded as JPEG")
    return fm.CompressedImage(
        timestamp=ts, frame_id=CAMERA_FRAME, data=data.tobytes(), format="jpeg"
    )


def detection_kinds(record: TrackRecord) -> list[str]:
    """Per detection of ``record``: ``"used"`` (paired with a mark by the claimed pose),
    ``"conflict"`` (unused, and overlapping another target's detection: at most one of them is
    right) or ``"unused"``."""
    return [
        "used" if mark is not None else "conflict" if d.conflicts else "unused"
        for d, mark in zip(record.detections, record.marks)
    ]


def record_labels(record: TrackRecord) -> list[str]:
    """Per detection: its target, and the mark it was used as."""
    return [
        d.target if mark is None else f"{d.target} = {mark.id}"
        for d, mark in zip(record.detections, record.marks)
    ]


def annotations_message(
    detections, kinds: list[str], labels: list[str], ts: fm.Timestamp
) -> fm.ImageAnnotations:
    """Each detection's extent (pixels: the union of its finds, else its box) outlined in its
    kind's colour, its label above it."""
    boxes, texts = [], []
    for d, kind, label in zip(detections, kinds, labels):
        x0, y0, x1, y1 = (float(v) for v in d.extent)
        if not (x1 > x0 and y1 > y0):
            x0, y0, x1, y1 = (float(v) for v in d.box)
        ink = colour(kind)
        corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
        boxes.append(
            fm.PointsAnnotation(
                timestamp=ts,
                type=fm.PointsAnnotationType.LineLoop,
                points=[fm.Point2(x=u, y=v) for u, v in corners],
                outline_color=ink,
                thickness=2.0,
            )
        )
        texts.append(
            fm.TextAnnotation(
                timestamp=ts,
                position=fm.Point2(x=x0, y=max(y0 - 4.0, 0.0)),
                text=label,
                font_size=12.0,
                text_color=ink,
                background_color=fm.Color(r=0.0, g=0.0, b=0.0, a=0.6),
            )
        )
    return fm.ImageAnnotations(timestamp=ts, points=boxes, texts=texts)


def pose_message(pose: Pose, ts: fm.Timestamp) -> fm.PoseInFrame:
    """The claimed pose in ``map`` (z 0, turned by its heading)."""
    return fm.PoseInFrame(
        timestamp=ts, frame_id=MAP_FRAME, pose=_pose(pose.x, pose.y, 0, pose.heading)
    )


def odometry_message(pose: Pose, ts: fm.Timestamp) -> fm.Odometry:
    """The claimed pose with its covariance: x, y and yaw of the 6 x 6 row-major layout (x, y,
    z, roll, pitch, yaw; m^2, m rad, rad^2), the rest 0."""
    cov = np.zeros(36)
    cov[_XY_YAW] = np.asarray(pose.covariance).reshape(-1)
    return fm.Odometry(
        timestamp=ts,
        frame_id=MAP_FRAME,
        body_frame_id=BODY_FRAME,
        pose=_pose(pose.x, pose.y, 0, pose.heading),
        pose_covariance=cov.tolist(),
    )


def hypotheses_message(record: TrackRecord, ts: fm.Timestamp) -> fm.PosesInFrame:
    """Every hypothesis while no pose is claimed (most probable first); none once one is."""
    poses = () if record.pose is not None else record.hypotheses
    return fm.PosesInFrame(
        timestamp=ts,
        frame_id=MAP_FRAME,
        poses=[_pose(p.x, p.y, 0, p.heading) for p in poses],
    )


def transform_message(pose: Pose, ts: fm.Timestamp) -> fm.FrameTransform:
    """``map -> base_link`` at the claimed pose."""
    return fm.FrameTransform(
        timestamp=ts,
        parent_frame_id=MAP_FRAME,
        child_frame_id=BODY_FRAME,
        translation=fm.Vector3(x=pose.x, y=pose.y, z=0.0),
        rotation=_quaternion(pose.heading),
    )


def _circle_points(x: float, y: float, axes: np.ndarray) -> list[fm.Point3]:
    """Points of the ellipse ``(x, y) + axes @ (cos t, sin t)``, on the floor."""
    ring = axes @ np.stack([np.cos(_ELLIPSE_ANGLES), np.sin(_ELLIPSE_ANGLES)])
    return [fm.Point3(x=x + u, y=y + v, z=0.01) for u, v in ring.T.tolist()]


def uncertainty_message(record: TrackRecord, ts: fm.Timestamp) -> fm.SceneUpdate:
    """The claimed position's 99 % ellipse and its protection radius (``protection_m``), as
    the entity ``uncertainty``; without a pose, the entity deleted."""
    pose = record.pose
    if pose is None:
        gone = fm.SceneEntityDeletion(
            timestamp=ts, type=fm.SceneEntityDeletionType.MatchingId, id="uncertainty"
        )
        return fm.SceneUpdate(deletions=[gone])
    values, vectors = np.linalg.eigh(np.asarray(pose.covariance)[:2, :2])
    axes = vectors * np.sqrt(np.clip(values, 0.0, None) * ELLIPSE_CHI2)
    lines = [
        fm.LinePrimitive(
            type=fm.LinePrimitiveLineType.LineLoop,
            thickness=2.0,
            scale_invariant=True,
            points=_circle_points(pose.x, pose.y, axes),
            color=colour("ellipse"),
        )
    ]
    radius = record.protection_m
    if radius is not None:
        lines.append(
            fm.LinePrimitive(
                type=fm.LinePrimitiveLineType.LineLoop,
                thickness=2.0,
                scale_invariant=True,
                points=_circle_points(pose.x, pose.y, np.eye(2) * radius),
                color=colour("protection"),
            )
        )
    entity = fm.SceneEntity(timestamp=ts, frame_id=MAP_FRAME, id="uncertainty", lines=lines)
    return fm.SceneUpdate(entities=[entity])


def mark_colour(last_seen: float | None, stamp: float) -> fm.Color:
    """A mark's colour at ``stamp``: green when used now, fading to yellow over
    :data:`SEEN_FADE_S` seconds, gray when never used or longer ago."""
    if last_seen is None or stamp - last_seen > SEEN_FADE_S:
        return colour("unseen")
    f = min(max((stamp - last_seen) / SEEN_FADE_S, 0.0), 1.0)
    now, old = COLOURS["seen"], COLOURS["faded"]
    r, g, b, a = (p + f * (q - p) for p, q in zip(now, old))
    return fm.Color(r=r, g=g, b=b, a=a)


def _mark_cube(mark: Mark, ink: fm.Color) -> fm.CubePrimitive:
    """A card 0.2 m square facing the mark's way (a 0.15 m cube when it has none), centred
    at its height (on the floor when unknown)."""
    z = mark.height if mark.height is not None else 0.0
    if mark.facing is None:
        size = fm.Vector3(x=0.15, y=0.15, z=0.15)
        yaw = 0.0
    else:
        size = fm.Vector3(x=0.02, y=0.2, z=0.2)
        yaw = mark.facing
    return fm.CubePrimitive(pose=_pose(mark.x, mark.y, z, yaw), size=size, color=ink)


def marks_message(
    mark_map: MarkMap, last_seen: dict[str, float], stamp: float, ts: fm.Timestamp
) -> fm.SceneUpdate:
    """The map's marks as the entity ``marks``: a box at each one's place and height, its id
    above it, coloured by when a claimed pose last used it (:func:`mark_colour`)."""
    cubes, texts = [], []
    for mark in mark_map.marks:
        ink = mark_colour(last_seen.get(mark.id), stamp)
        cubes.append(_mark_cube(mark, ink))
        z = (mark.height if mark.height is not None else 0.0) + 0.2
        texts.append(
            fm.TextPrimitive(
                pose=_pose(mark.x, mark.y, z),
                billboard=True,
                font_size=14.0,
                scale_invariant=True,
                color=ink,
                text=mark.id,
            )
        )
    entity = fm.SceneEntity(timestamp=ts, frame_id=MAP_FRAME, id="marks", cubes=cubes, texts=texts)
    return fm.SceneUpdate(entities=[entity])


def path_message(points: list[tuple[float, float]], ts: fm.Timestamp) -> fm.SceneUpdate:
    """The claimed positions so far (metres, map) as one line, the entity ``path``."""
    line = fm.LinePrimitive(
        type=fm.LinePrimitiveLineType.LineStrip,
        thickness=3.0,
        scale_invariant=True,
        points=[fm.Point3(x=x, y=y, z=0.0) for x, y in points],
        color=colour("path"),
    )
    entity = fm.SceneEntity(timestamp=ts, frame_id=MAP_FRAME, id="path", lines=[line])
    return fm.SceneUpdate(entities=[entity])


_LEVELS = {"starting": "Info", "tracking": "Info", "ambiguous": "Warning", "lost": "Error"}


def record_text(record: TrackRecord) -> str:
    """The tracker's state at a frame, one line: the pose and its standard deviations (metres,
    degrees) and the marks used, or why there is none."""
    head = f"frame {record.frame} ({record.stamp:.3f} s) {record.state}, {record.method}"
    if record.pose is None and record.state == "ambiguous" and record.hypotheses:
        best = record.hypotheses[0]
        return (
            f"{head}: {record.poses_fit} poses fit; the likeliest (p "
            f"{record.probabilities[0]:.2f}) x {best.x:.3f} m, y {best.y:.3f} m, heading "
            f"{math.degrees(best.heading):.1f}°"
        )
    if record.pose is None:
        why = next((r for r in record.reasons if r), "no detections")
        return f"{head}: no pose: {why}"
    p = record.pose
    sx, sy, sh = p.std
    used = ", ".join(m.id for m in record.marks if m is not None) or "none"
    unused = len(record.detections) - len(record.used)
    radius = record.protection_m
    return (
        f"{head}: x {p.x:.3f} ± {sx:.3f} m, y {p.y:.3f} ± {sy:.3f} m, heading "
        f"{math.degrees(p.heading):.1f} ± {math.degrees(sh):.1f}°"
        + (f", protection {radius:.2f} m" if radius is not None else "")
        + f"; marks {used}"
        + (f"; {unused} detections unused" if unused else "")
    )


def record_log(record: TrackRecord, ts: fm.Timestamp) -> fm.Log:
    """:func:`record_text` as a log line: Info while starting or tracking, Warning while
    ambiguous, Error when lost."""
    level = getattr(fm.LogLevel, _LEVELS.get(record.state, "Info"))
    return fm.Log(timestamp=ts, level=level, message=record_text(record), name="tracker")


def recognition_log(frame: CapturedFrame, detections, ts: fm.Timestamp) -> fm.Log:
    """A recognised frame's detections (target and centre, pixels) as a log line."""
    found = ", ".join(f"{d.target} ({d.center[0]:.1f}, {d.center[1]:.1f})" for d in detections)
    text = f"frame {frame.index} ({frame.timestamp:.3f} s): " + (found or "no detections")
    return fm.Log(timestamp=ts, level=fm.LogLevel.Info, message=text, name="recognizer")
