"""Why a target is not found: how far the best candidate got, and the first criterion it failed.

:func:`explain` takes a frame through the stages of :meth:`Recognizer.recognize
<vislandmark.recognition.Recognizer.recognize>` for one target, within a box or over the whole
frame, and stops at the first stage nothing passes:

``edges``
    no edge along the rows of the box (the threshold of §4.2.1, the contrast of §4.3);
``matching``
    no line carries the identifier (§5.1): per line, the edge the search stopped at and the
    first of its criteria that failed, in the matcher's order (``distance`` or ``ratio``,
    ``direction``, ``contrast``, ``level``; then ``exclusive`` for a whole find);
``clustering``
    the lines that carry it are too few at one place (``min_lines``, §5.2);
``vertical``
    the vertical identifier fails in the candidate's local area, for the same criteria;
``geometry``
    the extent's height / width is outside ``geometry.aspect`` (§7.1.2);
``found``
    the target is detected (inside the box, when one is given).

The per-line search runs with NumPy over every line of the box at once, one identifier edge
after the other: a diagnostic, not the per-frame path.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._validate import check_box, check_image, check_type
from ..extraction.edges import Edges, extract_edges
from ..matching.criteria import CRITERIA as MATCHING_CRITERIA
from ..matching.criteria import Criterion, edge_checks, primary_checks
from ..matching.match import IdentifierTable, expand_ranges, match_identifier
from ..targets import Identifier, Target
from .bands import BandTables, passes_bands
from .clustering import cluster_labels, clusters, refine
from .decision import Detection
from .vertical import local_areas

STAGE_NAMES = ("edges", "matching", "clustering", "vertical", "geometry", "found")
"""The stages an explanation names, in the order the recognizer takes them."""
CRITERIA = (*(str(c) for c in MATCHING_CRITERIA), "min_lines", "aspect")
"""The criteria an explanation names: the matcher's own (:class:`~vislandmark.matching.criteria.
Criterion`), then the clustering's ``min_lines`` and the geometry's ``aspect``."""
MATCHED = "matched"
"""A line's outcome when it carries the whole identifier."""
FEW_EDGES = "too few edges"
"""A line's outcome when it has edges, but fewer than the identifier."""
NO_EDGE = "no edge"
"""A line's outcome when it has no edge (|G| under the threshold, or ΔB under the least
contrast)."""


@dataclass(frozen=True)
class Explanation:
    """Where recognition of one target stopped.

    Attributes
    ----------
    target : str
        The target's name.
    stage : str
        One of :data:`STAGE_NAMES`.
    criterion : str or None
        One of :data:`CRITERIA`, or None (``edges``, ``found``).
    edge : int or None
        Index of the identifier's edge that failed (0 the primary, as ``edges[0]`` in the
        target file); None when the failure is not one edge's.
    value : float or None
        What was measured: pixels (distance), l/l1 (ratio), +1 rising / −1 falling
        (direction), log levels (contrast, level), other edges between the matched ones
        (exclusive), lines (min_lines), height / width (aspect).
    allowed : (float, float) or float or None
        The allowed range, or the least number of lines (min_lines), or the direction
        (+1 / −1), or 0 other edges (exclusive).
    message : str
        One line for an operator.
    axis : {"horizontal", "vertical"}
        Which identifier the criterion belongs to.
    alternative : int
        Which identifier of the target (its index in the file).
    lines : (int, int) or None
        First and last line (rows, or columns for the vertical identifier) that failed this way.
    area : (int, int, int, int) or None
        Where it was looked for: the box (x0, y0, x1, y1, half-open), the local area for
        ``vertical``, or None for the whole frame.
    box : (int, int, int, int) or None
        The box asked about (x0, y0, x1, y1, half-open), None for the whole frame.
    outcome : tuple of (int, str)
        Each row of the box (of the frame, without a box) with the criterion that stopped the
        horizontal search there, or :data:`MATCHED`, :data:`FEW_EDGES`, :data:`NO_EDGE`.
    detection : Detection or None
        The detection, when the target is ``found``.
    """

    target: str
    stage: str
    criterion: str | None = None
    edge: int | None = None
    value: float | None = None
    allowed: tuple[float, float] | float | None = None
    message: str = "found"
    axis: str = "horizontal"
    alternative: int = 0
    lines: tuple[int, int] | None = None
    area: tuple[int, int, int, int] | None = None
    box: tuple[int, int, int, int] | None = field(default=None, repr=False)
    outcome: tuple[tuple[int, str], ...] = field(default=(), repr=False)
    detection: Detection | None = field(default=None, repr=False)

    def to_json(self, image: str) -> dict:
        """One image's explanation as an object: image, target, stage, criterion, edge (0 the
        primary), value, allowed, message, axis, alternative, lines, area."""
        allowed = list(self.allowed) if isinstance(self.allowed, tuple) else self.allowed
        return {
            "image": str(image),
            "target": self.target,
            "stage": self.stage,
            "criterion": self.criterion,
            "edge": self.edge,
            "value": None if self.value is None else round(float(self.value), 3),
            "allowed": allowed,
            "message": self.message,
            "axis": self.axis,
            "alternative": self.alternative,
            "lines": None if self.lines is None else list(self.lines),
            "area": None if self.area is None else list(self.area),
        }


def explain(recognizer, frame: np.ndarray, target: Target, box=None) -> Explanation:
    """Why ``target`` is (not) found in ``frame`` by ``recognizer``'s settings.

    Parameters
    ----------
    recognizer : Recognizer
        Its table, threshold, minimum contrast, clustering and engine are used; ``target``
        need not be one of its targets.
    frame : ndarray, shape (H, W)
        Grabber readings.
    target : Target
        The target to explain.
    box : (x0, y0, x1, y1), optional
        Pixels where the mark is (half-open); the whole frame by default.

    Returns
    -------
    Explanation
    """
    frame = check_image(frame, "frame")
    check_type(target, "target", Target)
    log = recognizer.table.apply(frame)
    shape = (int(log.shape[0]), int(log.shape[1]))
    area = None if box is None else check_box(box, shape, "box")
    whole = area if area is not None else (0, 0, shape[1], shape[0])
    single = type(recognizer)(
        [target],
        table=recognizer.table,
        threshold=recognizer.threshold,
        min_contrast=recognizer.min_contrast,
        cluster=recognizer.cluster,
        engine=recognizer.engine,
    )
    inside = [
        d for d in single.recognize(frame).detections if area is None or _inside(d.center, area)
    ]
    edges = extract_edges(
        log, threshold=recognizer.threshold, min_contrast=recognizer.min_contrast, roi=area
    )
    if inside:
        det = inside[0]
        search = _search(edges, target.horizontal[det.alternative])
        return Explanation(
            target.name,
            "found",
            message=f"found at ({det.center[0]:.1f}, {det.center[1]:.1f}), "
            f"{det.lines['horizontal']}/{det.lines['vertical']} lines",
            alternative=det.alternative,
            area=area,
            box=area,
            outcome=search.outcome(edges, whole),
            detection=det,
        )
    where = "in the box" if area is not None else "in the frame"
    if len(edges) == 0:
        return Explanation(
            target.name,
            "edges",
            message=f"no edge {where} (|G| > {recognizer.threshold}, contrast >= "
            f"{recognizer.min_contrast:g})",
            area=area,
            box=area,
            outcome=tuple((row, NO_EDGE) for row in range(whole[1], whole[3])),
        )
    searches = [_search(edges, ident) for ident in target.horizontal]
    best = max(range(len(searches)), key=lambda a: searches[a].progress)
    search = searches[best]
    outcome = search.outcome(edges, whole)
    common = {"alternative": best, "area": area, "box": area, "outcome": outcome}
    if not search.complete.any():
        return search.explanation(target, target.horizontal[best], "matching", "lines", **common)
    return _after_matching(recognizer, log, edges, target, best, common)


def _after_matching(recognizer, log, edges, target: Target, best: int, common) -> Explanation:
    """Where recognition stops when horizontal identifier ``best`` matches on some line of
    ``edges``: at the clustering, the vertical identifiers or the geometry."""
    engine = recognizer.engine
    ident = target.horizontal[best]
    table = IdentifierTable([ident])
    matches = match_identifier(edges, ident, engine=engine)
    candidates = clusters(matches, table, recognizer.cluster, engine=engine)
    if not candidates.n_lines:
        most = _largest_cluster(matches, table, recognizer.cluster, engine)
        return Explanation(
            target.name,
            "clustering",
            "min_lines",
            value=float(most),
            allowed=float(ident.min_lines),
            message=f"cluster of {most} line{'s' * (most != 1)}, needs {ident.min_lines}",
            **common,
        )
    refined = refine(log, candidates, engine=engine)
    k = int(np.argmax(candidates.n_lines))
    v_box = tuple(refined[k, :4])
    if target.vertical:
        failure = None
        for j, v_ident in enumerate(target.vertical):
            found, why = _vertical(log, refined, k, v_ident, recognizer, target, j, common)
            if found is not None:
                v_box = found
                break
            failure = why if failure is None or why.progress > failure.progress else failure
        else:
            return failure.explanation
    h_box = tuple(refined[k, :4])
    failed = _geometry(target, h_box, v_box, common)
    if failed is not None:
        return failed
    if target.bands and not passes_bands(
        log,
        h_box,
        BandTables(target.bands),
        threshold=recognizer.threshold,
        min_contrast=recognizer.min_contrast,
        engine=engine,
    ):
        return Explanation(
            target.name,
            "geometry",
            message="a band of the target is not found around the find, or another edge lies "
            "beside it within its clearance",
            **common,
        )
    return Explanation(
        target.name,
        "geometry",
        message="every stage passes, but the detection is outside the box or a better "
        "detection of the target covers it",
        **common,
    )


def _geometry(target: Target, h_box, v_box, common) -> Explanation | None:
    """The geometry's explanation of the extent of the horizontal find's box ``h_box`` and the
    vertical's ``v_box`` when its aspect is outside the allowed range; None when it is in."""
    extent = (
        min(h_box[0], v_box[0]),
        min(h_box[1], v_box[1]),
        max(h_box[2], v_box[2]),
        max(h_box[3], v_box[3]),
    )
    aspect = (extent[3] - extent[1]) / max(extent[2] - extent[0], 1e-9)
    allowed = target.geometry.aspect
    if allowed is not None and not allowed[0] <= aspect <= allowed[1]:
        return Explanation(
            target.name,
            "geometry",
            "aspect",
            value=aspect,
            allowed=allowed,
            message=f"geometry.aspect {aspect:.2f} outside [{allowed[0]:g}, {allowed[1]:g}]",
            **common,
        )
    return None


def _inside(center, box) -> bool:
    return box[0] - 0.5 <= center[0] <= box[2] - 0.5 and box[1] - 0.5 <= center[1] <= box[3] - 0.5


def _largest_cluster(matches, table, params, engine: str) -> int:
    """Distinct lines of the largest cluster of finds."""
    labels = cluster_labels(matches, table.step, params, engine=engine)
    pairs = np.unique(np.stack([labels, matches.line]), axis=1)
    return int(np.unique(pairs[0], return_counts=True)[1].max())


@dataclass
class _VerticalFailure:
    explanation: Explanation
    progress: tuple


def _vertical(log, refined, k, ident: Identifier, recognizer, target, j, common):
    """(vertical box, None) when ``ident`` is found in candidate k's local area, else
    (None, why)."""
    table = IdentifierTable([ident])
    areas = local_areas(
        refined,
        np.array([k], np.int64),
        np.array([0], np.int64),
        table.margin,
        log.shape,
        engine=recognizer.engine,
    )
    x0, y0, x1, y1 = (int(v) for v in areas.queries[0, 1:])
    inside = f"in the area (x {x0}–{x1 - 1}, y {y0}–{y1 - 1})"
    base = {**common, "axis": "vertical", "alternative": j, "area": (x0, y0, x1, y1)}
    edges = extract_edges(
        log,
        axis="cols",
        threshold=recognizer.threshold,
        min_contrast=recognizer.min_contrast,
        roi=(x0, y0, x1, y1),
    )
    if len(edges) == 0:
        why = Explanation(target.name, "vertical", message=f"vertical: no edge {inside}", **base)
        return None, _VerticalFailure(why, (-(10**9), 0.0))
    search = _search(edges, ident)
    if not search.complete.any():
        why = search.explanation(target, ident, "vertical", "columns", suffix=inside, **base)
        return None, _VerticalFailure(why, search.progress)
    matches = match_identifier(edges, ident, engine=recognizer.engine)
    found = clusters(matches, table, recognizer.cluster, engine=recognizer.engine)
    if not found.n_lines:
        most = _largest_cluster(matches, table, recognizer.cluster, recognizer.engine)
        why = Explanation(
            target.name,
            "vertical",
            "min_lines",
            value=float(most),
            allowed=float(ident.min_lines),
            message=f"vertical: cluster of {most} column{'s' * (most != 1)}, needs "
            f"{ident.min_lines} {inside}",
            **base,
        )
        return None, _VerticalFailure(why, (0, 0.0))
    c = int(np.argmax(found.n_lines))
    part = slice(int(found.bounds[c]), int(found.bounds[c + 1]))
    cols, first, last = found.line[part], found.first[part], found.last[part]
    return (cols.min() - 0.5, float(first.min()), cols.max() + 0.5, float(last.max())), None


@dataclass
class _Search:
    """Per line of the edges, the nearest miss: the combination of edges that violates the
    fewest criteria (then by least, relative to the allowed ranges), with the first criterion
    it violates (``depth``, the edge; ``criterion``; ``value``), or :data:`MATCHED`."""

    lines: np.ndarray
    count: np.ndarray
    score: np.ndarray
    depth: np.ndarray
    criterion: np.ndarray
    value: np.ndarray

    @property
    def complete(self) -> np.ndarray:
        return self.count == 0

    @property
    def progress(self) -> tuple:
        if self.lines.shape[0] == 0:
            return (-(10**9), 0.0)
        i = self._best()
        return (-int(self.count[i]), -float(self.score[i]))

    def _best(self) -> int:
        return int(np.lexsort((self.score, self.count))[0])

    def outcome(self, edges: Edges, box: tuple[int, int, int, int]) -> tuple[tuple[int, str], ...]:
        """(row, what stopped the search there) of every row of ``box``: the criterion, or
        :data:`MATCHED`; :data:`FEW_EDGES` where the row's ``edges`` are too few for the
        search to reach the identifier's last edge, :data:`NO_EDGE` where it has none."""
        names = [*(str(c) for c in MATCHING_CRITERIA), MATCHED]
        searched = dict(zip(self.lines.tolist(), (names[c] for c in self.criterion.tolist())))
        with_edges = set(edges.line.tolist())
        return tuple(
            (row, searched.get(row, FEW_EDGES if row in with_edges else NO_EDGE))
            for row in range(box[1], box[3])
        )

    def explanation(self, target, ident, stage, kind, *, suffix="", **common) -> Explanation:
        prefix = "vertical: " if stage == "vertical" else ""
        if self.lines.size == 0:
            text = f"no {kind[:-1]} holds the {len(ident.edges)} edges of the identifier"
            message = prefix + text + (f" {suffix}" if suffix else "")
            return Explanation(target.name, stage, message=message, **common)
        i = self._best()
        depth, code = int(self.depth[i]), int(self.criterion[i])
        criterion = MATCHING_CRITERIA[code]
        same = (self.depth == depth) & (self.criterion == code) & (self.count == self.count[i])
        lines = (int(self.lines[same].min()), int(self.lines[same].max()))
        value = float(np.median(self.value[same]))
        spec = ident.edges[min(depth, len(ident.edges) - 1)]
        edge = None if criterion is Criterion.EXCLUSIVE else depth
        allowed = {
            Criterion.DISTANCE: spec.distance,
            Criterion.RATIO: spec.ratio,
            Criterion.DIRECTION: float(spec.direction),
            Criterion.CONTRAST: spec.contrast,
            Criterion.LEVEL: spec.level,
            Criterion.EXCLUSIVE: 0.0,
        }[criterion]
        span = (
            f"{kind} {lines[0]}–{lines[1]}" if lines[0] != lines[1] else f"{kind[:-1]} {lines[0]}"
        )
        name = "rising" if spec.direction > 0 else "falling"
        if criterion is Criterion.EXCLUSIVE:
            text = f"{span}: {value:g} other edge(s) between the matched edges (exclusive)"
        elif criterion is Criterion.DIRECTION and depth == 0:
            text = f"{span}: no {name} primary edge (edge 1) where the mark's edges are"
        elif criterion is Criterion.DIRECTION:
            text = f"{span}: edge {depth + 1} {'rising' if value > 0 else 'falling'}, needs {name}"
        elif criterion is Criterion.CONTRAST and depth == 0:
            text = (
                f"no {name} edge with contrast in [{spec.contrast[0]:g}, {spec.contrast[1]:g}] "
                f"({span}: edge 1 contrast {value:.1f})"
            )
        else:
            unit = " px" if criterion is Criterion.DISTANCE else ""
            text = (
                f"{span}: edge {depth + 1} {criterion} {value:.2f}{unit} outside "
                f"[{allowed[0]:.2f}, {allowed[1]:.2f}]"
            )
        return Explanation(
            target.name,
            stage,
            criterion,
            edge=edge,
            value=value,
            allowed=allowed,
            message=prefix + text + (f" {suffix}" if suffix else ""),
            lines=lines,
            **common,
        )


_NONE = len(MATCHING_CRITERIA)
BEAM = 16
"""Partial combinations kept per line at each edge of the search."""


def _search(edges: Edges, ident: Identifier) -> _Search:
    """The nearest miss of the identifier on every line of ``edges`` at once, edge by edge:
    every edge of the line is tried for every identifier edge, each criterion it violates is
    counted, and the :data:`BEAM` best partial combinations of each line go on."""
    count_edges = len(ident.edges)
    pos = edges.pos.astype(np.int64)
    contrast, level, direction = edges.contrast, edges.level, edges.direction
    n = len(edges)
    count, score = np.zeros(n, np.int64), np.zeros(n)
    depth, criterion, value = np.full(n, -1), np.full(n, _NONE), np.zeros(n)
    for name, out, measured, width in primary_checks(ident.edges[0], direction, contrast):
        _count(out, name, measured, width, 0, count, score, depth, criterion, value)
    state = _State(
        line=edges.line.astype(np.int64),
        chosen=np.arange(n)[:, None],
        l1=np.zeros(n, np.int64),
        count=count,
        misplaced=np.zeros(n, np.int64),
        score=score,
        depth=depth,
        criterion=criterion,
        value=value,
    ).pruned()
    starts = np.searchsorted(edges.line, edges.line, side="left")
    stops = np.searchsorted(edges.line, edges.line, side="right")
    for k in range(1, count_edges):
        spec = ident.edges[k]
        p = state.chosen[:, 0]
        owner, cand = expand_ranges(starts[p], stops[p])
        distinct = np.all(state.chosen[owner] != cand[:, None], axis=1)
        owner, cand = owner[distinct], cand[distinct]
        along = (pos[cand] - pos[p[owner]]) * spec.side
        l1 = np.abs(pos[cand] - pos[p[owner]]) if k == 1 else state.l1[owner]
        rel = level[cand] - level[p[owner]]
        checks = edge_checks(spec, k, along, l1, direction[cand], contrast[cand], rel)
        count = state.count[owner].copy()
        misplaced = state.misplaced[owner] + (checks[0][1] > 0)
        score = state.score[owner].copy()
        depth = state.depth[owner].copy()
        criterion = state.criterion[owner].copy()
        value = state.value[owner].copy()
        for name, out, measured, width in checks:
            _count(out, name, measured, width, k, count, score, depth, criterion, value)
        state = _State(
            line=state.line[owner],
            chosen=np.concatenate([state.chosen[owner], cand[:, None]], axis=1),
            l1=l1,
            count=count,
            misplaced=misplaced,
            score=score,
            depth=depth,
            criterion=criterion,
            value=value,
        ).pruned()
    if state.line.shape[0] and ident.exclusive:
        first, last = pos[state.chosen].min(axis=1), pos[state.chosen].max(axis=1)
        base = edges.key[state.chosen[:, 0]] - pos[state.chosen[:, 0]]
        inside = np.searchsorted(edges.key, base + last, side="right")
        inside -= np.searchsorted(edges.key, base + first, side="left")
        bad = inside > count_edges
        state.count += bad
        state.score += (inside - count_edges) * 1.0
        first_bad = bad & (state.depth < 0)
        state.depth[first_bad] = count_edges
        state.criterion[first_bad] = Criterion.EXCLUSIVE.code
        state.value[first_bad] = (inside - count_edges)[first_bad]
    best = state.pruned(beam=1)
    best.depth[best.count == 0] = count_edges + 1
    return _Search(best.line, best.count, best.score, best.depth, best.criterion, best.value)


@dataclass
class _State:
    """Partial combinations of edges, one per row of ``chosen``, and their violations."""

    line: np.ndarray
    chosen: np.ndarray
    l1: np.ndarray
    count: np.ndarray
    misplaced: np.ndarray
    score: np.ndarray
    depth: np.ndarray
    criterion: np.ndarray
    value: np.ndarray

    def pruned(self, beam: int = BEAM) -> _State:
        """The ``beam`` best of each line (fewest violations, then fewest edges out of place,
        then least violation), by line."""
        order = np.lexsort((self.score, self.misplaced, self.count, self.line))
        lines = self.line[order]
        rank = np.arange(lines.shape[0]) - np.searchsorted(lines, lines, side="left")
        keep = order[rank < beam]
        return _State(*(getattr(self, f)[keep] for f in _STATE_FIELDS))


_STATE_FIELDS = (
    "line",
    "chosen",
    "l1",
    "count",
    "misplaced",
    "score",
    "depth",
    "criterion",
    "value",
)


def _count(out, name: Criterion, measured, width, k: int, count, score, depth, criterion, value):
    """Add one criterion's violations (``out`` > 0) to the combinations' counts and scores, and
    make it the first failure of those that had none (edge ``k``), in place."""
    bad = out > 0
    count += bad
    score += out / np.maximum(width, 1.0)
    first = bad & (depth < 0)
    depth[first] = k
    criterion[first] = name.code
    value[first] = np.broadcast_to(np.asarray(measured, float), first.shape)[first]
