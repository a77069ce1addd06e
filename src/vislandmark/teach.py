"""Teaching an identifier from an example image (thesis §4.1, §5.2, Fig. 5.5, Fig. 6.1).

The thesis's operator read the brightness ratios of a mark off the line display and typed them
into a target file. :func:`teach_target` does the same from a box drawn around the mark: it finds
the edge sequence that repeats across the rows of the box (and across its columns, for the
vertical identifier), takes the strongest edge as the primary one, and sets the distance, ratio,
contrast and level allowances from their spread across the lines, widened by margins for a
change of scale (distance) and of light.
"""

from __future__ import annotations

import dataclasses
import math
from collections import Counter
from dataclasses import dataclass

import cv2
import numpy as np

from ._validate import MAX_PIXELS, check_box, check_image, check_number
from .extraction.edges import Edges, extract_edges
from .extraction.logtable import LogTable
from .targets import EdgeSpec, Geometry, Identifier, Target

MIN_BOX = 9
"""Smallest box side, pixels: the contrast window of eq. 4-7 needs 9."""


@dataclass(frozen=True)
class TeachMargins:
    """How far the taught allowances reach beyond what the example shows.

    Attributes
    ----------
    scale : (float, float)
        Image scale range relative to the example the target must cover (distance allowance
        l1·scale); (0.45, 3.5) covers from 0.3 to 2.2 times the example's distance.
    contrast : float
        Log levels added on each side of the contrasts seen (a change of light leaves a log
        difference unchanged; blur at a smaller scale lowers it).
    contrast_ratio : float
        The lower contrast bound is at most this fraction of the smallest seen.
    level : float
        Log levels added on each side of the relative levels seen.
    ratio : float
        Relative widening of the distance ratios seen.
    slack : float
        Px of eq. 5-8 written into the file, pixels.
    max_edges : int
        Most edges an identifier keeps: the primary, its stronger neighbour, then the strongest
        of the rest (the thesis used four).
    """

    scale: tuple[float, float] = (0.45, 3.5)
    contrast: float = 20.0
    contrast_ratio: float = 0.6
    level: float = 12.0
    ratio: float = 0.15
    slack: float = 3.0
    max_edges: int = 4


def teach_target(
    frame: np.ndarray,
    box: tuple[int, int, int, int],
    name: str,
    *,
    table: LogTable | None = None,
    threshold: int = 40,
    min_contrast: float = 20,
    margins: TeachMargins | None = None,
    description: str = "",
) -> Target:
    """Derive a target from an example of the mark.

    Parameters
    ----------
    frame : ndarray, shape (H, W)
        Grabber readings.
    box : (x0, y0, x1, y1)
        Pixels around the mark (half-open); at least 9 x 9.
    name : str
        The new target's name.
    table, threshold, min_contrast
        As for :class:`~vislandmark.recognition.Recognizer`.
    margins : TeachMargins, optional
        Allowances beyond the example.

    Returns
    -------
    Target
        With a horizontal identifier, and a vertical one where the columns of the box carry a
        repeated sequence of two or more edges.

    Raises
    ------
    TypeError
        The box is not four integers.
    ValueError
        The box is outside the frame or smaller than :data:`MIN_BOX`, or no edge sequence
        repeats on at least 3 of its rows.
    """
    frame = check_image(frame, "frame")
    table = table if table is not None else LogTable.thesis()
    margins = margins if margins is not None else TeachMargins()
    x0, y0, x1, y1 = check_box(box, frame.shape, "box", min_size=MIN_BOX)
    if not isinstance(name, str) or not name.strip() or not name.isprintable():
        raise ValueError(
            f"The parameter `name` must be a non-empty string of printable characters, got {name!r}"
        )
    log = table.apply(frame)
    rows = extract_edges(log, "rows", threshold, min_contrast, roi=(x0, y0, x1, y1))
    horizontal = _teach_identifier(rows, margins, what="rows", min_lines=4)
    if horizontal is None:
        raise ValueError(
            f"no edge sequence repeats on 3 or more rows of the box {(x0, y0, x1, y1)}: "
            f"found {len(rows)} edges; draw the box across the mark, or lower --threshold"
        )
    ident, rows_used = horizontal
    cols = extract_edges(log, "cols", threshold, min_contrast, roi=(x0, y0, x1, y1))
    vertical = _teach_identifier(cols, margins, what="cols", min_lines=3)
    verticals: tuple[Identifier, ...] = ()
    if vertical is not None:
        v_ident, cols_used = vertical
        margin = _vertical_margin(rows, rows_used, cols, cols_used)
        verticals = (dataclasses.replace(v_ident, margin=round(margin, 2)),)
    return Target(
        name=name,
        horizontal=(ident,),
        vertical=verticals,
        geometry=Geometry(),
        description=description or f"taught from a {x1 - x0} x {y1 - y0} px example",
        source="",
    )


def _vertical_margin(
    rows: Edges, rows_used: np.ndarray, cols: Edges, cols_used: np.ndarray
) -> float:
    """The local-area margin that holds the taught column finds around the row find, +25%."""
    row_edges = rows.subset(np.isin(rows.line, rows_used))
    col_edges = cols.subset(np.isin(cols.line, cols_used))
    fx0, fx1 = float(row_edges.pos.min()), float(row_edges.pos.max())
    fy0, fy1 = float(rows_used.min()), float(rows_used.max())
    width, height = max(fx1 - fx0, 1.0), max(fy1 - fy0 + 1, 1.0)
    need_x = max(fx0 - cols_used.min(), cols_used.max() - fx1, 0) / width
    need_y = max(fy0 - col_edges.pos.min(), col_edges.pos.max() - fy1, 0) / height
    return max(0.5, need_x + 0.25, need_y + 0.25)


def _teach_identifier(edges: Edges, margins: TeachMargins, *, what: str, min_lines: int):
    """The repeated sequence of the lines' edges as an Identifier, and the lines carrying it."""
    lines = np.unique(edges.line)
    sequences = {}
    for line in lines:
        on = edges.on_line(int(line))
        if len(on) >= 2:
            sequences[int(line)] = tuple(on.direction.tolist())
    if not sequences:
        return None
    groups = []
    for seq, n in Counter(sequences.values()).items():
        if n < 3:
            continue
        members = np.array([line for line, s in sequences.items() if s == seq])
        pos = np.stack([edges.on_line(int(line)).pos for line in members]).astype(float)
        steady = np.all(np.abs(pos - np.median(pos, axis=0)) <= 3, axis=1)
        if steady.sum() >= 3:
            groups.append((int(steady.sum()) * len(seq) ** 2, seq, members[steady]))
    if not groups:
        return None
    _, best, used = max(groups, key=lambda g: (g[0], len(g[1])))
    k = len(best)
    pos = np.stack([edges.on_line(int(line)).pos for line in used]).astype(float)
    contrast = np.stack([edges.on_line(int(line)).contrast for line in used]).astype(float)
    level = np.stack([edges.on_line(int(line)).level for line in used]).astype(float)

    gap = np.median(np.diff(pos, axis=1), axis=0)
    room = np.minimum(np.r_[np.inf, gap], np.r_[gap, np.inf])
    spacing = float(np.median(gap)) if gap.size else 1.0

    def robustness(j: int) -> float:
        """Contrast, less where a neighbouring edge is near enough to blur into this one."""
        return float(np.median(contrast[:, j]) * min(1.0, room[j] / spacing))

    primary = max(range(k), key=robustness)
    neighbours = [j for j in (primary - 1, primary + 1) if 0 <= j < k]
    second = max(neighbours, key=robustness)
    l1 = np.abs(pos[:, second] - pos[:, primary])
    if np.any(l1 < 1):
        return None
    others = sorted(
        (j for j in range(k) if j not in (primary, second)), key=lambda j: -robustness(j)
    )[: max(0, margins.max_edges - 2)]
    others.sort(key=lambda j: np.median(np.abs(pos[:, j] - pos[:, primary])))
    order = [primary, second, *others]

    specs = []
    for rank, j in enumerate(order):
        c = contrast[:, j]
        c_lo = max(0.0, min(c.min() - margins.contrast, c.min() * margins.contrast_ratio))
        c_hi = min(255.0, c.max() + margins.contrast)
        spec = {"direction": int(best[j]), "contrast": (round(c_lo, 1), round(c_hi, 1))}
        if rank >= 1:
            rel = level[:, j] - level[:, primary]
            spec["side"] = 1 if np.median(pos[:, j] - pos[:, primary]) > 0 else -1
            spec["level"] = (
                round(float(rel.min() - margins.level), 1),
                round(float(rel.max() + margins.level), 1),
            )
        if rank == 1:
            spec["distance"] = (
                float(max(2, math.floor(l1.min() * margins.scale[0]))),
                float(math.ceil(l1.max() * margins.scale[1])),
            )
        elif rank >= 2:
            ratio = np.abs(pos[:, j] - pos[:, primary]) / l1
            spec["ratio"] = (
                round(float(ratio.min() * (1 - margins.ratio)), 3),
                round(float(ratio.max() * (1 + margins.ratio)), 3),
            )
            spec["slack"] = margins.slack
        specs.append(EdgeSpec(**spec))
    contiguous = max(order) - min(order) + 1 == len(order)
    return Identifier(
        edges=tuple(specs), step=1, min_lines=min(min_lines, len(used)), exclusive=contiguous
    ), used


def target_yaml(target: Target) -> str:
    """The target as the text of a target file (see ``docs/formats.md``, *The target file*)."""
    lines = [f"name: {target.name}"]
    if target.description:
        lines.append(f"description: {_quote(target.description)}")
    lines.append("horizontal:")
    lines += _identifiers_yaml(target.horizontal, vertical=False)
    if target.vertical:
        lines.append("vertical:")
        lines += _identifiers_yaml(target.vertical, vertical=True)
    if target.geometry.aspect is not None:
        lines += ["geometry:", f"  aspect: {_range(target.geometry.aspect)}"]
    return "\n".join(lines) + "\n"


def _identifiers_yaml(idents: tuple[Identifier, ...], *, vertical: bool) -> list[str]:
    out = []
    many = len(idents) > 1
    for ident in idents:
        head = "  - " if many else "  "
        body = "    " if many else "  "
        keys = [
            f"step: {ident.step}",
            f"min_lines: {ident.min_lines}",
            f"exclusive: {'true' if ident.exclusive else 'false'}",
        ]
        if vertical:
            keys.append(f"margin: {ident.margin:g}")
        keys.append("edges:")
        out.append(head + keys[0])
        out += [body + k for k in keys[1:]]
        for rank, spec in enumerate(ident.edges):
            fields = []
            if spec.side is not None:
                fields.append(f"side: {'right' if spec.side > 0 else 'left'}")
            if spec.distance is not None:
                fields.append(f"distance: {_range(spec.distance)}")
            if spec.ratio is not None:
                fields.append(f"ratio: {_range(spec.ratio)}")
                fields.append(f"slack: {spec.slack:g}")
            fields.append(f"direction: {'rising' if spec.direction > 0 else 'falling'}")
            fields.append(f"contrast: {_range(spec.contrast)}")
            if spec.level is not None:
                fields.append(f"level: {_range(spec.level)}")
            comment = "  # the primary edge" if rank == 0 else ""
            out.append(f"{body}  - {fields[0]}{comment}")
            out += [f"{body}    {f}" for f in fields[1:]]
    return out


def _range(values) -> str:
    return "[" + ", ".join(f"{v:g}" for v in values) + "]"


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def dim_frame(frame: np.ndarray, table: LogTable, factor: float) -> np.ndarray:
    """The frame as the camera would give it with ``factor`` times the light.

    Each reading is taken to its log level by ``table``, shifted by A·log10(factor) (eq. 4-3,
    A = 148 for the thesis's table unless the table knows its own) and taken back to the nearest
    reading with that level. Readings under the table's floor stay as they are.
    """
    factor = check_number(factor, "factor", low=1e-3, high=1e3)
    if not isinstance(table, LogTable):
        raise TypeError(f"The parameter `table` must be a LogTable, got {type(table).__name__}")
    table.apply(frame)  # refuses a frame whose dtype or readings do not suit the table
    slope = table.coefficients[0] if table.coefficients else 148.0
    levels = table.values.astype(float)
    shifted = np.clip(levels + slope * math.log10(factor), 0, 255)
    readings = np.arange(levels.shape[0])
    increasing = np.maximum.accumulate(levels)
    target = np.searchsorted(increasing, shifted, side="left")
    target = np.clip(target, 0, readings[-1])
    target = np.where(levels < table.floor, readings, target)
    lut = target.astype(frame.dtype)
    return lut[frame] if frame.dtype != np.uint8 else cv2.LUT(frame, lut.astype(np.uint8))


def scaled_frame(frame: np.ndarray, scale: float) -> np.ndarray:
    """The frame resized by ``scale`` (the mark seen from 1/scale the distance)."""
    frame = check_image(frame, "frame")
    scale = check_number(scale, "scale", low=0.05, high=20)
    height, width = frame.shape
    size = (max(1, round(width * scale)), max(1, round(height * scale)))
    if size[0] * size[1] > MAX_PIXELS:
        raise ValueError(
            f"The parameter `scale` = {scale:g} would make a {size[0]} x {size[1]} frame; at most "
            f"{MAX_PIXELS} pixels are accepted"
        )
    interpolation = cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR
    return cv2.resize(frame, size, interpolation=interpolation)
