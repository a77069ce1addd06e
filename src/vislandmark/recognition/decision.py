"""The decision (§5.2, §7.1.2, Fig. 5.6 step 6): geometry, one detection a place, conflicts.

A candidate of a target with vertical identifiers needs a vertical find; the union of both
finds, the extent, must have the target's aspect ratio; the detection's centre is the target's
anchor in its extent, turned with the mark's roll (read from the slope of the horizontal
find). One object is one detection (§5.2): the finds of one target whose extents overlap, or
that share their vertical find, are merged into the best of them, which carries the lines of
all; where two targets' detections overlap, each names the other in ``conflicts``, so that
whoever uses them can take at most one. The detections are ranked, most lines first.
"""

from __future__ import annotations

import dataclasses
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
        ``{"horizontal": N, "vertical": M}``: lines that carried each identifier's feature,
        over all the finds merged into the detection (the horizontal finds' lines added up,
        and those of its distinct vertical finds).
    alternative : int
        Which horizontal identifier of the target matched (its index in the file).
    vertical_alternative : int or None
        Which vertical identifier verified it; None for targets without one.
    extent : (float, float, float, float)
        (x0, y0, x1, y1), pixels: the union of the horizontal and vertical finds' boxes (the
        horizontal find's box for a target without vertical identifiers).
    conflicts : tuple of int
        Indexes, in the same :class:`~vislandmark.recognition.Recognition`'s ``detections``,
        of the other targets' detections whose extents overlap this one's: two targets fired
        on one place, and at most one of them is right. Empty when none does.
    """

    target: str
    box: tuple[float, float, float, float]
    center: tuple[float, float]
    lines: dict[str, int]
    alternative: int = 0
    vertical_alternative: int | None = None
    extent: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    conflicts: tuple[int, ...] = ()

    @property
    def score(self) -> int:
        """Lines found by both identifiers: the ranking key (more is better)."""
        return self.lines["horizontal"] + self.lines["vertical"]

    def to_json(self) -> dict:
        """The detection as an object of the detection JSON line: target, center, box, extent
        (pixels, rounded to 0.01), lines, alternative and conflicts; see ``docs/formats.md``,
        *The detection JSON line*."""
        return {
            "target": self.target,
            "center": [round(self.center[0], 2), round(self.center[1], 2)],
            "box": [round(v, 2) for v in self.box],
            "extent": [round(v, 2) for v in self.extent],
            "lines": dict(self.lines),
            "alternative": self.alternative,
            "conflicts": list(self.conflicts),
        }


def decide(
    candidates: Candidates,
    refined: np.ndarray,
    vertical: dict[int, VerticalFind],
    targets: Sequence[Target],
    horizontal: Sequence[tuple[int, int]],
    *,
    pixel_aspect: float = THESIS_PIXEL_ASPECT,
    rejected: frozenset[int] = frozenset(),
) -> list[Detection]:
    """The detections of one frame, best first: one per place and target.

    Parameters
    ----------
    candidates : Candidates
        The horizontal candidates.
    refined : ndarray, shape (N, 7)
        Their boxes, centres and slopes, (x0, y0, x1, y1, u, v, slope) pixels.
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
    rejected : frozenset of int
        Candidates that miss one of their target's bands
        (:func:`~vislandmark.recognition.bands.failing_bands`): none of them is a detection.

    Returns
    -------
    list of Detection
        Most lines first, then by target name and centre. The finds of one target whose
        extents overlap, or that share their vertical find, are one detection: the best of
        them, with the lines of all (:func:`_merged`). A detection whose extent overlaps
        another target's detection names it in ``conflicts``.
    """
    rows = refined.tolist()
    ident, n_lines = candidates.ident, candidates.n_lines
    found: list[Detection] = []
    shared: list[tuple | None] = []  # (alternative, box) of each one's vertical find
    for k in range(len(ident)):
        if k in rejected:
            continue
        index, alternative = horizontal[ident[k]]
        target = targets[index]
        row = rows[k]
        box = (row[0], row[1], row[2], row[3])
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
        found.append(
            Detection(
                target.name,
                box,
                _anchored(target.anchor, extent, row[6], box, v_box, pixel_aspect),
                {"horizontal": n_lines[k], "vertical": v_lines},
                alternative,
                v_alt,
                extent,
            )
        )
        shared.append(None if v_box is None else (v_alt, v_box))
    return _with_conflicts(_merged(found, shared))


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
    """Most lines first, then by target name and centre."""
    return sorted(found, key=lambda d: (-d.score, d.target, d.center))


def _merged(found: list[Detection], shared: list) -> list[Detection]:
    """One detection per place and target (thesis §5.2: one object per place), best first.

    Taken best first, a find joins the first better one of its target whose extent it
    overlaps (finds that share their vertical find overlap: each extent holds it); otherwise
    it stands for a place of its own. The detection of a place is its best find, with the
    lines of all that joined it: the horizontal finds' lines added up, and those of its
    distinct vertical finds (``shared``: each find's vertical find, (alternative, box), or
    None).
    """
    if len({d.target for d in found}) == len(found):  # one find a target: nothing to join
        return _ranked(found)
    order = sorted(
        range(len(found)), key=lambda i: (-found[i].score, found[i].target, found[i].center)
    )
    kept: dict[str, list[list]] = {}  # target -> [[detection, lines, vertical, finds], ...]
    places: list[list] = []
    joined = False
    for i in order:
        det = found[i]
        place = next(
            (p for p in kept.get(det.target, ()) if _overlap(p[0].extent, det.extent)), None
        )
        if place is None:
            place = [det, det.lines["horizontal"], det.lines["vertical"], {shared[i]}]
            kept.setdefault(det.target, []).append(place)
            places.append(place)
            continue
        joined = True
        place[1] += det.lines["horizontal"]
        if shared[i] not in place[3]:
            place[2] += det.lines["vertical"]
            place[3].add(shared[i])
    if not joined:
        return [p[0] for p in places]
    return _ranked(
        [
            p[0]
            if len(p) == 4 and (p[1], p[2]) == (p[0].lines["horizontal"], p[0].lines["vertical"])
            else dataclasses.replace(p[0], lines={"horizontal": p[1], "vertical": p[2]})
            for p in places
        ]
    )


def _with_conflicts(found: list[Detection]) -> list[Detection]:
    """The detections, each with the indexes of the other targets' detections whose extents
    overlap its own (``Detection.conflicts``)."""
    if len({d.target for d in found}) < 2:
        return found
    clashes: list[list[int]] = [[] for _ in found]
    by_left = sorted(range(len(found)), key=lambda i: found[i].extent[0])
    for a, i in enumerate(by_left):  # a sweep from the left: only extents that reach i's
        right = found[i].extent[2]
        for j in by_left[a + 1 :]:
            if found[j].extent[0] >= right:
                break
            if found[j].target != found[i].target and _overlap(found[i].extent, found[j].extent):
                clashes[i].append(j)
                clashes[j].append(i)
    return [
        dataclasses.replace(d, conflicts=tuple(sorted(clash))) if clash else d
        for d, clash in zip(found, clashes)
    ]


def _overlap(a: tuple[float, float, float, float], b: tuple[float, float, float, float]) -> bool:
    """Whether extents (x0, y0, x1, y1) a and b share an area (more than an edge)."""
    return min(a[2], b[2]) > max(a[0], b[0]) and min(a[3], b[3]) > max(a[1], b[1])
