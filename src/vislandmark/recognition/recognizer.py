"""Recognition of targets in a frame: horizontal scan, vertical verification, decision (§5.2).

The steps, as thesis Fig. 5.6 and §7.1.2 lay them out:

1. convert the frame to log gray levels (:class:`~vislandmark.logtable.LogTable`);
2. extract the edges along rows, once for all targets (:func:`~vislandmark.edges.extract_edges`);
3. match every horizontal identifier on every line at once
   (:func:`~vislandmark.matching.match_identifiers`);
4. group the per-line finds whose outer edges sit at the same place on neighbouring lines into
   clusters; a cluster with ``min_lines`` lines is a candidate;
5. apply the vertical identifier to the columns of the candidate's local area only;
6. check the geometry, resolve duplicates and sort: the detections, best first.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .._engine import kernels, resolve_engine
from .._validate import check_int, check_number, check_roi
from ..extraction.edges import _extract
from ..extraction.logtable import LogTable
from ..matching.match import IdentifierTable, Matches, _expand, match_identifiers
from ..targets import Target

DIRECT_AREA_PIXELS = 12_000
"""Vertical identifiers' rectangles (around their local areas) of up to this many pixels in
all are differentiated pixel by pixel in the compiled kernel; more, and OpenCV's passes over
the union of the areas are faster (the edges are the same either way)."""

STAGES = ("log", "edges_rows", "matching", "clustering", "edges_cols", "vertical", "decision")
"""The stages timed in :attr:`Recognition.timings`: the log table; the edges along the rows;
matching the horizontal identifiers; clustering their finds into candidates (with the sub-pixel
boxes); the edges along the columns of the candidates' local areas; the vertical identifiers
matched, clustered and looked up there, and the geometry checks; resolving duplicates."""


@dataclass(frozen=True)
class ClusterParams:
    """How per-line finds are grouped into one find (step 4).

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
        (u, v), pixels: the mean midpoint of the matched lines and their mean line.
    lines : dict
        ``{"horizontal": N, "vertical": M}``: lines that carried each identifier's feature.
    alternative : int
        Which horizontal identifier of the target matched (its index in the file).
    vertical_alternative : int or None
        Which vertical identifier verified it; None for targets without one.
    extent : (float, float, float, float)
        Union of the horizontal and vertical finds' boxes.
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
        """The detection as DESIGN.md's JSON object."""
        return {
            "target": self.target,
            "center": [round(self.center[0], 2), round(self.center[1], 2)],
            "box": [round(v, 2) for v in self.box],
            "lines": dict(self.lines),
        }


@dataclass(frozen=True)
class Recognition:
    """The result of :meth:`Recognizer.recognize` on one frame.

    Attributes
    ----------
    detections : list of Detection
        Best first: more lines first, then by target name and position.
    shape : (int, int)
        (H, W) of the frame.
    dark_fraction : float
        Fraction of the frame under the table's floor (too dark to measure, §4.1).
    timings : dict
        Milliseconds per stage (``STAGES``) and ``total``.
    """

    detections: list[Detection]
    shape: tuple[int, int]
    dark_fraction: float
    timings: dict[str, float] = field(default_factory=dict)

    def to_json(self, image: str, elapsed_ms: float) -> dict:
        """DESIGN.md's JSON object of one image: image, width, height, detections, elapsed_ms."""
        height, width = self.shape
        return {
            "image": str(image),
            "width": width,
            "height": height,
            "detections": [d.to_json() for d in self.detections],
            "elapsed_ms": round(elapsed_ms, 3),
        }


class Recognizer:
    """Recognise a set of targets in frames.

    Parameters
    ----------
    targets : sequence of Target
        What to look for (:func:`~vislandmark.targets.load_target`,
        :func:`~vislandmark.targets.builtin_targets`).
    table : LogTable, optional
        Reading to log level conversion; the thesis's table by default.
    threshold : int
        Differential threshold, log levels (thesis 40, §4.2.1).
    min_contrast : float
        Smallest ΔB an edge needs to be kept, log levels.
    cluster : ClusterParams
        Grouping of per-line finds.
    engine : {"auto", "numpy", "numba"}
        Who runs the sparse stages: compiled kernels (the ``fast`` extra), NumPy, or the
        kernels when Numba is installed. The detections are the same.

    Examples
    --------
    >>> import vislandmark as vl
    >>> rec = vl.Recognizer([vl.builtin_target("wang-two-bar")])
    >>> rec.recognize(np.zeros((480, 512), np.uint8)).detections
    []
    """

    def __init__(
        self,
        targets: Sequence[Target],
        table: LogTable | None = None,
        threshold: int = 40,
        min_contrast: float = 20,
        *,
        cluster: ClusterParams | None = None,
        engine: str = "auto",
    ) -> None:
        targets = list(targets)
        if not targets or not all(isinstance(t, Target) for t in targets):
            raise TypeError("The parameter `targets` must be a non-empty sequence of Target")
        names = [t.name for t in targets]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ValueError(f"The parameter `targets` names {duplicates} more than once")
        if table is not None and not isinstance(table, LogTable):
            raise TypeError(f"The parameter `table` must be a LogTable, got {type(table).__name__}")
        self.targets = targets
        self.table = table if table is not None else LogTable.thesis()
        self.threshold = check_int(threshold, "threshold", low=0, high=254)
        self.min_contrast = check_number(min_contrast, "min_contrast", low=0, high=255)
        self.cluster = cluster if cluster is not None else ClusterParams()
        self.engine = resolve_engine(engine)
        if self.engine == "numba":
            _load_kernels()
        self._horizontal = [
            (t, a) for t, target in enumerate(targets) for a in range(len(target.horizontal))
        ]
        self._rows = IdentifierTable([targets[t].horizontal[a] for t, a in self._horizontal])
        self._vertical = [
            (t, a) for t, target in enumerate(targets) for a in range(len(target.vertical))
        ]
        self._cols = (
            IdentifierTable([targets[t].vertical[a] for t, a in self._vertical])
            if self._vertical
            else None
        )
        self.row_step = math.gcd(*self._rows.step.tolist())
        self.col_step = math.gcd(*self._cols.step.tolist()) if self._cols else 1
        self._vertical_of: dict[int, list[tuple[int, int]]] = {}
        for j, (index, alternative) in enumerate(self._vertical):
            self._vertical_of.setdefault(index, []).append((j, alternative))

    def recognize(
        self, frame: np.ndarray, regions: Sequence[tuple[int, int, int, int]] | None = None
    ) -> Recognition:
        """Find every target in one frame.

        Parameters
        ----------
        frame : ndarray, shape (H, W)
            Grabber readings: uint8 for an 8-bit table, uint16 (0..1023) for a 10-bit one.
        regions : sequence of (x0, y0, x1, y1), optional
            Scan only these regions (predicted from the map and the pose, the thesis's
            feedforward idea, §2.2.3); detections are those whose horizontal find lies in one.

        Returns
        -------
        Recognition
        """
        clock = _Clock()
        log = self.table.apply(frame, engine=self.engine)
        shape = (int(log.shape[0]), int(log.shape[1]))
        dark = float(np.count_nonzero(log < self.table.floor)) / log.size
        clock.stamp("log")
        if regions is not None and (
            isinstance(regions, (str, bytes)) or not isinstance(regions, Sequence)
        ):
            raise TypeError(
                "The parameter `regions` must be a sequence of (x0, y0, x1, y1), "
                f"got {type(regions).__name__}"
            )
        areas = [None] if regions is None else [check_roi(r, shape, "regions") for r in regions]
        parts = []
        for area in areas:
            edges = _extract(
                log,
                "rows",
                self.threshold,
                self.min_contrast,
                self.row_step,
                area,
                self.engine,
            )
            clock.stamp("edges_rows")
            matches = match_identifiers(edges, self._rows, engine=self.engine)
            clock.stamp("matching")
            parts.append(_clusters(matches, self._rows, self.cluster, self.engine))
            clock.stamp("clustering")
        groups = parts[0] if len(parts) == 1 else _Candidates.joined(parts)
        refined = _refine(log, groups, self.engine)
        rows = refined.tolist()
        boxes = [tuple(r[:4]) for r in rows]
        centers = [tuple(r[4:]) for r in rows]
        clock.stamp("clustering")
        vertical = self._vertical_evidence(log, groups.ident, refined, clock)
        clock.stamp("vertical")
        order = sorted(
            range(len(groups.ident)), key=lambda k: (groups.ident[k], -groups.n_lines[k])
        )
        found: list[Detection] = []
        found_of: dict[str, list[Detection]] = {}
        for k in order:
            index, alternative = self._horizontal[groups.ident[k]]
            target = self.targets[index]
            if _inside_any(centers[k], found_of.get(target.name, ())):
                continue
            v = vertical(k) if target.vertical else None
            if target.vertical and v is None:
                continue
            v_lines, v_alt, v_box = v if v is not None else (0, None, boxes[k])
            box = boxes[k]
            extent = (
                min(box[0], v_box[0]),
                min(box[1], v_box[1]),
                max(box[2], v_box[2]),
                max(box[3], v_box[3]),
            )
            if target.geometry.aspect is not None:
                aspect = (extent[3] - extent[1]) / max(extent[2] - extent[0], 1e-9)
                low, high = target.geometry.aspect
                if not low <= aspect <= high:
                    continue
            detection = Detection(
                target=target.name,
                box=box,
                center=centers[k],
                lines={"horizontal": groups.n_lines[k], "vertical": v_lines},
                alternative=alternative,
                vertical_alternative=v_alt,
                extent=extent,
            )
            found.append(detection)
            found_of.setdefault(target.name, []).append(detection)
        clock.stamp("vertical")
        detections = _decide(found)
        clock.stamp("decision")
        return Recognition(detections, shape, dark, clock.timings())

    def _vertical_evidence(
        self, log: np.ndarray, idents: list[int], refined: np.ndarray, clock: _Clock
    ):
        """A function (candidate index) -> the best vertical find in its local area, or None.

        Each vertical identifier is matched on the edges along the columns of the rectangle
        around the local areas it is looked for in (the edges of extracting that rectangle
        alone) and its finds are clustered; a candidate's vertical find is the cluster with the
        most distinct lines among the finds inside its own local area. The edges are taken
        from one extraction over the union of all the areas or, by the compiled kernels when
        the rectangles are small, from their own pixels. The work grows with the number of
        vertical identifiers, not of candidates.
        """
        wanted = [
            (k, j, alternative)
            for k, ident in enumerate(idents)
            for j, alternative in self._vertical_of.get(self._horizontal[ident][0], ())
        ]
        if not wanted:
            return lambda k: None
        wanted.sort(key=lambda w: w[1])  # by identifier; a candidate's alternatives keep order
        candidate = np.array([k for k, _, _ in wanted])
        which = np.array([j for _, j, _ in wanted])
        queries, groups, query_bounds, union, group_pixels = _vertical_queries(
            refined, candidate, which, self._cols.margin, log.shape, self.engine
        )
        clock.stamp("vertical")
        if self.engine == "numba":
            if group_pixels <= DIRECT_AREA_PIXELS:
                *edges, bounds = kernels().area_edges(
                    log, groups, self.threshold, self.min_contrast, self.col_step
                )
            else:
                found = _extract(
                    log, "cols", self.threshold, self.min_contrast, self.col_step, union, "numba"
                )
                *edges, bounds = kernels().gather_areas(
                    found.line, found.pos, found.direction, found.high, found.low, groups
                )
            clock.stamp("edges_cols")
            found_spans = kernels().identifier_spans(
                *edges,
                bounds,
                log.shape[0],
                groups,
                queries,
                query_bounds,
                self._cols.packed_counts,
                self._cols.packed_allowances,
                _cluster_params(self.cluster),
            )
        else:
            edges = _extract(
                log, "cols", self.threshold, self.min_contrast, self.col_step, union, "numpy"
            )
            clock.stamp("edges_cols")
            # each identifier's finds over the union that lie in its rectangle are those of
            # matching the rectangle's edges alone
            matches = match_identifiers(edges, self._cols, engine="numpy")
            rectangle = np.full((len(self._cols.identifiers), 4), -1)
            rectangle[groups[:, 0]] = groups[:, 1:]
            x0, y0, x1, y1 = rectangle[matches.ident].T
            own = matches.subset(
                (matches.line >= x0)
                & (matches.line < x1)
                & (matches.first >= y0)
                & (matches.last < y1)
            )
            labels = _cluster_labels(own, self._cols.step, self.cluster)
            found_spans = _best_in_areas(own, labels, queries)
        spans = found_spans.tolist()
        best: dict[int, tuple] = {}
        for (k, j, alternative), (n_lines, col0, col1, row0, row1) in zip(wanted, spans):
            if n_lines < self._cols.min_lines[j] or (k in best and n_lines <= best[k][0]):
                continue
            best[k] = (n_lines, alternative, (col0 - 0.5, float(row0), col1 + 0.5, float(row1)))
        return best.get


_AREA_CELLS = 1 << 22
"""Areas x finds compared at once in :func:`_best_in_areas` (bounds its memory)."""


def _best_in_areas(matches: Matches, labels: np.ndarray, queries: np.ndarray) -> np.ndarray:
    """For each query (j, x0, y0, x1, y1): among identifier j's finds inside the area (lines
    x0 <= line < x1, positions y0 <= first, last < y1), the cluster with the most distinct
    lines (the smallest label on a tie), as rows of (n_lines, first line, last line, first
    position, last position); n_lines 0 when there is none."""
    out = np.zeros((queries.shape[0], 5), np.int64)
    n = len(matches)
    if n == 0:
        return out
    block = max(1, _AREA_CELLS // n)
    for start in range(0, queries.shape[0], block):  # blocks of queries, not a loop over finds
        part = queries[start : start + block]
        out[start : start + block] = _best_in_some_areas(matches, labels, part)
    return out


def _best_in_some_areas(matches: Matches, labels: np.ndarray, queries: np.ndarray) -> np.ndarray:
    """:func:`_best_in_areas` for a block of queries, all at once."""
    out = np.zeros((queries.shape[0], 5), np.int64)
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
    return out


def _refine(log: np.ndarray, groups: _Candidates, engine: str) -> np.ndarray:
    """Sub-pixel boxes and centres of horizontal finds, all at once: (N, 6) rows of
    (x0, y0, x1, y1, u, v), pixels.

    The box spans the outermost matched edges, refined to sub-pixel (:func:`_subpixel`), and
    the outer boundaries of the first and last lines; the centre is the mean midpoint of the
    matched lines and their mean line.
    """
    line, bounds = groups.line, groups.bounds
    if engine == "numba":
        return kernels().refine(log, line, groups.first, groups.last, bounds)
    if bounds.shape[0] == 1:
        return np.empty((0, 6))
    refined = _subpixel(
        log, np.concatenate([line, line]), np.concatenate([groups.first, groups.last])
    )
    first, last = refined[: line.shape[0]], refined[line.shape[0] :]
    starts, counts = bounds[:-1], np.diff(bounds)
    cluster = np.repeat(np.arange(counts.shape[0]), counts)
    out = np.stack(
        [
            np.minimum.reduceat(first, starts),
            np.minimum.reduceat(line, starts) - 0.5,
            np.maximum.reduceat(last, starts),
            np.maximum.reduceat(line, starts) + 0.5,
            # np.bincount sums in order, as the compiled kernel does (np.add.reduceat sums
            # pairwise), so that both engines give the same bits
            np.bincount(cluster, (first + last) * 0.5, counts.shape[0]) / counts,
            np.bincount(cluster, line.astype(np.float64), counts.shape[0]) / counts,
        ],
        axis=1,
    )
    return out


def _vertical_queries(
    refined: np.ndarray,
    candidate: np.ndarray,
    which: np.ndarray,
    margins: np.ndarray,
    shape: tuple[int, int],
    engine: str,
) -> tuple:
    """The local areas to search, for each candidate (a row of ``refined``, whose first four
    columns are its box) and vertical identifier ``which`` (sorted) of its target.

    Returns
    -------
    queries : ndarray of int64, shape (Q, 5)
        (j, x0, y0, x1, y1): the box grown on every side by the identifier's margin times its
        size, in whole pixels, in the image (half-open).
    groups : ndarray of int64, shape (G, 5)
        (j, x0, y0, x1, y1) for each identifier: the rectangle around its areas.
    query_bounds : ndarray of int64, shape (G + 1,)
        Group g's queries are ``query_bounds[g]`` up to ``query_bounds[g + 1]``.
    union : (int, int, int, int)
        The rectangle around all areas.
    pixels : int
        The groups' rectangles' pixels in all.
    """
    height, width = shape
    if engine == "numba":
        *found, union, pixels = kernels().vertical_queries(
            refined, candidate, which, margins, height, width
        )
        return (*found, tuple(union.tolist()), int(pixels))
    box, margin = refined[candidate, :4], margins[which]
    grow = margin[:, None] * (box[:, 2:] - box[:, :2])
    low = np.maximum(0, np.floor(box[:, :2] - grow))
    high = np.minimum((width, height), np.ceil(box[:, 2:] + grow) + 1)
    queries = np.concatenate([which[:, None], low, high], axis=1).astype(np.int64)
    js, first = np.unique(queries[:, 0], return_index=True)
    groups = np.concatenate(
        [
            js[:, None],
            np.minimum.reduceat(queries[:, 1:3], first),
            np.maximum.reduceat(queries[:, 3:5], first),
        ],
        axis=1,
    )
    union = (*groups[:, 1:3].min(axis=0).tolist(), *groups[:, 3:5].max(axis=0).tolist())
    pixels = int(np.prod(groups[:, 3:5] - groups[:, 1:3], axis=1).sum())
    return queries, groups, np.append(first, queries.shape[0]), union, pixels


class _Candidates(NamedTuple):
    """The horizontal finds grouped into candidates: candidate c's per-line finds are
    ``bounds[c]`` up to ``bounds[c + 1]`` of ``line``, ``first`` and ``last`` (outermost
    positions along the line), in the order of the finds."""

    line: np.ndarray
    first: np.ndarray
    last: np.ndarray
    bounds: np.ndarray
    n_lines: list[int]
    ident: list[int]

    @staticmethod
    def gathered(matches: Matches, members: np.ndarray, bounds, n_lines, ident) -> _Candidates:
        """Candidates of the finds ``matches[members]``, grouped by ``bounds``."""
        return _Candidates(
            matches.line[members],
            matches.first[members],
            matches.last[members],
            np.asarray(bounds, np.int64),
            [int(n) for n in n_lines],
            [int(i) for i in ident],
        )

    @staticmethod
    def joined(parts: list[_Candidates]) -> _Candidates:
        """The candidates of several scans, one after the other."""
        offsets = np.cumsum([0] + [p.line.shape[0] for p in parts])
        return _Candidates(
            np.concatenate([p.line for p in parts]),
            np.concatenate([p.first for p in parts]),
            np.concatenate([p.last for p in parts]),
            np.concatenate([[0]] + [p.bounds[1:] + o for p, o in zip(parts, offsets)]).astype(
                np.int64
            ),
            [n for p in parts for n in p.n_lines],
            [i for p in parts for i in p.ident],
        )


def _clusters(
    matches: Matches, table: IdentifierTable, params: ClusterParams, engine: str
) -> _Candidates:
    """Groups of finds whose outer edges agree on neighbouring scanned lines (step 4), those
    with at least their identifier's ``min_lines`` distinct lines, in the order of their
    smallest find."""
    if len(matches) == 0:
        return _Candidates.gathered(matches, np.empty(0, np.int64), [0], [], [])
    if engine == "numba":
        line, first, last, bounds, n_lines, ident_of = kernels().clusters(
            matches.ident,
            matches.line,
            matches.first,
            matches.last,
            matches.l1,
            table.step,
            _cluster_params(params),
            table.min_lines,
        )
        return _Candidates(line, first, last, bounds, n_lines.tolist(), ident_of.tolist())
    labels = _cluster_labels(matches, table.step, params)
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
    return _Candidates.gathered(matches, members, bounds, n_lines[keep], ident_of[keep])


def _cluster_labels(matches: Matches, steps: np.ndarray, params: ClusterParams) -> np.ndarray:
    """A cluster label for every find (the smallest index in its cluster): finds of one
    identifier on scanned lines at most ``max_gap`` lines apart whose outer edges agree within
    the tolerance are joined. ``matches`` must be sorted by (ident, line)."""
    n = len(matches)
    if n == 0:
        return np.empty(0, np.int64)
    reach = (params.max_gap + 1) * steps[matches.ident].astype(np.int64)
    span = np.int64(matches.line.max()) + int(reach.max()) + 2
    key = matches.ident.astype(np.int64) * span + matches.line
    start = np.searchsorted(key, key + 1, side="left")
    stop = np.searchsorted(key, key + reach, side="right")
    a, b = _expand(start, stop)
    first = matches.first.astype(np.float64)
    last = matches.last.astype(np.float64)
    l1 = np.maximum(matches.l1[a], matches.l1[b]).astype(np.float64)
    tol = params.tolerance + params.tolerance_ratio * l1
    ok = (np.abs(first[a] - first[b]) <= tol) & (np.abs(last[a] - last[b]) <= tol)
    return _components(n, a[ok], b[ok])


def _cluster_params(params: ClusterParams) -> tuple[float, float, int]:
    """(tolerance, tolerance ratio, max gap) as the compiled cluster kernels take them."""
    return float(params.tolerance), float(params.tolerance_ratio), int(params.max_gap)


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


def _subpixel(log: np.ndarray, line: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """Edge positions along rows refined by a parabola through |G| at pos − 1, pos, pos + 1."""
    width = log.shape[1]
    pos = pos.astype(np.int64)
    ok = (pos >= 2) & (pos <= width - 3)
    at = line.astype(np.int64) * width + np.where(ok, pos, 2)
    flat = np.ascontiguousarray(log).ravel()
    samples = np.stack([flat.take(at + o) for o in (-2, -1, 0, 1, 2)]).astype(np.float64)
    g_minus = np.abs(samples[2] - samples[0])
    g_zero = np.abs(samples[3] - samples[1])
    g_plus = np.abs(samples[4] - samples[2])
    curvature = g_minus - 2 * g_zero + g_plus
    with np.errstate(divide="ignore", invalid="ignore"):
        offset = np.where(curvature < 0, 0.5 * (g_minus - g_plus) / curvature, 0.0)
    offset = np.clip(offset, -1.0, 1.0)
    return np.where(ok, pos + offset, pos)


def _decide(found: list[Detection]) -> list[Detection]:
    """Resolve duplicates of one target (a centre inside a better find's box) and sort."""
    ranked = sorted(found, key=lambda d: (-d.score, d.target, d.center))
    kept: list[Detection] = []
    kept_of: dict[str, list[Detection]] = {}
    for det in ranked:
        if not _inside_any(det.center, kept_of.get(det.target, ())):
            kept.append(det)
            kept_of.setdefault(det.target, []).append(det)
    return kept


def _inside_any(center: tuple[float, float], detections: Sequence[Detection]) -> bool:
    """Whether a centre lies in (or within a pixel of) the box of one of the detections."""
    u, v = center
    return any(
        d.box[0] - 1 <= u <= d.box[2] + 1 and d.box[1] - 1 <= v <= d.box[3] + 1 for d in detections
    )


_kernels_loaded = False


def _load_kernels() -> None:
    """Compile (the first time ever) or load (from Numba's cache) every kernel of the per-frame
    path, once a process, by recognising a small drawn square, so that no frame's time
    includes it."""
    global _kernels_loaded
    if _kernels_loaded:
        return
    _kernels_loaded = True  # the recognizer below must not load them again
    from ..targets import parse_target

    edges = [
        {"direction": "falling", "contrast": [20, 255]},
        {"side": "right", "distance": [3, 40], "direction": "rising", "contrast": [20, 255]},
    ]
    square = parse_target(
        {
            "name": "square",
            "horizontal": {"edges": edges, "min_lines": 2},
            "vertical": {"edges": edges, "min_lines": 2},
        }
    )
    frame = np.full((48, 48), 220, np.uint8)
    frame[14:34, 14:34] = 30
    try:
        Recognizer([square], engine="numba").recognize(frame)
        edges = _extract(frame, "cols", 40, 20.0, 1, None, "numba")  # the large-area path
        kernels().gather_areas(
            edges.line, edges.pos, edges.direction, edges.high, edges.low, np.zeros((1, 5), int)
        )
        values = np.zeros(1024, np.uint8)
        values.flags.writeable = False  # as a LogTable's are
        kernels().lookup(np.zeros((2, 2), np.uint16), values)  # 10-bit frames
    except BaseException:
        _kernels_loaded = False
        raise


class _Clock:
    """Milliseconds spent per stage, summed over repeated stamps."""

    def __init__(self) -> None:
        self._start = self._last = time.perf_counter()
        self._spent = dict.fromkeys(STAGES, 0.0)

    def stamp(self, stage: str) -> None:
        now = time.perf_counter()
        self._spent[stage] += (now - self._last) * 1000.0
        self._last = now

    def timings(self) -> dict[str, float]:
        out = dict(self._spent)
        out["total"] = (time.perf_counter() - self._start) * 1000.0
        return out
