"""Clusters of per-line finds, and their sub-pixel boxes (thesis §5.2, Fig. 5.6 step 4).

Finds of one identifier on neighbouring scanned lines whose outer edges sit at the same place
are joined into one cluster; a cluster with at least its identifier's ``min_lines`` distinct
lines is a candidate. Its box is refined to sub-pixel by a parabola through |G| at the outer
edges.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .._engine import kernels
from .._validate import check_int, check_number
from ..matching.match import IdentifierTable, Matches, expand_ranges


@dataclass(frozen=True)
class ClusterParams:
    """How per-line finds are grouped into one find.

    Attributes
    ----------
    tolerance : float
        Pixels the outer edges of finds on neighbouring lines may differ by, >= 0.
    tolerance_ratio : float
        Further allowance as a fraction of l1, the distance from the primary to the second
        edge (the tolerance grows with the size of the feature in the image).
    max_gap : int
        Scanned lines that may be missing inside a cluster, >= 0.
    """

    tolerance: float = 2.0
    tolerance_ratio: float = 0.15
    max_gap: int = 4

    def __post_init__(self) -> None:
        check_number(self.tolerance, "tolerance", low=0, high=1000)
        check_number(self.tolerance_ratio, "tolerance_ratio", low=0, high=10)
        check_int(self.max_gap, "max_gap", low=0, high=1000)

    def packed(self) -> tuple[float, float, int]:
        """(tolerance, tolerance ratio, max gap), as the compiled kernels take them."""
        return float(self.tolerance), float(self.tolerance_ratio), int(self.max_gap)


class Candidates(NamedTuple):
    """The finds grouped into candidates: candidate c's per-line finds are ``bounds[c]`` up
    to ``bounds[c + 1]`` of ``line``, ``first`` and ``last`` (outermost positions along the
    line, pixels), in the order of the finds; ``n_lines`` its distinct lines, ``ident`` its
    identifier (index in the table)."""

    line: np.ndarray
    first: np.ndarray
    last: np.ndarray
    bounds: np.ndarray
    n_lines: list[int]
    ident: list[int]

    @staticmethod
    def gathered(matches: Matches, members: np.ndarray, bounds, n_lines, ident) -> Candidates:
        """Candidates of the finds ``matches[members]``, grouped by ``bounds``."""
        return Candidates(
            matches.line[members],
            matches.first[members],
            matches.last[members],
            np.asarray(bounds, np.int64),
            [int(n) for n in n_lines],
            [int(i) for i in ident],
        )

    @staticmethod
    def joined(parts: list[Candidates]) -> Candidates:
        """The candidates of several scans, one after the other."""
        offsets = np.cumsum([0] + [p.line.shape[0] for p in parts])
        return Candidates(
            np.concatenate([p.line for p in parts]),
            np.concatenate([p.first for p in parts]),
            np.concatenate([p.last for p in parts]),
            np.concatenate([[0]] + [p.bounds[1:] + o for p, o in zip(parts, offsets)]).astype(
                np.int64
            ),
            [n for p in parts for n in p.n_lines],
            [i for p in parts for i in p.ident],
        )


def clusters(
    matches: Matches, table: IdentifierTable, params: ClusterParams, *, engine: str
) -> Candidates:
    """The candidates among the finds: clusters (:func:`cluster_labels`) with at least their
    identifier's ``min_lines`` distinct lines, in the order of their smallest find.

    ``matches`` are sorted by (ident, line), as
    :func:`~vislandmark.matching.match_identifiers` gives them; ``engine`` is resolved.
    """
    if len(matches) == 0:
        return Candidates.gathered(matches, np.empty(0, np.int64), [0], [], [])
    if engine == "numba":
        line, first, last, bounds, n_lines, ident_of = kernels("recognition").clusters(
            matches.ident,
            matches.line,
            matches.first,
            matches.last,
            matches.l1,
            table.step,
            params.packed(),
            table.min_lines,
        )
        return Candidates(line, first, last, bounds, n_lines.tolist(), ident_of.tolist())
    labels = cluster_labels(matches, table.step, params, engine="numpy")
    stride = np.int64(matches.line.max()) + 1
    pairs = np.unique(labels * stride + matches.line)
    values, n_lines = np.unique(pairs // stride, return_counts=True)
    ident_of = matches.ident[values]  # a label is its smallest member's index
    keep = np.flatnonzero(n_lines >= table.min_lines[ident_of])
    order = np.argsort(labels, kind="stable")
    lo = np.searchsorted(labels[order], values[keep])
    hi = np.searchsorted(labels[order], values[keep], side="right")
    members = np.concatenate([order[a:b] for a, b in zip(lo, hi)] + [order[:0]])
    bounds = np.concatenate([[0], np.cumsum(hi - lo)])
    return Candidates.gathered(matches, members, bounds, n_lines[keep], ident_of[keep])


def cluster_labels(
    matches: Matches, steps: np.ndarray, params: ClusterParams, *, engine: str
) -> np.ndarray:
    """A cluster label for every find, the smallest index in its cluster (int64).

    Finds of one identifier on scanned lines at most ``max_gap`` scanned lines apart (lines
    of identifier i are ``steps[i]`` apart) whose first and last positions both agree within
    tolerance + tolerance_ratio · l1 (the larger l1 of the two) are joined. ``matches`` must
    be sorted by (ident, line); ``engine`` is resolved.
    """
    n = len(matches)
    if engine == "numba":
        return kernels("recognition").cluster_labels(
            matches.ident,
            matches.line,
            matches.first,
            matches.last,
            matches.l1,
            steps,
            params.packed(),
        )
    if n == 0:
        return np.empty(0, np.int64)
    reach = (params.max_gap + 1) * steps[matches.ident].astype(np.int64)
    span = np.int64(matches.line.max()) + int(reach.max()) + 2
    key = matches.ident.astype(np.int64) * span + matches.line
    start = np.searchsorted(key, key + 1, side="left")
    stop = np.searchsorted(key, key + reach, side="right")
    a, b = expand_ranges(start, stop)
    first = matches.first.astype(np.float64)
    last = matches.last.astype(np.float64)
    l1 = np.maximum(matches.l1[a], matches.l1[b]).astype(np.float64)
    tol = params.tolerance + params.tolerance_ratio * l1
    ok = (np.abs(first[a] - first[b]) <= tol) & (np.abs(last[a] - last[b]) <= tol)
    return _components(n, a[ok], b[ok])


def _components(n: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Connected-component labels of n nodes joined by the pairs (a, b): the smallest member."""
    labels = np.arange(n)
    if a.shape[0] == 0:
        return labels
    while True:
        low = np.minimum(labels[a], labels[b])
        new = labels.copy()
        np.minimum.at(new, a, low)
        np.minimum.at(new, b, low)
        new = new[new]
        if np.array_equal(new, labels):
            return labels
        labels = new


def refine(log: np.ndarray, candidates: Candidates, *, engine: str) -> np.ndarray:
    """Sub-pixel boxes, centres and slopes of candidates found along rows: (N, 7) rows of
    (x0, y0, x1, y1, u, v, slope), pixels.

    The box spans the outermost matched edges, refined to sub-pixel (:func:`subpixel`), and
    the outer boundaries of the first and last lines (line ∓ 0.5); the centre is the mean
    midpoint of the matched lines and their mean line. The slope is how far the midpoint
    moves along the line per line down (least squares over the matched lines, 0 when they
    are all one line): the tangent of the mark's roll, positive when its top leans left.
    ``engine`` is resolved.
    """
    line, bounds = candidates.line, candidates.bounds
    if engine == "numba":
        return kernels("recognition").refine(log, line, candidates.first, candidates.last, bounds)
    if bounds.shape[0] == 1:
        return np.empty((0, 7))
    refined = subpixel(
        log, np.concatenate([line, line]), np.concatenate([candidates.first, candidates.last])
    )
    first, last = refined[: line.shape[0]], refined[line.shape[0] :]
    starts, counts = bounds[:-1], np.diff(bounds)
    n = counts.shape[0]
    cluster = np.repeat(np.arange(n), counts)
    middle = (first + last) * 0.5
    # lines from the cluster's first find, so that the sums stay small; np.bincount sums in
    # order, as the compiled kernel does (np.add.reduceat sums pairwise), for the same bits
    down = (line - np.repeat(line[starts], counts)).astype(np.float64)
    sum_y = np.bincount(cluster, down, n)
    sum_m = np.bincount(cluster, middle, n)
    sum_yy = np.bincount(cluster, down * down, n)
    sum_ym = np.bincount(cluster, down * middle, n)
    spread = counts * sum_yy - sum_y * sum_y
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = np.where(spread > 0, (counts * sum_ym - sum_y * sum_m) / spread, 0.0)
    return np.stack(
        [
            np.minimum.reduceat(first, starts),
            np.minimum.reduceat(line, starts) - 0.5,
            np.maximum.reduceat(last, starts),
            np.maximum.reduceat(line, starts) + 0.5,
            sum_m / counts,
            np.bincount(cluster, line.astype(np.float64), n) / counts,
            slope,
        ],
        axis=1,
    )


def subpixel(log: np.ndarray, line: np.ndarray, pos: np.ndarray, along: str = "rows") -> np.ndarray:
    """Edge positions along rows (or columns, ``along="cols"``) refined by a parabola through
    |G| at pos − 1, pos, pos + 1 (the offset clipped to ±1 px; positions within 2 px of either
    end stay whole)."""
    width = log.shape[1]
    length, stride = (width, 1) if along == "rows" else (log.shape[0], width)
    pos = pos.astype(np.int64)
    if length < 5:
        return pos.astype(np.float64)
    ok = (pos >= 2) & (pos <= length - 3)
    base = line.astype(np.int64) * (width if along == "rows" else 1)
    at = base + np.where(ok, pos, 2) * stride
    flat = np.ascontiguousarray(log).ravel()
    samples = np.stack([flat.take(at + o * stride) for o in (-2, -1, 0, 1, 2)]).astype(np.float64)
    g_minus = np.abs(samples[2] - samples[0])
    g_zero = np.abs(samples[3] - samples[1])
    g_plus = np.abs(samples[4] - samples[2])
    curvature = g_minus - 2 * g_zero + g_plus
    with np.errstate(divide="ignore", invalid="ignore"):
        offset = np.where(curvature < 0, 0.5 * (g_minus - g_plus) / curvature, 0.0)
    offset = np.clip(offset, -1.0, 1.0)
    return np.where(ok, pos + offset, pos)
