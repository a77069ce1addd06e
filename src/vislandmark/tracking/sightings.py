"""One frame's detections as measurements: target, bearing, elevation, and which are one object.

A detection's centre gives its bearing (:meth:`Camera.bearings`) and, when the camera's mount
height is known, its elevation (:meth:`Camera.elevations`). Detections that overlap in the
image are one object seen twice (a switch plate found on an outlet, or two finds of one mark):
the association uses at most one of them. A detection of a target of known size gives its
range too (:func:`~vislandmark.pose.apparent.apparent_ranges`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .._validate import check_type
from ..pose.apparent import apparent_ranges, detection_extents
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
    range : ndarray, shape (N,)
        Horizontal range from the apparent size, metres, with the target's size (to a map
        mark with a size of its own, :func:`mark_ranges`); NaN where not measured (no size
        given). Default all NaN.
    range_sigma : ndarray, shape (N,)
        Its noise, metres, 1 sigma; NaN where not measured.
    size_height : ndarray, shape (N,)
        The target's height the range was measured with, metres; NaN where none was (no
        range, or one the detection carried).
    """

    targets: tuple[str, ...]
    centers: np.ndarray
    bearing: np.ndarray
    elevation: np.ndarray
    conflicts: np.ndarray
    range: np.ndarray | None = None
    range_sigma: np.ndarray | None = None
    size_height: np.ndarray | None = None

    def __post_init__(self) -> None:
        for key in ("range", "range_sigma", "size_height"):
            if getattr(self, key) is None:
                object.__setattr__(self, key, np.full(len(self.targets), np.nan))

    def __len__(self) -> int:
        return len(self.targets)

    @classmethod
    def from_detections(
        cls, detections, camera: Camera, *, sizes: Mapping[str, tuple[float, float]] | None = None
    ) -> Sightings:
        """The sightings of detections (objects with ``.target`` and ``.center`` (u, v),
        optionally ``.extent`` or ``.box`` (x0, y0, x1, y1)), through ``camera``.

        Parameters
        ----------
        detections : sequence
        camera : Camera
        sizes : mapping, keyword only
            Target name -> (width, height), metres: the extent its detections span (the
            target's ``size``, :func:`target_sizes`). The detections of these targets that
            carry a ``box`` get a ``range`` and ``range_sigma``; None: none does.

        Raises
        ------
        TypeError
            A detection without a string ``target`` or a (u, v) ``center``, or ``sizes`` not
            a mapping; the message names its index.
        """
        check_type(camera, "camera", Camera)
        if sizes is not None and not isinstance(sizes, Mapping):
            raise TypeError(
                f"The parameter `sizes` must map target names to (width, height), got {sizes!r}"
            )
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
        ranges = _ranges(detections, targets, camera, sizes)
        return cls(tuple(targets), uv, bearing, elevation, _conflicts(uv, boxes), *ranges)

    def left_unpaired(self, pairs, index) -> tuple[list[int], list[int], set[int]]:
        """The detections of targets on the map (``index``, a
        :class:`~vislandmark.pose.index.MarkIndex`), those of them that ``pairs`` ((detection,
        mark) tuples) leave unpaired and that are not one object with a paired one, and the
        paired ones."""
        on_map = [i for i, t in enumerate(self.targets) if index.target_code(t) >= 0]
        paired = {d for d, _ in pairs}
        free = [
            i for i in on_map if i not in paired and not any(self.conflicts[i, d] for d in paired)
        ]
        return on_map, free, paired


def checked_sizes(sizes) -> dict[str, tuple[float, float]]:
    """``sizes`` (target name -> (width, height), metres) as a dict, each entry checked."""
    if not isinstance(sizes, Mapping):
        raise TypeError(
            f"The parameter `sizes` must map target names to (width, height), got {sizes!r}"
        )
    out = {}
    for name, size in sizes.items():
        try:
            width, height = (float(v) for v in size)
        except (TypeError, ValueError):
            width = height = math.nan
        if not (math.isfinite(width) and math.isfinite(height) and width > 0 and height > 0):
            raise ValueError(
                f"The parameter `sizes[{name!r}]` must be (width, height), positive metres, "
                f"got {size!r}"
            )
        out[str(name)] = (width, height)
    return out


def target_sizes(targets) -> dict[str, tuple[float, float]]:
    """Target name -> ``size`` of the targets (:class:`~vislandmark.targets.Target`) that
    have one: the ``sizes`` of :meth:`Sightings.from_detections`."""
    return {t.name: t.size for t in targets if t.size is not None}


def _ranges(detections, targets, camera, sizes) -> tuple:
    """The ranges and their sigmas (metres) of the detections that carry them (``range_m``,
    ``range_sigma_m``), or whose target has a size in ``sizes`` and that carry a box, and the
    size's height each was measured with; () when none can."""
    given = _given_ranges(detections)
    if not (sizes and any(t in sizes for t in targets)):
        return () if given is None else given
    boxed = [i for i, d in enumerate(detections) if getattr(d, "box", None) is not None]
    out = np.full((3, len(targets)), np.nan)
    if boxed:
        extents, lines = detection_extents([detections[i] for i in boxed])
        nan = (np.nan, np.nan)
        size = np.array([sizes.get(targets[i], nan) for i in boxed], dtype=float)
        found = apparent_ranges(extents, size, camera, whole_lines=lines)
        out[:, boxed] = (
            found.range,
            found.sigma,
            np.where(np.isfinite(found.range), size[:, 1], np.nan),
        )
    if given is not None:
        out[:, np.isfinite(given[0])] = np.nan
        out[:2] = np.where(np.isfinite(given[0]), given, out[:2])
    return out[0], out[1], out[2]


def _given_ranges(detections) -> tuple[np.ndarray, np.ndarray] | None:
    """The ranges the detections carry (``range_m``, ``range_sigma_m``, metres; data that
    come as bearings and ranges), NaN where one carries none; None when none does."""
    values = [(getattr(d, "range_m", None), getattr(d, "range_sigma_m", None)) for d in detections]
    if all(r is None for r, _ in values):
        return None
    out = np.full((2, len(values)), np.nan)
    for i, (r, sigma) in enumerate(values):
        if r is None:
            continue
        if not (
            np.isfinite(r) and r > 0 and sigma is not None and np.isfinite(sigma) and sigma > 0
        ):
            raise ValueError(
                f"The parameter `detections[{i}]` must carry a positive finite `range_m` and "
                f"`range_sigma_m` (metres), got {r!r} and {sigma!r}"
            )
        out[:, i] = r, sigma
    return out[0], out[1]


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


def mark_ranges(sightings: Sightings, index, detections, marks) -> tuple[np.ndarray, np.ndarray]:
    """The ranges (and their sigmas, metres) of ``detections`` as ranges to ``marks``
    (broadcastable index arrays; ``index`` a :class:`~vislandmark.pose.index.MarkIndex`): a
    range measured with the target's size scaled by the mark's own size's height over it, where
    the mark has one; NaN where no range was measured."""
    own = index.size_height[marks]
    used = sightings.size_height[detections]
    scale = np.where(np.isfinite(own) & np.isfinite(used), own / np.where(used > 0, used, 1.0), 1.0)
    return sightings.range[detections] * scale, sightings.range_sigma[detections] * scale


def paired_measurements(pairs, sightings: Sightings, index, camera: Camera, model) -> dict:
    """The measurements of ``pairs`` ((detection, mark index) tuples) as
    :meth:`~vislandmark.tracking.PoseFilter.update_many` takes them, by keyword: each
    detection's bearing, elevation and range with its mark's place, height and their
    uncertainties (``index``, a :class:`~vislandmark.pose.index.MarkIndex`), the camera's
    mount height and the noise of ``model`` (an
    :class:`~vislandmark.tracking.AssociationModel`)."""
    dets = np.array([d for d, _ in pairs], dtype=np.int64)
    marks = np.array([m for _, m in pairs], dtype=np.int64)
    ranges, range_sigma = mark_ranges(sightings, index, dets, marks)
    return {
        "bearings": sightings.bearing[dets],
        "marks_xy": index.xy[marks],
        "sigma": model.sigma,
        "elevations": sightings.elevation[dets],
        "heights": index.z[marks],
        "camera_height": camera.mount_height,
        "sigma_elevation": model.sigma_elevation,
        "marks_cov": index.cov[marks],
        "height_std": index.z_std[marks],
        "ranges": ranges,
        "range_sigma": range_sigma,
    }
