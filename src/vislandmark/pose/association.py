"""Which mapped mark each detection is, and where each mark should appear next (thesis §7.2).

From a pose estimate and its covariance: :func:`associate` pairs (target, bearing) detections
with the marks of their target, gated by the Mahalanobis distance; :func:`predict_marks` gives
each mark's predicted bearing, pixel and search region; :func:`pan_to_view` the camera pan that
centres a mark.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._validate import check_int, check_number
from .camera import Camera
from .geometry import (
    DEFAULT_GATE,
    DEFAULT_SIGMA,
    Pose,
    _check_sigma,
    _jacobian,
    _marks_array,
    wrap_angle,
)
from .marks import Mark, MarkMap


@dataclass(frozen=True)
class Association:
    """Which mapped mark one detection was associated with, or why none.

    Attributes
    ----------
    index : int
        The detection's index in the input.
    target : str
        Its target name.
    bearing : float
        Its bearing, radians, vehicle frame.
    mark : Mark or None
        The mark, or None when unassociated.
    mahalanobis2 : float
        Squared normalised bearing difference to ``mark`` (NaN without one).
    candidates : tuple of str
        Ids of every mark of this target inside the gate.
    reason : str
        Empty when associated; otherwise why not.
    """

    index: int
    target: str
    bearing: float
    mark: Mark | None
    mahalanobis2: float
    candidates: tuple[str, ...]
    reason: str


def associate(
    bearings_by_target,
    mark_map: MarkMap,
    pose: Pose,
    camera: Camera,
    *,
    sigma: float = DEFAULT_SIGMA,
    gate: float = DEFAULT_GATE,
) -> tuple[Association, ...]:
    """Associate detections (target, bearing) with mapped marks, from a pose estimate.

    For each detection, the candidates are the marks of its target that face the vehicle and lie
    within the camera's horizontal field of view (widened by 3 sigma); each gets the predicted
    bearing h from ``pose`` and the variance S = H P H^T + sigma^2, P the pose covariance. A mark
    fits when wrap(beta - h)^2 / S <= gate. Exactly one fitting mark: associated. None: left
    unassociated. Two or more: ambiguous, left unassociated rather than guessed. Two detections
    fitting only the same mark are both left unassociated.

    Parameters
    ----------
    bearings_by_target : sequence of (str, float)
        (target name, bearing in radians) per detection.
    mark_map : MarkMap
    pose : Pose
        The estimate and its covariance.
    camera : Camera
        For the field of view and the pan.
    sigma : float, keyword only
        Bearing noise, radians.
    gate : float, keyword only
        Squared Mahalanobis gate, chi-square with 1 degree of freedom.

    Returns
    -------
    tuple of Association
        One per detection, in input order.
    """
    _check_types(mark_map, pose, camera)
    sigma = _check_sigma(sigma)
    gate = check_number(gate, "gate", low=0.0)
    half_fov = camera.fov[0] / 2
    out: list[Association] = []
    for i, item in enumerate(bearings_by_target):
        try:
            target, bearing = item
        except (TypeError, ValueError):
            raise TypeError(
                f"The parameter `bearings_by_target[{i}]` must be a (target, bearing) pair, "
                f"got {item!r}"
            ) from None
        if not isinstance(target, str):
            raise TypeError(f"The parameter `bearings_by_target[{i}]` target must be a string")
        bearing = check_number(bearing, f"bearings_by_target[{i}]")
        marks = [m for m in mark_map.of_target(target) if m.faces(pose.x, pose.y)]
        if not marks:
            reason = (
                f"target {target!r} is not on the map"
                if not mark_map.of_target(target)
                else f"no mark of target {target!r} faces the vehicle"
            )
            out.append(Association(i, target, bearing, None, math.nan, (), reason))
            continue
        xy = np.array([m.xy for m in marks])
        jac, predicted = _jacobian(pose.vector, xy)
        var = np.einsum("ij,jk,ik->i", jac, pose.covariance, jac) + sigma**2
        off_axis = np.abs(wrap_angle(predicted - camera.pan))
        visible = off_axis <= half_fov + 3 * np.sqrt(var)
        m2 = wrap_angle(bearing - predicted) ** 2 / var
        inside = np.flatnonzero(visible & (m2 <= gate))
        ids = tuple(marks[k].id for k in inside)
        if len(inside) == 1:
            k = int(inside[0])
            out.append(Association(i, target, bearing, marks[k], float(m2[k]), ids, ""))
        elif len(inside) == 0:
            k = int(np.argmin(m2))
            out.append(
                Association(
                    i,
                    target,
                    bearing,
                    None,
                    math.nan,
                    ids,
                    f"no mark of target {target!r} within the gate (nearest {marks[k].id!r} at "
                    f"{math.sqrt(m2[k]):.1f} sigma)",
                )
            )
        else:
            out.append(
                Association(
                    i,
                    target,
                    bearing,
                    None,
                    math.nan,
                    ids,
                    f"ambiguous: marks {', '.join(repr(s) for s in ids)} all fit",
                )
            )
    claimed: dict[str, list[int]] = {}
    for a in out:
        if a.mark is not None:
            claimed.setdefault(a.mark.id, []).append(a.index)
    for mark_id, indexes in claimed.items():
        if len(indexes) > 1:
            for i in indexes:
                a = out[i]
                out[i] = Association(
                    a.index,
                    a.target,
                    a.bearing,
                    None,
                    math.nan,
                    a.candidates,
                    f"detections {indexes} all fit mark {mark_id!r}",
                )
    return tuple(out)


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
    pose: Pose,
    mark_map: MarkMap,
    camera: Camera,
    *,
    camera_height: float | None = None,
    sigma: float = DEFAULT_SIGMA,
    n_sigma: float = 3.0,
    margin: int = 8,
) -> tuple[MarkPrediction, ...]:
    """Predict each mark's bearing, pixel and search region from a pose estimate.

    Parameters
    ----------
    pose : Pose
        The estimate; its covariance sizes the regions.
    mark_map : MarkMap
    camera : Camera
        Intrinsics, pan and tilt.
    camera_height : float, keyword only
        Height of the camera's optical centre above the floor, metres. With it and a mark's
        ``height``, rows are predicted too; otherwise the mark is taken level with the camera for
        its column, and its region spans the whole image height.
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
    _check_types(mark_map, pose, camera)
    sigma = _check_sigma(sigma)
    n_sigma = check_number(n_sigma, "n_sigma", low=0.0)
    margin = check_int(margin, "margin", low=0)
    if camera_height is not None:
        camera_height = check_number(camera_height, "camera_height")
    xy = mark_map.xy
    if len(xy) == 0:
        return ()
    jac, bearing = _jacobian(pose.vector, xy)
    var = np.einsum("ij,jk,ik->i", jac, pose.covariance, jac) + sigma**2
    b_std = np.sqrt(var)
    delta = xy - pose.vector[:2]
    rng = np.hypot(delta[:, 0], delta[:, 1])
    rjac = np.column_stack([-delta[:, 0] / rng, -delta[:, 1] / rng, np.zeros(len(rng))])
    r_std = np.sqrt(np.einsum("ij,jk,ik->i", rjac, pose.covariance, rjac))
    out = []
    for k, mark in enumerate(mark_map.marks):
        known = camera_height is not None and mark.height is not None
        z, h = (mark.height, camera_height) if known else (0.0, 0.0)
        centre = camera.project(_polar(bearing[k], rng[k], z), height=h)
        u, v = float(centre[0]), float(centre[1]) if known else math.nan
        faces = mark.faces(pose.x, pose.y)
        on_image = bool(np.isfinite(u)) and -0.5 <= u < camera.width - 0.5
        if known:
            on_image = on_image and -0.5 <= v < camera.height - 0.5
        region = None
        if faces:
            region = _search_region(
                camera,
                bearing[k],
                n_sigma * b_std[k],
                rng[k],
                n_sigma * r_std[k],
                z,
                h,
                known,
                margin,
            )
        out.append(
            MarkPrediction(
                mark, float(bearing[k]), float(b_std[k]), u, v, faces and on_image, region
            )
        )
    return tuple(out)


def pan_to_view(pose: Pose, mark: Mark | Sequence[float], camera: Camera) -> float:
    """The camera pan (radians, CCW positive) that brings a mark to the image's centre column.

    The mark's bearing from ``pose``, wrapped to [-pi, pi): with that pan the mark lies in the
    camera's vertical plane, so it projects to u = cx whatever the tilt. Turn the camera with
    ``dataclasses.replace(camera, pan=pan_to_view(...))``.
    """
    if not isinstance(pose, Pose):
        raise TypeError(f"The parameter `pose` must be a Pose, got {pose!r}")
    if not isinstance(camera, Camera):
        raise TypeError(f"The parameter `camera` must be a Camera, got {camera!r}")
    xy = _marks_array([mark], "mark", count=1)[0]
    return float(pose.bearing_to(xy))


def _polar(bearing: float, rng: float, z: float) -> np.ndarray:
    """The vehicle-frame point at this bearing (radians), range and height (metres)."""
    return np.array([rng * math.cos(bearing), rng * math.sin(bearing), z])


def _search_region(camera, bearing, db, rng, dr, z, h, known, margin):
    """Bounding box of the projections of bearing +- db at range rng +- dr (rows if known)."""
    rel = camera.pan + np.clip(
        wrap_angle(np.array([bearing - db, bearing, bearing + db]) - camera.pan),
        -math.radians(89),
        math.radians(89),
    )
    ranges = np.array([max(rng - dr, 0.1 * rng), rng, rng + dr]) if known else np.array([rng])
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


def _check_types(mark_map, pose, camera) -> None:
    """Refuse arguments of the wrong type, naming the parameter."""
    if not isinstance(mark_map, MarkMap):
        raise TypeError(f"The parameter `mark_map` must be a MarkMap, got {mark_map!r}")
    if not isinstance(pose, Pose):
        raise TypeError(f"The parameter `pose` must be a Pose, got {pose!r}")
    if not isinstance(camera, Camera):
        raise TypeError(f"The parameter `camera` must be a Camera, got {camera!r}")
