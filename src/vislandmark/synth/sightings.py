"""A simulated drive's detections associated with its marks by the truth: the survey's input
as a perfect association would give it.

Each mapped mark is projected into every frame with the true pose and the drive's camera
(pan, tilt and mount height); a detection is that mark when it is of the mark's target and its
centre lies within ``tolerance`` pixels of the projection (the nearest mark if several do, the
nearest detection if several claim one mark). The others (false finds, unmapped marks) are left
out.
"""

from __future__ import annotations

import math

import numpy as np

from .._validate import check_number, check_type
from ..mapping import Sighting
from .drive import Drive

TOLERANCE = 4.0
"""Farthest a detection's centre may lie from its mark's projection, pixels."""


def truth_sightings(drive: Drive, detections, *, tolerance: float = TOLERANCE) -> list[Sighting]:
    """The sightings of ``drive``'s detections whose mark the truth tells.

    Parameters
    ----------
    drive : Drive
    detections : sequence of sequences of Detection
        Per frame (as many as the drive has), the recognizer's detections (``target``,
        ``center``).
    tolerance : float, keyword only
        Pixels.

    Returns
    -------
    list of Sighting
        In frame order; ``mark`` is the map id, ``bearing`` and ``elevation`` are measured
        from the detection's centre with the drive's camera.
    """
    check_type(drive, "drive", Drive)
    tolerance = check_number(tolerance, "tolerance", low=0.0)
    detections = list(detections)
    if len(detections) != len(drive):
        raise ValueError(
            f"The parameter `detections` must hold one list per frame ({len(drive)}), "
            f"got {len(detections)}"
        )
    marks = drive.mark_map().marks
    camera = drive.camera
    xyz = np.array([[m.x, m.y, m.height if m.height is not None else 0.0] for m in marks])
    out: list[Sighting] = []
    for frame, (pose, found) in enumerate(zip(drive.truth, detections)):
        if not found:
            continue
        x, y, heading = (float(v) for v in pose)
        c, s = math.cos(heading), math.sin(heading)
        dx, dy = xyz[:, 0] - x, xyz[:, 1] - y
        local = np.column_stack([c * dx + s * dy, -s * dx + c * dy, xyz[:, 2]])
        uv = camera.project(local, height=camera.mount_height)
        centres = np.array([d.center for d in found], dtype=float).reshape(-1, 2)
        gap = np.hypot(*(centres[:, None, :] - uv[None, :, :]).transpose(2, 0, 1))
        gap = np.where(np.isfinite(gap), gap, np.inf)
        for k, d in enumerate(found):
            gap[k, [m.target != d.target or not m.faces(x, y) for m in marks]] = np.inf
        taken: dict[int, int] = {}
        for k in range(len(found)):
            j = int(np.argmin(gap[k]))
            if gap[k, j] <= tolerance and (j not in taken or gap[k, j] < gap[taken[j], j]):
                taken[j] = k
        for j, k in sorted(taken.items(), key=lambda item: item[1]):
            u, v = found[k].center
            bearing = float(camera.bearing(u, v))
            elevation = float(camera.elevations(np.array([u]), np.array([v]))[0])
            out.append(Sighting(frame, marks[j].id, marks[j].target, bearing, elevation))
    return out
