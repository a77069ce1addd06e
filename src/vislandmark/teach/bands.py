"""The bands of the example: every row band and every column band of the mark, each an
identifier that must be found around a find with nothing beside it (thesis §7.1.2, Fig. 7.3).

The lines of the box that carry the same edge sequence at the same places form a band (the
rows across one row of a pattern of cells, the columns across one column, the rows across the
card above and below it). Lines where a weak edge of a band drops out carry a shorter sequence
among the band's lines; they join the band, whose identifier is then the edges they share. Each
band becomes a :class:`~vislandmark.targets.Band`: its area reaches the band's lines and edges
around the horizontal find, and its clearance rejects a find with an extra feature beside it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..extraction.edges import Edges
from ..targets import AXES, Band, Identifier
from .candidates import STEADY, TeachMargins, _identifier

CLEAR = 0.5
"""Clearance of a taught band: the fraction of the horizontal find's width beside the band's
outermost edges on its lines where no other edge may lie."""
MAX_BANDS = 8
"""Most bands taught along each axis (those on the most lines)."""
MIN_BAND_LINES = 3
"""Lines of the box a band needs, and lines a find of it needs."""
MIN_BAND_EDGES = 3
"""Edges a band needs: two edges on a line are the card's sides, which a roll of the mark
soon crosses with its cells' edges."""


@dataclass(frozen=True, eq=False)
class ExampleBand:
    """A band of the example: its axis, its identifier, and where it lies there (first and
    last edge position, first and last line, pixels)."""

    axis: str
    identifier: Identifier
    span: tuple[float, float, float, float]


def example_bands(edges: Edges, margins: TeachMargins) -> list[ExampleBand]:
    """The bands of the box along the axis of ``edges`` (the box's edges on the first
    example), those on the most lines first."""
    groups = _groups(edges)
    out = []
    for directions, members in _merged(edges, groups):
        if len(directions) < MIN_BAND_EDGES:
            continue
        index = np.array(members)
        pos = edges.pos[index].astype(float)
        identifier = _identifier(
            directions,
            pos,
            edges.contrast[index].astype(float),
            edges.level[index].astype(float),
            margins,
            MIN_BAND_LINES,
        )
        if identifier is None:
            continue
        exclusive = _exclusive(edges, index)
        lines = edges.line[index[:, 0]]
        span = (float(pos.min()), float(pos.max()), float(lines.min()), float(lines.max()))
        out.append(
            ExampleBand(
                edges.axis,
                Identifier(identifier.edges, 1, MIN_BAND_LINES, exclusive),
                span,
            )
        )
    return out[:MAX_BANDS]


def band_checks(
    bands: list[ExampleBand], horizontal_span: tuple[float, float, float, float]
) -> tuple[Band, ...]:
    """The bands as a target's, around a horizontal find of ``horizontal_span`` (first and
    last edge position, first and last row, on the example): each band's margin holds its
    edges and lines around the find, +25 % of its width."""
    fx0, fx1, fy0, fy1 = horizontal_span
    width = max(fx1 - fx0, 1.0)
    out = []
    for band in bands:
        p0, p1, l0, l1 = band.span
        x0, x1, y0, y1 = (p0, p1, l0, l1) if band.axis == AXES[0] else (l0, l1, p0, p1)
        need = max(fx0 - x0, x1 - fx1, fy0 - y0, y1 - fy1, 0.0) / width
        ident = band.identifier
        margin = round(need + 0.25, 2)
        out.append(
            Band(
                band.axis,
                Identifier(ident.edges, ident.step, ident.min_lines, ident.exclusive, margin),
                CLEAR,
            )
        )
    return tuple(out)


def _groups(edges: Edges) -> list[tuple[tuple[int, ...], np.ndarray, list[np.ndarray]]]:
    """(directions, positions, members) of the lines of two or more edges that carry the same
    directions within :data:`STEADY` pixels of the first such line's positions; members holds
    each line's edge indices."""
    lines, start = np.unique(edges.line, return_index=True)
    stop = np.append(start[1:], len(edges)).astype(int)
    groups: list[tuple[tuple[int, ...], np.ndarray, list[np.ndarray]]] = []
    for a, b in zip(start.tolist(), stop.tolist()):
        if b - a < 2:
            continue
        directions = tuple(edges.direction[a:b].tolist())
        pos = edges.pos[a:b].astype(float)
        for dirs, ref, members in groups:
            if dirs == directions and np.all(np.abs(pos - ref) <= STEADY):
                members.append(np.arange(a, b))
                break
        else:
            groups.append((directions, pos, [np.arange(a, b)]))
    return [g for g in groups if len(g[2]) >= MIN_BAND_LINES]


def _merged(edges: Edges, groups) -> list[tuple[tuple[int, ...], list[np.ndarray]]]:
    """The bands: each group, with the lines of a shorter group among its lines whose edges
    it holds joined to it, its edges then those they share; most lines first."""
    order = sorted(range(len(groups)), key=lambda g: -len(groups[g][0]))
    bands: list[list] = []  # [directions, positions, members]
    for g in order:
        directions, pos, members = groups[g]
        middle = float(np.median([edges.line[m[0]] for m in members]))
        for band in bands:
            taken = _within(directions, pos, band[0], band[1])
            lines = [edges.line[m[0]] for m in band[2]]
            if taken is None or not min(lines) <= middle <= max(lines):
                continue
            band[0] = directions
            band[1] = pos
            band[2] = [m[taken] for m in band[2]] + members
            break
        else:
            bands.append([directions, pos, list(members)])
    bands.sort(key=lambda b: -len(b[2]))
    return [(tuple(b[0]), b[2]) for b in bands]


def _within(directions, pos, longer_directions, longer_pos) -> np.ndarray | None:
    """Which of the longer sequence's edges match the shorter one's, in order, each of the
    same direction within :data:`STEADY` pixels; None when they do not all match."""
    if len(directions) >= len(longer_directions):
        return None
    taken = []
    j = 0
    for d, p in zip(directions, pos):
        while j < len(longer_directions) and not (
            longer_directions[j] == d and abs(longer_pos[j] - p) <= STEADY
        ):
            j += 1
        if j == len(longer_directions):
            return None
        taken.append(j)
        j += 1
    return np.array(taken)


def _exclusive(edges: Edges, index: np.ndarray) -> bool:
    """Whether no line of the band has an edge between its outermost band edges other than
    the band's."""
    base = edges.key[index[:, 0]] - edges.pos[index[:, 0]]
    inside = np.searchsorted(edges.key, base + edges.pos[index[:, -1]], side="right")
    inside -= np.searchsorted(edges.key, base + edges.pos[index[:, 0]], side="left")
    return bool(np.all(inside == index.shape[1]))
