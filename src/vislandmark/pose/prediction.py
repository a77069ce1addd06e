"""Where each mapped mark should appear in the next frame, and the pan that centres one.

From a pose estimate and its covariance: :func:`predict_marks` gives each mark's predicted
bearing, pixel and search region (thesis §7.2: look for a mark where it must be);
:func:`pan_to_view` the camera pan that centres a mark.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._validate import check_int, check_number, check_type
from .camera import Camera
from .geometry import (
    DEFAULT_SIGMA,
    Pose,
    check_sigma,
    marks_array,
    predict_ranges,
    predict_sightings,
    projected_variance,
    wrap_angle,
)
from .marks import Mark, MarkMap

MAX_OFF_AXIS = math.radians(89)
"""A search region's bearings are clipped to this angle from the camera's axis, radians, where
the projection of a point is still finite."""

NEAREST_RANGE_FRACTION = 0.1
"""A search region's nearest range is at least this fraction of the predicted range, for a
range's uncertainty as large as the range itself."""


@dataclass(frozen=True)
class MarkPrediction:
    """Where a mapped mark should appear in the next frame.

    Attributes
    ----------
    mark : Mark
    bearing : float
        Predicted bearing, radians, vehicle frame.
    bearing_std : float
        Its standard deviation from the pose covariance and the bearing noise, radians.
    u : float
        Predicted column, pixels (NaN when behind the camera).
    v : float
        Predicted row, pixels, when the mark's and the camera's heights are known; else NaN.
    in_view : bool
        Whether the predicted pixel is on the image and the mark faces the vehicle.
    region : (int, int, int, int) or None
        Search region (x0, y0, x1, y1), half-open, clipped to the image: the columns of
        bearing +- n_sigma * bearing_std plus a margin; the rows of range +- n_sigma * range_std
        at the mark's height when known, else the whole image height. None when it misses the
        image or the mark does not face the vehicle.
    """

    mark: Mark
    bearing: float
    bearing_std: float
    u: float
    v: float
    in_view: bool
    region: tuple[int, int, int, int] | None


def predict_marks(
    camera: Camera,
    mark_map: MarkMap,
    pose: Pose,
    *,
    camera_height: float | None = None,
    sigma: float = DEFAULT_SIGMA,
    n_sigma: float = 3.0,
    margin: int = 8,
) -> tuple[MarkPrediction, ...]:
    """Predict each mark's bearing, pixel and search region from a pose estimate.

    Parameters
    ----------
    camera : Camera
        Intrinsics, pan and tilt, and the mount height when known.
    mark_map : MarkMap
    pose : Pose
        The estimate; its covariance sizes the regions.
    camera_height : float, keyword only
        Height of the camera's optical centre above the floor, metres; default the camera's
        ``mount_height``. With it and a mark's ``height``, rows are predicted too; otherwise
        the mark is taken level with the camera for its column, and its region spans the
        whole image height.
    sigma : float, keyword only
        Bearing noise, radians.
    n_sigma : float, keyword only
        Half-width of the region in standard deviations.
    margin : int, keyword only
        Pixels added on every side (the mark's own extent).

    Returns
    -------
    tuple of MarkPrediction
        One per mark, in map order.
    """
    check_type(camera, "camera", Camera)
    check_type(mark_map, "mark_map", MarkMap)
    check_type(pose, "pose", Pose)
    sigma = check_sigma(sigma)
    n_sigma = check_number(n_sigma, "n_sigma", low=0.0)
    margin = check_int(margin, "margin", low=0)
    if camera_height is None:
        camera_height = camera.mount_height
    if camera_height is not None:
        camera_height = check_number(camera_height, "camera_height")
    xy = mark_map.xy
    if len(xy) == 0:
        return ()
    bearing, _, jac, _, _, _ = predict_sightings(pose.vector, xy, np.full(len(xy), np.nan), None)
    b_std = np.sqrt(projected_variance(jac, pose.covariance) + sigma**2)
    rng, rjac = predict_ranges(pose.vector, xy)
    r_std = np.sqrt(projected_variance(rjac, pose.covariance))
    spans = zip(bearing, b_std, n_sigma * b_std, rng, n_sigma * r_std)
    return tuple(
        _mark_prediction(camera, mark, pose, camera_height, span, margin)
        for mark, span in zip(mark_map.marks, spans)
    )


def pan_to_view(camera: Camera, mark: Mark | Sequence[float], pose: Pose) -> float:
    """The camera pan (radians, CCW positive) that brings a mark to the image's centre column.

    The mark's bearing from ``pose``, wrapped to [-pi, pi): with that pan the mark lies in the
    camera's vertical plane, so it projects to u = cx whatever the tilt. Turn the camera with
    ``dataclasses.replace(camera, pan=pan_to_view(...))``.
    """
    check_type(camera, "camera", Camera)
    check_type(pose, "pose", Pose)
    xy = marks_array([mark], "mark", count=1)[0]
    return float(pose.bearing_to(xy))


def _mark_prediction(camera, mark, pose, camera_height, span, margin) -> MarkPrediction:
    """One mark's prediction from its ``span``: the predicted bearing (radians), its standard
    deviation and the region's half-width in bearing, the range (metres) and the region's
    half-width in range."""
    bearing, bearing_std, half_bearing, rng, half_range = span
    known = camera_height is not None and mark.height is not None
    z, h = (mark.height, camera_height) if known else (0.0, 0.0)
    centre = camera.project(_polar(bearing, rng, z), height=h)
    u, v = float(centre[0]), float(centre[1]) if known else math.nan
    faces = mark.faces(pose.x, pose.y)
    on_image = bool(np.isfinite(u)) and bool(camera.in_image(u, v if known else camera.cy))
    region = None
    if faces:
        region = _search_region(camera, bearing, half_bearing, rng, half_range, z, h, known, margin)
    return MarkPrediction(
        mark, float(bearing), float(bearing_std), u, v, faces and on_image, region
    )


def _polar(bearing: float, rng: float, z: float) -> np.ndarray:
    """The vehicle-frame point at this bearing (radians), range and height (metres)."""
    return np.array([rng * math.cos(bearing), rng * math.sin(bearing), z])


def _search_region(camera, bearing, db, rng, dr, z, h, known, margin):
    """Bounding box of the projections of bearing +- db at range rng +- dr (rows if known)."""
    rel = camera.pan + np.clip(
        wrap_angle(np.array([bearing - db, bearing, bearing + db]) - camera.pan),
        -MAX_OFF_AXIS,
        MAX_OFF_AXIS,
    )
    nearest = max(rng - dr, NEAREST_RANGE_FRACTION * rng)
    ranges = np.array([nearest, rng, rng + dr]) if known else np.array([rng])
    bb, rr = np.meshgrid(rel, ranges)
    pts = np.stack([rr * np.cos(bb), rr * np.sin(bb), np.full(bb.shape, z)], axis=-1)
    uv = camera.project(pts.reshape(-1, 3), height=h)
    good = np.all(np.isfinite(uv), axis=1)
    if not np.any(good):
        return None
    uv = uv[good]
    x0 = max(0, int(math.floor(uv[:, 0].min())) - margin)
    x1 = min(camera.width, int(math.ceil(uv[:, 0].max())) + margin + 1)
    if known:
        y0 = max(0, int(math.floor(uv[:, 1].min())) - margin)
        y1 = min(camera.height, int(math.ceil(uv[:, 1].max())) + margin + 1)
    else:
        y0, y1 = 0, camera.height
    if x0 >= x1 or y0 >= y1:
        return None
    return (x0, y0, x1, y1)
