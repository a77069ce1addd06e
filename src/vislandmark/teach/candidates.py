"""Candidate identifiers from the edges in the box: the sequences that repeat across its lines,
every run of consecutive edges of them, measured on each line that carries it (thesis §5.1,
§5.2, eq. 5-8)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..extraction.edges import Edges
from ..matching.match import match_identifier
from ..targets import EdgeSpec, Identifier

STEADY = 3
"""Pixels an edge may move from its median position across the lines of a pattern."""


@dataclass(frozen=True)
class TeachMargins:
    """How far the taught allowances reach beyond what the examples show.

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
        Most edges a candidate identifier has (the thesis used up to four).
    """

    scale: tuple[float, float] = (0.45, 3.5)
    contrast: float = 20.0
    contrast_ratio: float = 0.6
    level: float = 12.0
    ratio: float = 0.15
    slack: float = 3.0
    max_edges: int = 5


@dataclass(frozen=True, eq=False)
class _Candidate:
    """A candidate identifier: its edges' directions in line order, the identifier, the lines
    that carry it (of all examples), its span on the first example's lines (first and last
    edge position, first and last line, pixels) and the narrowest median gap between two of
    its neighbouring edges there, pixels; ``run``, the first and last line of its longest run of
    neighbouring lines there (one find is one such run)."""

    directions: tuple[int, ...]
    identifier: Identifier
    lines: int
    span: tuple[float, float, float, float]
    gap: float
    run: tuple[float, float]

    @property
    def size(self) -> int:
        return len(self.directions)


def _candidates(edges: list[Edges], margins: TeachMargins, *, min_lines: int) -> list[_Candidate]:
    """Every run of 2 to ``max_edges`` consecutive edges of the sequences that repeat on the
    first example's lines, measured on every line of every example that carries it."""
    templates = {}
    for directions, positions in _patterns(edges[0]):
        k = len(directions)
        for a in range(k):
            for b in range(a + 2, min(k, a + margins.max_edges) + 1):
                key = (directions[a:b], tuple(np.round(positions[a:b] / 2).astype(int).tolist()))
                templates.setdefault(key, (directions[a:b], positions[a:b]))
    out = []
    for directions, positions in templates.values():
        first = _measure(edges[0], directions, positions)
        if first[0].shape[0] < 3:
            continue
        identifier = _identifier(directions, *first[1:], margins, min_lines)
        if identifier is None:
            continue
        pooled = [first]
        for other in edges[1:]:
            pooled.append(_measure_like(other, identifier, directions))
        stacked = [np.concatenate([p[i] for p in pooled]) for i in range(4)]
        if len(pooled) > 1:
            identifier = _identifier(directions, *stacked[1:], margins, min_lines)
            if identifier is None:
                continue
        lines, pos = first[0], first[1]
        span = (float(pos.min()), float(pos.max()), float(lines.min()), float(lines.max()))
        gap = float(np.median(np.diff(pos, axis=1), axis=0).min())
        breaks = np.flatnonzero(np.diff(lines) > 1)
        starts, stops = np.r_[0, breaks + 1], np.r_[breaks, len(lines) - 1]
        longest = int(np.argmax(stops - starts))
        run = (float(lines[starts[longest]]), float(lines[stops[longest]]))
        out.append(_Candidate(directions, identifier, int(stacked[0].shape[0]), span, gap, run))
    out.sort(key=lambda c: -c.lines * c.size)
    return out[:48]


def _patterns(edges: Edges) -> list[tuple[tuple[int, ...], np.ndarray]]:
    """(directions, median positions) of each edge sequence found, with every edge within
    :data:`STEADY` pixels of its median position, on 3 or more lines."""
    lines, start = np.unique(edges.line, return_index=True)
    stop = np.append(start[1:], len(edges)).astype(int)
    groups: dict[tuple[int, ...], list[int]] = {}
    for a, b in zip(start.tolist(), stop.tolist()):
        if b - a >= 2:
            groups.setdefault(tuple(edges.direction[a:b].tolist()), []).append(a)
    out = []
    for directions, firsts in groups.items():
        if len(firsts) < 3:
            continue
        index = np.asarray(firsts)[:, None] + np.arange(len(directions))
        pos = edges.pos[index].astype(float)
        steady = np.all(np.abs(pos - np.median(pos, axis=0)) <= STEADY, axis=1)
        if steady.sum() >= 3:
            out.append((directions, np.median(pos[steady], axis=0)))
    return out


def _measure(edges: Edges, directions: tuple[int, ...], positions: np.ndarray):
    """(lines, pos, contrast, level) of the lines carrying the edges ``directions`` within
    :data:`STEADY` pixels of ``positions``, with no other edge between them; the arrays are
    (L, m), the edges in line order."""
    m = len(directions)
    lines = np.unique(edges.line)
    row = np.searchsorted(lines, edges.line)
    index = np.full((lines.shape[0], m), -1, np.intp)
    for j in range(m):
        distance = np.abs(edges.pos - positions[j])
        near = np.flatnonzero((edges.direction == directions[j]) & (distance <= STEADY))
        near = near[np.lexsort((distance[near], row[near]))]
        rows, first = np.unique(row[near], return_index=True)
        index[rows, j] = near[first]
    full = (index >= 0).all(axis=1)
    index, lines = index[full], lines[full]
    return _gathered(edges, lines, index)


def _measure_like(edges: Edges, identifier: Identifier, directions: tuple[int, ...]):
    """:func:`_measure` on another example: the lines where ``identifier``, with its contrast,
    level and distance allowances opened, finds the same sequence (one find per line)."""
    loose = []
    for spec in identifier.edges:
        loose.append(
            EdgeSpec(
                direction=spec.direction,
                contrast=(0.0, 255.0),
                side=spec.side,
                distance=None if spec.distance is None else (2.0, float(edges.line_length)),
                ratio=None if spec.ratio is None else (spec.ratio[0] * 0.7, spec.ratio[1] * 1.4),
                slack=spec.slack,
            )
        )
    found = match_identifier(
        edges, Identifier(tuple(loose), step=1, min_lines=1, exclusive=True), engine="numpy"
    )
    lines, first = np.unique(found.line, return_index=True)
    index = found.index[first]
    index = np.take_along_axis(index, np.argsort(edges.pos[index], axis=1), axis=1)
    if index.shape[0] and tuple(edges.direction[index[0]].tolist()) != directions:
        return _gathered(edges, lines[:0], index[:0])
    return _gathered(edges, lines, index)


def _gathered(edges: Edges, lines: np.ndarray, index: np.ndarray):
    pos = edges.pos[index].astype(float)
    ordered = np.all(np.diff(pos, axis=1) > 0, axis=1) if pos.shape[0] else np.ones(0, bool)
    if pos.shape[0]:
        base = edges.key[index[:, 0]] - edges.pos[index[:, 0]]
        inside = np.searchsorted(edges.key, base + edges.pos[index[:, -1]], side="right")
        inside -= np.searchsorted(edges.key, base + edges.pos[index[:, 0]], side="left")
        ordered &= inside == index.shape[1]
    index = index[ordered]
    return (
        lines[ordered],
        pos[ordered],
        edges.contrast[index].astype(float),
        edges.level[index].astype(float),
    )


def _identifier(
    directions: tuple[int, ...],
    pos: np.ndarray,
    contrast: np.ndarray,
    level: np.ndarray,
    margins: TeachMargins,
    min_lines: int,
) -> Identifier | None:
    """The identifier of the measured edges (columns of the (L, m) arrays, in line order):
    the most robust edge is the primary, its stronger neighbour the second, the rest by
    distance; allowances from the spread over the lines and ``margins``."""
    k = len(directions)
    gap = np.median(np.diff(pos, axis=1), axis=0)
    room = np.minimum(np.r_[np.inf, gap], np.r_[gap, np.inf])
    spacing = float(np.median(gap))

    def robustness(j: int) -> float:
        """Contrast, less where a neighbouring edge is near enough to blur into this one."""
        return float(np.median(contrast[:, j]) * min(1.0, room[j] / spacing))

    primary = max(range(k), key=robustness)
    second = max((j for j in (primary - 1, primary + 1) if 0 <= j < k), key=robustness)
    l1 = np.abs(pos[:, second] - pos[:, primary])
    if np.any(l1 < 1):
        return None
    others = sorted(
        (j for j in range(k) if j not in (primary, second)),
        key=lambda j: np.median(np.abs(pos[:, j] - pos[:, primary])),
    )
    specs = []
    for rank, j in enumerate([primary, second, *others]):
        c = contrast[:, j]
        c_lo = max(0.0, min(c.min() - margins.contrast, c.min() * margins.contrast_ratio))
        c_hi = min(255.0, c.max() + margins.contrast)
        spec = {"direction": int(directions[j]), "contrast": (round(c_lo, 1), round(c_hi, 1))}
        if rank >= 1:
            rel = level[:, j] - level[:, primary]
            spec["side"] = 1 if j > primary else -1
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
    return Identifier(
        edges=tuple(specs), step=1, min_lines=min(min_lines, pos.shape[0]), exclusive=True
    )
