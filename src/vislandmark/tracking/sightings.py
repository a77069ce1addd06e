"""One frame's detections as measurements: target, bearing, elevation, and which are one object.

A detection's centre gives its bearing (:meth:`Camera.bearings`) and, when the camera's mount
height is known, its elevation (:meth:`Camera.elevations`). Detections that overlap in the
image are one object seen twice (a switch plate found on an outlet, or two finds of one mark):
the association uses at most one of them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validate import check_type
from ..pose.camera import Camera

CONFLICT_PX = 3.0
"""Detections whose centres lie closer than this (pixels) are one object, boxes or not."""


@dataclass(frozen=True)
class Sightings:
    """The measurements of one frame's detections.

    Attributes
    ----------
    targets : tuple of str
        Each detection's target.
    centers : ndarray, shape (N, 2)
        Pixels (u, v).
    bearing : ndarray, shape (N,)
        Radians, vehicle frame, counter-clockwise positive.
    elevation : ndarray, shape (N,)
        Radians above the camera's horizontal plane; NaN when the camera's mount height is
        unknown.
    conflicts : ndarray of bool, shape (N, N)
        ``conflicts[i, j]``: detections i and j (i != j) are one object.
    """

    targets: tuple[str, ...]
    centers: np.ndarray
    bearing: np.ndarray
    elevation: np.ndarray
    conflicts: np.ndarray

    def __len__(self) -> int:
        return len(self.targets)

    @classmethod
    def from_detections(cls, detections, camera: Camera) -> Sightings:
        """The sightings of detections (objects with ``.target`` and ``.center`` (u, v),
        optionally ``.extent`` or ``.box`` (x0, y0, x1, y1)), through ``camera``.

        Raises
        ------
        TypeError
            A detection without a string ``target`` or a (u, v) ``center``; the message names
            its index.
        """
        check_type(camera, "camera", Camera)
        targets, centers, boxes = [], [], []
        for i, d in enumerate(detections):
            target, center = getattr(d, "target", None), getattr(d, "center", None)
            if not isinstance(target, str):
                raise TypeError(f"The parameter `detections[{i}].target` must be a string")
            try:
                u, v = (float(c) for c in center)
            except (TypeError, ValueError):
                raise TypeError(
                    f"The parameter `detections[{i}].center` must be (u, v), got {center!r}"
                ) from None
            if not (np.isfinite(u) and np.isfinite(v)):
                raise TypeError(f"The parameter `detections[{i}].center` must be finite")
            box = getattr(d, "extent", None) or getattr(d, "box", None)
            targets.append(target)
            centers.append((u, v))
            boxes.append(tuple(float(b) for b in box) if box is not None else (u, v, u, v))
        n = len(targets)
        uv = np.array(centers, dtype=float).reshape(n, 2)
        if n:
            bearing = camera.bearings(uv[:, 0], uv[:, 1])
            elevation = (
                camera.elevations(uv[:, 0], uv[:, 1])
                if camera.mount_height is not None
                else np.full(n, np.nan)
            )
        else:
            bearing = elevation = np.zeros(0)
        return cls(tuple(targets), uv, bearing, elevation, _conflicts(uv, boxes))


def _conflicts(uv: np.ndarray, boxes: list) -> np.ndarray:
    """Pairs of detections that are one object: centres within :data:`CONFLICT_PX`, or the
    centre of one inside the other's box."""
    n = len(uv)
    if n < 2:
        return np.zeros((n, n), dtype=bool)
    b = np.array(boxes, dtype=float)
    du = uv[:, None, 0] - uv[None, :, 0]
    dv = uv[:, None, 1] - uv[None, :, 1]
    near = du * du + dv * dv < CONFLICT_PX**2
    inside = (
        (uv[:, None, 0] >= b[None, :, 0])
        & (uv[:, None, 0] <= b[None, :, 2])
        & (uv[:, None, 1] >= b[None, :, 1])
        & (uv[:, None, 1] <= b[None, :, 3])
    )
    out = near | inside | inside.T
    np.fill_diagonal(out, False)
    return out
