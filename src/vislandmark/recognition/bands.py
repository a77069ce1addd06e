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

from ..extraction.edges import extract_edges
from ..matching.match import IdentifierTable, match_identifiers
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
    """Whether every band of a target is found around a horizontal find.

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
        its edges and nothing else within its clearance of them.
    """
    height, width = log.shape
    x0, y0, x1, y1 = (float(v) for v in box)
    span = max(x1 - x0, 1.0)
    for axis, table, margin, clear in tables.axes:
        grow = span * (margin + clear).max()
        roi = (
            max(0, int(np.floor(x0 - grow))),
            max(0, int(np.floor(y0 - grow))),
            min(width, int(np.ceil(x1 + grow)) + 1),
            min(height, int(np.ceil(y1 + grow)) + 1),
        )
        if roi[2] - roi[0] < 2 or roi[3] - roi[1] < 2:
            return False
        edges = extract_edges(
            log,
            axis=axis,
            threshold=threshold,
            min_contrast=min_contrast,
            roi=roi,
            engine=engine,
        )
        matches = match_identifiers(edges, table, engine=engine)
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
        if np.any(carried < table.min_lines):
            return False
    return True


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
    (:func:`passes_bands`); ``refined``'s first four columns are the candidates' boxes."""
    return frozenset(
        k
        for k, tables in checks
        if not passes_bands(
            log,
            refined[k, :4].tolist(),
            tables,
            threshold=threshold,
            min_contrast=min_contrast,
            engine=engine,
        )
    )
