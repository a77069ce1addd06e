"""Ground truth of a rendered frame: where each mark in view and its features are in the image,
and the mark's distance, depth and bearing from the vehicle."""

from __future__ import annotations

import math

import numpy as np

from ..pose import Camera
from .geometry import NEAR, project
from .marks import face_axes
from .scene import FeatureTruth, MarkInstance, MarkTruth, Viewpoint


def _feature_truths(m: MarkInstance, to_cam, cam: Camera) -> list[FeatureTruth]:
    """The truth of each of the mark's features whose outline lies in the image: its box, its
    centre and its reference point, pixels; ``to_cam`` maps (N, 2) face coordinates (metres)
    to camera coordinates."""
    features = []
    for f in m.features():
        fx0, fy0, fx1, fy1 = f.region
        fp = to_cam(
            np.array(
                [
                    [fx0, fy0],
                    [fx1, fy0],
                    [fx1, fy1],
                    [fx0, fy1],
                    [(fx0 + fx1) / 2, (fy0 + fy1) / 2],
                    f.point,
                ]
            )
        )
        fuv = project(fp, cam)
        c = fuv[:4]
        if (c < 0).any() or (c[:, 0] > cam.width - 1).any() or (c[:, 1] > cam.height - 1).any():
            continue
        fb = c.min(axis=0)
        ft = c.max(axis=0)
        features.append(
            FeatureTruth(
                f.target,
                (float(fb[0]), float(fb[1]), float(ft[0]), float(ft[1])),
                (float(fuv[4, 0]), float(fuv[4, 1])),
                (float(fuv[5, 0]), float(fuv[5, 1])),
            )
        )
    return features


def mark_truth(
    m: MarkInstance, rot: np.ndarray, origin: np.ndarray, cam: Camera, view: Viewpoint
) -> MarkTruth | None:
    """Ground truth of one mark as the camera sees it.

    Parameters
    ----------
    m : MarkInstance
    rot : ndarray, shape (3, 3)
        World-to-camera rotation (rows: right, down, forward), as
        :func:`~vislandmark.synth.geometry.camera_pose` gives it.
    origin : ndarray, shape (3,)
        Camera position, metres, world frame.
    cam : Camera
        Intrinsics and distortion.
    view : Viewpoint
        The vehicle's pose (its heading gives the bearing).

    Returns
    -------
    MarkTruth or None
        None when the mark faces away, a corner lies nearer than ``NEAR`` along the optical axis,
        or its outline misses the image.
    """
    model = m.model
    a, b = face_axes(m.facing, m.roll)
    centre = np.array(m.centre, float)
    if np.dot(np.cross(b, a), origin - centre) <= 0:
        return None
    w, h = model.width / 2, model.height / 2

    def to_cam(face: np.ndarray) -> np.ndarray:
        return (centre + face[:, :1] * a + face[:, 1:] * b - origin) @ rot.T

    pts = to_cam(np.array([[-w, -h], [w, -h], [w, h], [-w, h], [0.0, 0.0]]))
    if (pts[:, 2] < NEAR).any():
        return None
    uv = project(pts, cam)
    corners = uv[:4]
    lo = corners.min(axis=0)
    hi = corners.max(axis=0)
    if hi[0] < 0 or hi[1] < 0 or lo[0] > cam.width - 1 or lo[1] > cam.height - 1:
        return None
    box = (
        max(0.0, lo[0]),
        max(0.0, lo[1]),
        min(cam.width - 1.0, hi[0]),
        min(cam.height - 1.0, hi[1]),
    )
    features = _feature_truths(m, to_cam, cam)
    rel = centre - origin
    local = rel[:2] @ np.array(
        [
            [math.cos(view.heading), -math.sin(view.heading)],
            [math.sin(view.heading), math.cos(view.heading)],
        ]
    )
    return MarkTruth(
        id=m.id,
        mark=m.mark,
        corners=tuple((float(cu), float(cv)) for cu, cv in corners),
        box=tuple(float(v) for v in box),
        center=(float(uv[4, 0]), float(uv[4, 1])),
        distance=float(np.linalg.norm(rel)),
        depth=float(pts[4, 2]),
        bearing=float(math.atan2(local[1], local[0])),
        features=tuple(features),
    )
