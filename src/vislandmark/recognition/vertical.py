"""Vertical verification of candidates in their local areas (thesis §5.2, Fig. 5.6 step 5).

A candidate of a target with vertical identifiers is looked for again along the columns of its
local area: its box grown on every side by the identifier's margin times the box's width.
Each vertical identifier is matched on the edges of the rectangle around the local areas it is
looked for in, and its finds are clustered; a candidate's vertical find is the cluster with the
most distinct lines among the finds inside its own area. The work grows with the number of
vertical identifiers, not of candidates.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from .._engine import kernels
from ..extraction.areas import area_edges
from ..matching.match import IdentifierTable, Matches, match_areas
from .clustering import ClusterParams, cluster_labels, subpixel

VerticalFind = tuple[int, int, tuple[float, float, float, float]]
"""(lines, alternative, box) of a candidate's vertical find: the distinct columns that carried
it, which vertical identifier of the target (its index in the file), and its box
(x0, y0, x1, y1) in pixels: the outer boundaries of its first and last columns (column ∓ 0.5)
and its outermost matched edges, refined to sub-pixel."""


class LocalAreas(NamedTuple):
    """Where each vertical identifier is looked for.

    Attributes
    ----------
    queries : ndarray of int64, shape (Q, 5)
        (j, x0, y0, x1, y1): vertical identifier j's local area around one candidate, in whole
        pixels, in the image, half-open.
    which : ndarray of int64, shape (G,)
        The identifiers looked for, increasing: one group of queries each.
    rectangles : ndarray of int64, shape (G, 4)
        (x0, y0, x1, y1) around each group's areas.
    bounds : ndarray of int64, shape (G + 1,)
        Group g's queries are ``bounds[g]`` up to ``bounds[g + 1]``.
    """

    queries: np.ndarray
    which: np.ndarray
    rectangles: np.ndarray
    bounds: np.ndarray


def vertical_evidence(
    log: np.ndarray,
    refined: np.ndarray,
    wanted: list[tuple[int, int, int]],
    table: IdentifierTable,
    *,
    threshold: int,
    min_contrast: float,
    step: int,
    cluster: ClusterParams,
    engine: str,
    stamp: Callable[[str], None] | None = None,
) -> dict[int, VerticalFind]:
    """The best vertical find of each candidate that has one.

    Parameters
    ----------
    log : ndarray of uint8, shape (H, W)
        Log image, C-contiguous.
    refined : ndarray, shape (N, 6)
        The candidates' boxes (first four columns), from
        :func:`~vislandmark.recognition.clustering.refine`.
    wanted : list of (int, int, int)
        (candidate, vertical identifier in ``table``, alternative): which identifiers to look
        for around which candidate.
    table : IdentifierTable
        The vertical identifiers.
    threshold, min_contrast, step, cluster
        Edge extraction along the columns and clustering, as the recognizer's.
    engine : {"numpy", "numba"}
        Resolved engine, for every step.
    stamp : callable, optional
        Called with ``"edges_cols"`` once the areas' edges are taken (for the timings).

    Returns
    -------
    dict
        Candidate -> :data:`VerticalFind`, the find with the most lines among its
        identifiers' (the first on a tie), for the candidates whose find has at least the
        identifier's ``min_lines`` lines, and its ``min_share`` of the candidate's width.
    """
    if not wanted:
        return {}
    wanted = sorted(wanted, key=lambda w: w[1])  # a candidate's alternatives keep their order
    candidate = np.array([k for k, _, _ in wanted], np.int64)
    which = np.array([j for _, j, _ in wanted], np.int64)
    areas = local_areas(refined, candidate, which, table.margin, log.shape, engine=engine)
    edges = area_edges(log, areas.rectangles, threshold, min_contrast, step, engine=engine)
    if stamp is not None:
        stamp("edges_cols")
    matches, find_bounds = match_areas(edges, areas.which, table, engine=engine)
    labels = cluster_labels(matches, table.step, cluster, engine=engine)
    spans = best_in_areas(matches, labels, areas, find_bounds, engine=engine)
    if engine == "numba":
        ends = kernels("recognition").column_ends(log, spans)
    else:
        ends = subpixel(log, spans[:, 5:7].ravel(), spans[:, 3:5].ravel(), "cols").reshape(-1, 2)
    best: dict[int, VerticalFind] = {}
    min_lines = table.min_lines.tolist()
    share = [i.min_share for i in table.identifiers]
    widths = (refined[:, 2] - refined[:, 0]).tolist()
    for (k, j, alternative), (n_lines, col0, col1, *_), (row0, row1) in zip(
        wanted, spans.tolist(), ends.tolist()
    ):
        if n_lines < max(min_lines[j], share[j] * widths[k]):
            continue
        if k in best and n_lines <= best[k][0]:
            continue
        best[k] = (n_lines, alternative, (col0 - 0.5, row0, col1 + 0.5, row1))
    return best


def local_areas(
    refined: np.ndarray,
    candidate: np.ndarray,
    which: np.ndarray,
    margins: np.ndarray,
    shape: tuple[int, int],
    *,
    engine: str,
) -> LocalAreas:
    """The local area of each candidate (a row of ``refined``, whose first four columns are
    its box) for vertical identifier ``which`` (sorted) of its target: the box grown on every
    side by ``margins[which]`` times its width (the span of its matched edges, which scales
    with the mark's distance and not with how many lines matched), then to whole pixels, in
    the image of ``shape`` (H, W). ``engine`` is resolved."""
    height, width = int(shape[0]), int(shape[1])
    if engine == "numba":
        return LocalAreas(
            *kernels("recognition").local_areas(refined, candidate, which, margins, height, width)
        )
    box, margin = refined[candidate, :4], margins[which]
    grow = (margin * (box[:, 2] - box[:, 0]))[:, None]
    low = np.maximum(0, np.floor(box[:, :2] - grow))
    high = np.minimum((width, height), np.ceil(box[:, 2:] + grow) + 1)
    queries = np.concatenate([which[:, None], low, high], axis=1).astype(np.int64)
    identifiers, first = np.unique(queries[:, 0], return_index=True)
    rectangles = np.concatenate(
        [np.minimum.reduceat(queries[:, 1:3], first), np.maximum.reduceat(queries[:, 3:5], first)],
        axis=1,
    )
    return LocalAreas(queries, identifiers, rectangles, np.append(first, queries.shape[0]))


_AREA_CELLS = 1 << 22
"""Areas x finds compared at once by the NumPy :func:`best_in_areas` (bounds its memory)."""


def best_in_areas(
    matches: Matches,
    labels: np.ndarray,
    areas: LocalAreas,
    find_bounds: np.ndarray,
    *,
    engine: str,
) -> np.ndarray:
    """For each query (j, x0, y0, x1, y1) of ``areas``: among identifier j's finds inside the
    area (lines x0 <= line < x1, positions y0 <= first, last < y1), the cluster with the most
    distinct lines (the smallest label on a tie).

    ``matches`` are those of :func:`~vislandmark.matching.match.match_areas` over the groups
    of ``areas``, group g's being ``find_bounds[g]`` up to ``find_bounds[g + 1]``; ``labels``
    their :func:`~vislandmark.recognition.clustering.cluster_labels`. ``engine`` is resolved.

    Returns
    -------
    ndarray of int64, shape (Q, 7)
        (n_lines, first line, last line, first position, last position, line of the first
        position, line of the last position; the first find's on a tie) per query; n_lines 0
        when there is none.
    """
    queries = areas.queries
    if engine == "numba":
        return kernels("recognition").best_in_areas(
            matches.ident,
            matches.line,
            matches.first,
            matches.last,
            labels,
            queries,
            areas.bounds,
            find_bounds,
        )
    out = np.zeros((queries.shape[0], 7), np.int64)
    n = len(matches)
    if n == 0:
        return out
    block = max(1, _AREA_CELLS // n)
    for start in range(0, queries.shape[0], block):  # blocks of queries, not a loop over finds
        part = queries[start : start + block]
        out[start : start + block] = _best_in_some_areas(matches, labels, part)
    return out


def _best_in_some_areas(matches: Matches, labels: np.ndarray, queries: np.ndarray) -> np.ndarray:
    """:func:`best_in_areas` for a block of queries, all at once."""
    out = np.zeros((queries.shape[0], 7), np.int64)
    which, x0, y0, x1, y1 = (queries[:, c : c + 1] for c in range(5))
    inside = (
        (matches.ident[None, :] == which)
        & (matches.line[None, :] >= x0)
        & (matches.line[None, :] < x1)
        & (matches.first[None, :] >= y0)
        & (matches.last[None, :] < y1)
    )
    area, find = np.nonzero(inside)
    if area.shape[0] == 0:
        return out
    n = np.int64(len(matches))
    stride = np.int64(matches.line.max()) + 1
    label = labels[find]
    pairs = np.unique((area * n + label) * stride + matches.line[find])
    area_label, n_lines = np.unique(pairs // stride, return_counts=True)
    of_area, of_label = area_label // n, area_label % n
    order = np.lexsort((of_label, -n_lines, of_area))
    top = order[np.flatnonzero(np.diff(of_area[order], prepend=-1) != 0)]
    best = np.full(queries.shape[0], -1)
    best[of_area[top]] = of_label[top]
    chosen = label == best[area]
    area, find = area[chosen], find[chosen]
    starts = np.flatnonzero(np.diff(area, prepend=-1) != 0)
    rows = area[starts]
    out[rows, 0] = n_lines[top]
    out[rows, 1] = np.minimum.reduceat(matches.line[find], starts)
    out[rows, 2] = np.maximum.reduceat(matches.line[find], starts)
    out[rows, 3] = np.minimum.reduceat(matches.first[find], starts)
    out[rows, 4] = np.maximum.reduceat(matches.last[find], starts)
    top_most = np.lexsort((find, matches.first[find], area))  # area, position, find order
    bottom_most = np.lexsort((find, -matches.last[find].astype(np.int64), area))
    out[rows, 5] = matches.line[find[top_most[starts]]]
    out[rows, 6] = matches.line[find[bottom_most[starts]]]
    return out
