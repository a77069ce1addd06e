"""The decision (thesis §5.2, §7.1.2, Fig. 5.6 step 6): geometry checks, duplicates, order.

A candidate of a target with vertical identifiers needs a vertical find; the union of both
finds, the extent, must have the target's aspect ratio; the detection's centre is the target's
anchor in its extent, turned with the mark's roll (read from the slope of the horizontal
find); of the detections of one target whose horizontal find's middle lies in a better one's
box only the better is kept; the rest are ranked, most lines first.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..targets import Target
from .clustering import Candidates
from .vertical import VerticalFind

THESIS_PIXEL_ASPECT = (240 / math.tan(math.radians(11.65))) / (256 / math.tan(math.radians(15.4)))
"""fy / fx of the thesis's camera (512 x 480 pixels over 30.8° x 23.3°): the width of its
pixels over their height, about 1.252."""


@dataclass(frozen=True)
class Detection:
    """One recognised target.

    Attributes
    ----------
    target : str
        The target's name.
    box : (float, float, float, float)
        (x0, y0, x1, y1), pixels: the outermost matched edges (sub-pixel) and the outer
        boundaries of the first and last lines of the horizontal find (line ∓ 0.5).
    center : (float, float)
        (u, v), pixels, sub-pixel: the mark's reference point, the target's ``anchor``
        (fractions of the extent's width and height) placed in ``extent``; on a rolled
        mark, in the extent the level mark would have, turned with it.
    lines : dict
        ``{"horizontal": N, "vertical": M}``: lines that carried each identifier's feature.
    alternative : int
        Which horizontal identifier of the target matched (its index in the file).
    vertical_alternative : int or None
        Which vertical identifier verified it; None for targets without one.
    extent : (float, float, float, float)
        (x0, y0, x1, y1), pixels: the union of the horizontal and vertical finds' boxes (the
        horizontal find's box for a target without vertical identifiers).
    """

    target: str
    box: tuple[float, float, float, float]
    center: tuple[float, float]
    lines: dict[str, int]
    alternative: int = 0
    vertical_alternative: int | None = None
    extent: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    @property
    def score(self) -> int:
        """Lines found by both identifiers: the ranking key (more is better)."""
        return self.lines["horizontal"] + self.lines["vertical"]

    def to_json(self) -> dict:
        """The detection as an object of the detection JSON line: target, center, box, extent
        (pixels, rounded to 0.01), lines and alternative; see ``docs/formats.md``, *The
        detection JSON line*."""
        return {
            "target": self.target,
            "center": [round(self.center[0], 2), round(self.center[1], 2)],
            "box": [round(v, 2) for v in self.box],
            "extent": [round(v, 2) for v in self.extent],
            "lines": dict(self.lines),
            "alternative": self.alternative,
        }


def decide(
    candidates: Candidates,
    refined: np.ndarray,
    vertical: dict[int, VerticalFind],
    targets: Sequence[Target],
    horizontal: Sequence[tuple[int, int]],
    *,
    pixel_aspect: float = THESIS_PIXEL_ASPECT,
) -> list[Detection]:
    """The detections of one frame, best first.

    Parameters
    ----------
    candidates : Candidates
        The horizontal candidates.
    refined : ndarray, shape (N, 6)
        Their boxes and centres, (x0, y0, x1, y1, u, v) pixels.
    vertical : dict
        Candidate -> its vertical find, from
        :func:`~vislandmark.recognition.vertical.vertical_evidence`.
    targets : sequence of Target
        The recognizer's targets.
    horizontal : sequence of (int, int)
        (target, alternative) of each horizontal identifier (a candidate's ``ident``).
    pixel_aspect : float
        The camera's pixels' width over their height (fy / fx): how a roll of the mark
        shows in the image (the anchor of a rolled mark, :func:`_anchored`).

    Returns
    -------
    list of Detection
        Most lines first, then by target name and centre; no horizontal find whose middle lies
        inside (or within a pixel of) the box of a better detection of the same target.
    """
    rows = refined.tolist()
    ident, n_lines = candidates.ident, candidates.n_lines
    order = sorted(range(len(ident)), key=lambda k: (ident[k], -n_lines[k]))
    found: list[Detection] = []
    boxes_of: dict[str, list[tuple[float, float, float, float]]] = {}
    for k in order:
        index, alternative = horizontal[ident[k]]
        target = targets[index]
        row = rows[k]
        box = (row[0], row[1], row[2], row[3])
        name = target.name
        better = boxes_of.get(name)
        if better is not None and _inside_any(
            (box[0] + box[2]) * 0.5, (box[1] + box[3]) * 0.5, better
        ):
            continue
        if target.vertical:
            v = vertical.get(k)
            if v is None:
                continue
            v_lines, v_alt, v_box = v
            extent = (
                min(box[0], v_box[0]),
                min(box[1], v_box[1]),
                max(box[2], v_box[2]),
                max(box[3], v_box[3]),
            )
        else:
            v_lines, v_alt, v_box, extent = 0, None, None, box
        if not _fits_aspect(target, extent):
            continue
        detection = Detection(
            name,
            box,
            _anchored(target.anchor, extent, row[6], box, v_box, pixel_aspect),
            {"horizontal": n_lines[k], "vertical": v_lines},
            alternative,
            v_alt,
            extent,
        )
        found.append(detection)
        if better is None:
            boxes_of[name] = [box]
        else:
            better.append(box)
    return _ranked(found)


_STEEPEST = math.tan(math.radians(30.0))


def _anchored(
    anchor: tuple[float, float],
    extent: tuple[float, float, float, float],
    slope: float,
    box: tuple[float, float, float, float],
    v_box: tuple[float, float, float, float] | None,
    aspect: float,
) -> tuple[float, float]:
    """The target's anchor on a mark rolled in its plane, pixels.

    The roll θ follows from the horizontal find's ``slope`` (pixels along the row per row
    down) and the pixels' ``aspect`` (width over height): tan θ = aspect · slope. Each find
    is a band of lines crossing a rolled rectangle of the mark: the horizontal find's rows
    cross its two sides, the vertical find's columns its top and bottom. Their boxes give
    the rectangles' sizes and centres as the level mark would show them; the anchor is
    placed in their union there and turned back with the mark (``v_box`` None: the
    horizontal find alone). A level find (slope 0) gives the anchor in the axis-aligned
    ``extent``, to the bit, and so does one steeper than 30°: far beyond the rolls a band of
    lines carries, such a slope comes from perspective or clutter, not from a roll.
    """
    fx, fy = anchor
    tan = aspect * slope
    if slope == 0.0 or abs(tan) > _STEEPEST:
        return (
            extent[0] + fx * (extent[2] - extent[0]),
            extent[1] + fy * (extent[3] - extent[1]),
        )
    cos = 1.0 / math.sqrt(1.0 + tan * tan)
    sin = tan * cos
    m, s = abs(slope), abs(sin)
    # the rows cross both sides over h·cos − w·|sin|·aspect rows, each w / cos long
    width, height = box[2] - box[0], box[3] - box[1]
    w_h = max(width - m * height, 0.0) * cos
    h_h = (height + w_h * s * aspect) / cos
    u, v = (box[0] + box[2]) * 0.5, (box[1] + box[3]) * 0.5
    px = py = w_v = h_v = 0.0
    if v_box is not None:
        # the columns cross top and bottom over w·cos − h·|sin| / aspect columns, h / cos long
        width, height = v_box[2] - v_box[0], v_box[3] - v_box[1]
        h_v = max(height - aspect * aspect * m * width, 0.0) * cos
        w_v = (width + h_v * s / aspect) / cos
        du, dv = (v_box[0] + v_box[2]) * 0.5 - u, (v_box[1] + v_box[3]) * 0.5 - v
        # the level offset of the vertical find from the horizontal one (the roll undone)
        px, py = cos * du - sin / aspect * dv, aspect * sin * du + cos * dv
    x0, x1 = min(-w_h * 0.5, px - w_v * 0.5), max(w_h * 0.5, px + w_v * 0.5)
    y0, y1 = min(-h_h * 0.5, py - h_v * 0.5), max(h_h * 0.5, py + h_v * 0.5)
    qx, qy = x0 + fx * (x1 - x0), y0 + fy * (y1 - y0)
    return u + cos * qx + sin / aspect * qy, v - aspect * sin * qx + cos * qy


def _fits_aspect(target: Target, extent: tuple[float, float, float, float]) -> bool:
    """Whether height / width of ``extent`` lies in the target's aspect range (if it has one)."""
    if target.geometry.aspect is None:
        return True
    aspect = (extent[3] - extent[1]) / max(extent[2] - extent[0], 1e-9)
    low, high = target.geometry.aspect
    return low <= aspect <= high


def _ranked(found: list[Detection]) -> list[Detection]:
    """Resolve duplicates of one target (a find's middle inside a better find's box), sort."""
    ranked = sorted(found, key=lambda d: (-d.score, d.target, d.center))
    kept: list[Detection] = []
    boxes_of: dict[str, list[tuple[float, float, float, float]]] = {}
    for det in ranked:
        box = det.box
        better = boxes_of.get(det.target)
        if better is None:
            boxes_of[det.target] = [box]
        elif _inside_any((box[0] + box[2]) * 0.5, (box[1] + box[3]) * 0.5, better):
            continue
        else:
            better.append(box)
        kept.append(det)
    return kept


def _inside_any(u: float, v: float, boxes: Sequence[tuple[float, float, float, float]]) -> bool:
    """Whether the point (u, v) lies in (or within a pixel of) one of the boxes."""
    for x0, y0, x1, y1 in boxes:
        if x0 - 1 <= u <= x1 + 1 and y0 - 1 <= v <= y1 + 1:
            return True
    return False
