"""The simulated camera's geometry: its pose, the axes of vertical faces, the ideal canvas the
surfaces are drawn in, and the projection of camera-frame points to pixels."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np

from ..pose import Camera
from .scene import Viewpoint

NEAR = 0.05
"""Surfaces closer to the camera than this (metres, along the optical axis) are not drawn."""


def camera_pose(view: Viewpoint) -> tuple[np.ndarray, np.ndarray]:
    """World-to-camera rotation (rows: right, down, forward) and the camera position."""
    yaw = view.heading + view.camera.pan
    tilt = view.camera.tilt
    fwd = np.array([math.cos(yaw) * math.cos(tilt), math.sin(yaw) * math.cos(tilt), math.sin(tilt)])
    right = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
    down = np.cross(fwd, right)
    return np.stack([right, down, fwd]), np.array([view.x, view.y, view.height])


@dataclass(frozen=True, eq=False)
class Canvas:
    """The ideal (undistorted) image the surfaces are drawn in, and the remap to the camera's."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    map_x: np.ndarray | None = None
    map_y: np.ndarray | None = None

    @property
    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @staticmethod
    def of(cam: Camera) -> Canvas:
        dist = tuple(float(d) for d in cam.distortion) if cam.distortion else ()
        return _canvas(
            int(cam.width),
            int(cam.height),
            float(cam.fx),
            float(cam.fy),
            float(cam.cx),
            float(cam.cy),
            dist,
        )


@functools.lru_cache(maxsize=16)
def _canvas(w: int, h: int, fx: float, fy: float, cx: float, cy: float, dist: tuple) -> Canvas:
    if not any(dist):
        return Canvas(w, h, fx, fy, cx, cy)
    k = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
    vv, uu = np.mgrid[0:h, 0:w].astype(np.float64)
    pts = np.stack([uu.ravel(), vv.ravel()], axis=1).reshape(-1, 1, 2)
    ideal = cv2.undistortPoints(pts, k, np.array(dist)).reshape(h, w, 2)
    iu = ideal[..., 0] * fx + cx
    iv = ideal[..., 1] * fy + cy
    pad_l = max(0, math.ceil(-iu.min()) + 2)
    pad_t = max(0, math.ceil(-iv.min()) + 2)
    width = max(w, math.ceil(iu.max()) + 3) + pad_l
    height = max(h, math.ceil(iv.max()) + 3) + pad_t
    return Canvas(
        width,
        height,
        fx,
        fy,
        cx + pad_l,
        cy + pad_t,
        (iu + pad_l).astype(np.float32),
        (iv + pad_t).astype(np.float32),
    )


def project(points_cam: np.ndarray, cam: Camera) -> np.ndarray:
    """Pixel coordinates (N, 2) of camera-frame points (N, 3), with the camera's distortion."""
    x = points_cam[:, 0] / points_cam[:, 2]
    y = points_cam[:, 1] / points_cam[:, 2]
    if cam.distortion is not None and any(cam.distortion):
        d = list(cam.distortion) + [0.0] * 5
        k1, k2, p1, p2, k3 = (float(v) for v in d[:5])
        r2 = x * x + y * y
        radial = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2
        x, y = (
            x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
            y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y,
        )
    return np.stack([cam.cx + cam.fx * x, cam.cy + cam.fy * y], axis=1)
