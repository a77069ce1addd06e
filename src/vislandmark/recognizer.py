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

import numpy as np

from ._engine import kernels, resolve_engine
from ._validate import check_int, check_number, check_roi
from .edges import extract_edges
from .logtable import LogTable
from .matching import IdentifierTable, Matches, _expand, match_identifiers
from .targets import Target

STAGES = ("log", "edges_rows", "matching", "clustering", "vertical", "decision")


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
        log = self.table.apply(frame)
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
        groups: list[_Cluster] = []
        for area in areas:
            edges = extract_edges(
                log,
                "rows",
                self.threshold,
                self.min_contrast,
                self.row_step,
                roi=area,
                engine=self.engine,
            )
            clock.stamp("edges_rows")
            matches = match_identifiers(edges, self._rows, engine=self.engine)
            clock.stamp("matching")
            groups += _clusters(matches, self._rows, self.cluster, self.engine)
            clock.stamp("clustering")
        boxes, centers = _refine(log, groups, self.engine)
        clock.stamp("clustering")
        vertical = self._vertical_evidence(log, groups, boxes)
        clock.stamp("vertical")
        order = sorted(range(len(groups)), key=lambda k: (groups[k].ident, -groups[k].n_lines))
        found: list[Detection] = []
        for k in order:
            index, alternative = self._horizontal[groups[k].ident]
            target = self.targets[index]
            if _inside_any(centers[k], [d for d in found if d.target == target.name]):
                continue
            v = vertical(index, boxes[k]) if target.vertical else None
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
            found.append(
                Detection(
                    target=target.name,
                    box=box,
                    center=centers[k],
                    lines={"horizontal": groups[k].n_lines, "vertical": v_lines},
                    alternative=alternative,
                    vertical_alternative=v_alt,
                    extent=extent,
                )
            )
        clock.stamp("vertical")
        detections = _decide(found)
        clock.stamp("decision")
        return Recognition(detections, shape, dark, clock.timings())

    def _vertical_evidence(self, log: np.ndarray, groups: list[_Cluster], boxes):
        """A function (target index, box) -> the best vertical find in the box's local area.

        The columns of the union of every candidate's local areas are extracted once, all
        vertical identifiers are matched on them at once and their finds clustered; a
        candidate's vertical find is the largest cluster's part inside its own local area (the
        finds inside an area are exactly those of extracting the area alone).
        """
        shape = log.shape
        wanted = [
            (k, self.targets[self._horizontal[g.ident][0]].vertical) for k, g in enumerate(groups)
        ]
        areas = [
            _local_area(boxes[k], ident.margin, shape) for k, idents in wanted for ident in idents
        ]
        if not areas:
            return lambda index, box: None
        areas = np.array(areas)
        union = (
            int(areas[:, 0].min()),
            int(areas[:, 1].min()),
            int(areas[:, 2].max()),
            int(areas[:, 3].max()),
        )
        edges = extract_edges(
            log,
            "cols",
            self.threshold,
            self.min_contrast,
            self.col_step,
            roi=union,
            engine=self.engine,
        )
        matches = match_identifiers(edges, self._cols, engine=self.engine)
        labels = _cluster_labels(matches, self._cols, self.cluster, self.engine)
        return _vertical_lookup(matches, labels, self._cols, self._vertical_of, shape, self.engine)


def _vertical_lookup(
    matches: Matches,
    labels: np.ndarray,
    table: IdentifierTable,
    by_target: dict,
    shape: tuple[int, int],
    engine: str = "numpy",
):
    """The best vertical find of a target inside a box's local area, from clustered finds."""
    width = shape[1] + 1

    def best_in(index: int, box):
        best = None
        for j, alternative in by_target.get(index, ()):
            ident = table.identifiers[j]
            x0, y0, x1, y1 = _local_area(box, ident.margin, shape)
            if engine == "numba":
                n_lines, col0, col1, row0, row1 = kernels().best_cluster_in(
                    matches.ident,
                    matches.line,
                    matches.first,
                    matches.last,
                    labels,
                    j,
                    x0,
                    y0,
                    x1,
                    y1,
                )
                if n_lines >= ident.min_lines and (best is None or n_lines > best[0]):
                    best = (
                        int(n_lines),
                        alternative,
                        (col0 - 0.5, float(row0), col1 + 0.5, float(row1)),
                    )
                continue
            inside = np.flatnonzero(
                (matches.ident == j)
                & (matches.line >= x0)
                & (matches.line < x1)
                & (matches.first >= y0)
                & (matches.last < y1)
            )
            if inside.shape[0] < ident.min_lines:
                continue
            pairs = np.unique(labels[inside] * width + matches.line[inside])
            values, counts = np.unique(pairs // width, return_counts=True)
            top = int(np.argmax(counts))
            n_lines = int(counts[top])
            if n_lines < ident.min_lines or (best is not None and n_lines <= best[0]):
                continue
            members = inside[labels[inside] == values[top]]
            col0, col1 = int(matches.line[members].min()), int(matches.line[members].max())
            row0, row1 = float(matches.first[members].min()), float(matches.last[members].max())
            best = (n_lines, alternative, (col0 - 0.5, row0, col1 + 0.5, row1))
        return best

    return best_in


def _refine(log: np.ndarray, groups: list[_Cluster], engine: str = "numpy"):
    """Sub-pixel boxes and centres of horizontal finds, all at once.

    The box spans the outermost matched edges, refined to sub-pixel (:func:`_subpixel`), and
    the outer boundaries of the first and last lines; the centre is the mean midpoint of the
    matched lines and their mean line.
    """
    if not groups:
        return [], []
    line = np.concatenate([g.matches.line[g.members] for g in groups])
    outer = np.concatenate(
        [
            np.concatenate([g.matches.first[g.members] for g in groups]),
            np.concatenate([g.matches.last[g.members] for g in groups]),
        ]
    )
    counts = np.array([g.members.shape[0] for g in groups])
    bounds = np.concatenate([[0], np.cumsum(counts)])
    if engine == "numba":
        x0, y0, x1, y1, u, v = (
            kernels().refine(log, line, outer[: line.shape[0]], outer[line.shape[0] :], bounds).T
        )
    else:
        refined = _subpixel(log, np.concatenate([line, line]), outer)
        first, last = refined[: line.shape[0]], refined[line.shape[0] :]
        starts = bounds[:-1]
        x0 = np.minimum.reduceat(first, starts)
        x1 = np.maximum.reduceat(last, starts)
        y0 = np.minimum.reduceat(line, starts) - 0.5
        y1 = np.maximum.reduceat(line, starts) + 0.5
        # summed in order (bincount), as the compiled kernel sums
        cluster = np.repeat(np.arange(len(groups)), counts)
        u = np.bincount(cluster, (first + last) * 0.5, len(groups)) / counts
        v = np.bincount(cluster, line.astype(np.float64), len(groups)) / counts
    boxes = [tuple(float(c) for c in b) for b in zip(x0, y0, x1, y1)]
    centers = [(float(a), float(b)) for a, b in zip(u, v)]
    return boxes, centers


def _local_area(box, margin: float, shape: tuple[int, int]) -> tuple[int, int, int, int]:
    """A box grown on every side by ``margin`` times its size, in whole pixels, in the image."""
    height, width = shape
    grow_x, grow_y = margin * (box[2] - box[0]), margin * (box[3] - box[1])
    return (
        max(0, math.floor(box[0] - grow_x)),
        max(0, math.floor(box[1] - grow_y)),
        min(width, math.ceil(box[2] + grow_x) + 1),
        min(height, math.ceil(box[3] + grow_y) + 1),
    )


@dataclass(frozen=True, eq=False)
class _Cluster:
    """Per-line finds grouped into one find; positions along the line, lines across."""

    matches: Matches
    members: np.ndarray
    n_lines: int
    ident: int = 0

    @property
    def box(self) -> tuple[int, int, int, int]:
        """(first, line, last, line): outermost positions along the lines, first and last line."""
        m = self.members
        return (
            int(self.matches.first[m].min()),
            int(self.matches.line[m].min()),
            int(self.matches.last[m].max()),
            int(self.matches.line[m].max()),
        )


def _clusters(
    matches: Matches, table: IdentifierTable, params: ClusterParams, engine: str = "numpy"
) -> list[_Cluster]:
    """Groups of finds whose outer edges agree on neighbouring scanned lines (step 4), those
    with at least their identifier's ``min_lines`` distinct lines."""
    if len(matches) == 0:
        return []
    labels = _cluster_labels(matches, table, params, engine)
    if engine == "numba":
        members, starts, n_lines, ident_of = kernels().group_clusters(
            labels, matches.line, matches.ident, table.min_lines
        )
        return [
            _Cluster(matches, members[starts[c] : starts[c + 1]], int(n_lines[c]), int(ident_of[c]))
            for c in range(n_lines.shape[0])
        ]
    stride = np.int64(matches.line.max()) + 1
    pairs = np.unique(labels * stride + matches.line)
    values, n_lines = np.unique(pairs // stride, return_counts=True)
    ident_of = matches.ident[values]  # a label is its smallest member's index
    keep = np.flatnonzero(n_lines >= table.min_lines[ident_of])
    if keep.shape[0] == 0:
        return []
    order = np.argsort(labels, kind="stable")
    bounds = np.searchsorted(labels[order], values[keep])
    ends = np.searchsorted(labels[order], values[keep], side="right")
    return [
        _Cluster(matches, np.sort(order[lo:hi]), int(n_lines[k]), int(ident_of[k]))
        for lo, hi, k in zip(bounds, ends, keep)
    ]


def _cluster_labels(
    matches: Matches, table: IdentifierTable, params: ClusterParams, engine: str = "numpy"
) -> np.ndarray:
    """A cluster label for every find (the smallest index in its cluster): finds of one
    identifier on scanned lines at most ``max_gap`` lines apart whose outer edges agree within
    the tolerance are joined. ``matches`` must be sorted by (ident, line)."""
    n = len(matches)
    if n == 0:
        return np.empty(0, np.int64)
    if engine == "numba":
        return kernels().cluster_labels(
            matches.ident,
            matches.line,
            matches.first,
            matches.last,
            matches.l1,
            table.step,
            params.tolerance,
            params.tolerance_ratio,
            params.max_gap,
        )
    reach = (params.max_gap + 1) * table.step[matches.ident].astype(np.int64)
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
    for det in ranked:
        if not _inside_any(det.center, [k for k in kept if k.target == det.target]):
            kept.append(det)
    return kept


def _inside_any(center: tuple[float, float], detections: list[Detection]) -> bool:
    """Whether a centre lies in (or within a pixel of) the box of one of the detections."""
    u, v = center
    return any(
        d.box[0] - 1 <= u <= d.box[2] + 1 and d.box[1] - 1 <= v <= d.box[3] + 1 for d in detections
    )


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
