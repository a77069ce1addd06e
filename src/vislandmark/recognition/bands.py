"""Band checks of candidates (thesis §7.1.2, Fig. 7.3: a pattern with an extra feature).

A target's ``bands`` are identifiers, each along the rows or the columns of one band of the
mark, that must all be found around a horizontal find: in its box grown on every side by the
band's ``margin`` times the box's width, on at least ``min_lines`` lines that carry the band's
edges and no other edge within ``clear`` times that width beyond them. An extra feature beside any
band of the mark puts an edge there, and the find is rejected.

Per candidate, the edges of its area are taken once along each axis its target's bands need
and every band of that axis is matched on them at once; the work grows with the candidates of
targets that have bands, not with the pixels.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..extraction.edges import Edges, extract_edges
from ..matching.match import IdentifierTable, Matches, match_identifiers
from ..targets import AXES, Band


class BandTables:
    """One target's bands by axis, as identifier tables, with their areas and clearances.

    Parameters
    ----------
    bands : sequence of Band
        The target's bands (at least one).
    """

    def __init__(self, bands: Sequence[Band]) -> None:
        self.axes: list[tuple[str, IdentifierTable, np.ndarray, np.ndarray]] = []
        for axis in AXES:
            chosen = [b for b in bands if b.axis == axis]
            if chosen:
                table = IdentifierTable([b.identifier for b in chosen])
                clear = np.array([b.clear for b in chosen], np.float64)
                self.axes.append((axis, table, table.margin, clear))


def passes_bands(
    log: np.ndarray,
    box: Sequence[float],
    tables: BandTables,
    *,
    threshold: int,
    min_contrast: float,
    engine: str,
) -> bool:
    """Whether every band of a target is found around one horizontal find.

    Parameters
    ----------
    log : ndarray of uint8, shape (H, W)
        Log image.
    box : (x0, y0, x1, y1)
        The horizontal find's box, pixels.
    tables : BandTables
        The target's bands.
    threshold, min_contrast
        Edge extraction, as the recognizer's.
    engine : {"numpy", "numba"}
        Resolved engine, for the extraction and the matching.

    Returns
    -------
    bool
        True when each band has at least its ``min_lines`` lines inside its area that carry
        its edges and nothing else within its clearance beyond them.
    """
    boxes = np.asarray([box], np.float64)
    found = bands_found(
        log, boxes, tables, threshold=threshold, min_contrast=min_contrast, engine=engine
    )
    return bool(found[0])


def bands_found(
    log: np.ndarray,
    boxes: np.ndarray,
    tables: BandTables,
    *,
    threshold: int,
    min_contrast: float,
    engine: str,
) -> np.ndarray:
    """:func:`passes_bands` for several finds of one target, ``boxes`` of shape (N, 4): a
    boolean per find. The edges along each axis are taken once over the rectangle around the
    finds' areas when it is at most twice their pixels, else find by find."""
    height, width = log.shape
    found = np.ones(boxes.shape[0], bool)
    for axis, table, margin, clear in tables.axes:
        grow = (np.maximum(boxes[:, 2] - boxes[:, 0], 1.0) * (margin + clear).max())[:, None]
        low = np.maximum(0, np.floor(boxes[:, :2] - grow)).astype(np.int64)
        high = np.minimum((width, height), np.ceil(boxes[:, 2:] + grow) + 1).astype(np.int64)
        union = (*low.min(axis=0).tolist(), *high.max(axis=0).tolist())
        pixels = np.prod(np.maximum(high - low, 0), axis=1).sum()
        if (union[2] - union[0]) * (union[3] - union[1]) <= 2 * pixels:
            parts = [(union, list(range(boxes.shape[0])))]
        else:
            parts = [((*low[i].tolist(), *high[i].tolist()), [i]) for i in range(len(low))]
        for roi, which in parts:
            if roi[2] - roi[0] < 2 or roi[3] - roi[1] < 2:
                found[which] = False
                continue
            edges = extract_edges(
                log,
                axis=axis,
                threshold=threshold,
                min_contrast=min_contrast,
                roi=roi,
                engine=engine,
            )
            matches = match_identifiers(edges, table, engine=engine)
            for i in which:
                found[i] &= _carried(edges, matches, boxes[i], axis, table, margin, clear)
    return found


def _carried(
    edges: Edges,
    matches: Matches,
    box: np.ndarray,
    axis: str,
    table: IdentifierTable,
    margin: np.ndarray,
    clear: np.ndarray,
) -> bool:
    """Whether each band of ``table`` has its ``min_lines`` lines around the find of ``box``:
    finds inside the band's area with no other edge within its clearance beyond them."""
    x0, y0, x1, y1 = box.tolist()
    span = max(x1 - x0, 1.0)
    # the band's area, along the lines and across them, per find
    lo = np.array([x0, y0]) - span * margin[matches.ident, None]
    hi = np.array([x1, y1]) + span * margin[matches.ident, None]
    if axis == "cols":
        lo, hi = lo[:, ::-1], hi[:, ::-1]
    reach = np.ceil(span * clear[matches.ident]).astype(np.int64)
    key = edges.key
    base = matches.line.astype(np.int64) * (edges.line_length + 1)
    beyond = np.minimum(matches.last + reach, edges.line_length)
    before = np.maximum(matches.first - reach, 0)
    around = np.searchsorted(key, base + beyond, side="right")
    around -= np.searchsorted(key, base + before, side="left")
    between = np.searchsorted(key, base + matches.last, side="right")
    between -= np.searchsorted(key, base + matches.first, side="left")
    holds = (
        (matches.first >= lo[:, 0])
        & (matches.last < hi[:, 0])
        & (matches.line >= lo[:, 1])
        & (matches.line < hi[:, 1])
        & (around == between)
    )
    pairs = np.unique(matches.ident[holds].astype(np.int64) * (1 << 32) + matches.line[holds])
    carried = np.bincount(pairs >> 32, minlength=len(table.identifiers))
    return bool(np.all(carried >= table.min_lines))


def failing_bands(
    log: np.ndarray,
    refined: np.ndarray,
    checks: Sequence[tuple[int, BandTables]],
    *,
    threshold: int,
    min_contrast: float,
    engine: str,
) -> frozenset[int]:
    """The candidates, of ``checks`` (candidate, its target's bands), that miss a band
    (:func:`bands_found`, the candidates of one target together); ``refined``'s first four
    columns are the candidates' boxes."""
    by_target: dict[int, tuple[BandTables, list[int]]] = {}
    for k, tables in checks:
        by_target.setdefault(id(tables), (tables, []))[1].append(k)
    failing: list[int] = []
    for tables, candidates in by_target.values():
        found = bands_found(
            log,
            refined[candidates, :4].astype(np.float64),
            tables,
            threshold=threshold,
            min_contrast=min_contrast,
            engine=engine,
        )
        failing += [k for k, ok in zip(candidates, found.tolist()) if not ok]
    return frozenset(failing)
