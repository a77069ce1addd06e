"""Primary-edge feature matching of identifiers against the edges of a frame (thesis §5.1).

Every edge that fits the primary specification is a candidate; every edge on its line that fits
the second specification at the given side and distance extends it; each later edge must lie at
l1·Rmin − Px < l_k < l1·Rmax + Px from the primary edge (eq. 5-8, in whole pixels by
:mod:`.bounds`). Every combination is kept, not only the first found.

All lines and all identifiers are matched at once: edges are keyed by (line, pos), each stage's
search windows are found with ``searchsorted`` and expanded into candidate pairs, and every
identifier's allowances are looked up per candidate, so the work grows with the candidates, not
with the number of identifiers. With the ``numba`` engine a compiled kernel walks the same
combinations depth first, in the same order, from the table's packed arrays
(:data:`COUNT_FIELDS`, :data:`ALLOWANCE_FIELDS`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._engine import kernels, resolve_engine
from ..extraction.areas import AreaEdges
from ..extraction.edges import Edges
from ..targets import Identifier
from .bounds import distance_window, ratio_windows
from .criteria import within


@dataclass(frozen=True, eq=False)
class Matches:
    """Per-line finds of one identifier (or of several, told apart by ``ident``).

    Attributes
    ----------
    line : ndarray of int32, shape (M,)
        Scanned line of each find.
    index : ndarray of intp, shape (M, K)
        Indices into the :class:`~vislandmark.edges.Edges` of the K matched edges, in the
        identifier's order (primary first); −1 pads identifiers with fewer edges.
    first, last : ndarray of int32, shape (M,)
        Positions of the outermost matched edges.
    l1 : ndarray of int32, shape (M,)
        Distance from the primary to the second edge, pixels.
    ident : ndarray of int32, shape (M,)
        Which identifier each find belongs to (0 for a single identifier).
    """

    line: np.ndarray
    index: np.ndarray
    first: np.ndarray
    last: np.ndarray
    l1: np.ndarray
    ident: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.ident is None:
            object.__setattr__(self, "ident", np.zeros(self.line.shape[0], np.int32))

    def __len__(self) -> int:
        return int(self.line.shape[0])

    def subset(self, mask: np.ndarray) -> Matches:
        """The finds selected by a boolean mask or index array, order kept."""
        return Matches(
            self.line[mask],
            self.index[mask],
            self.first[mask],
            self.last[mask],
            self.l1[mask],
            self.ident[mask],
        )

    @property
    def center(self) -> np.ndarray:
        """Midpoint of the outermost matched edges, pixels along the line."""
        return (self.first + self.last) * 0.5


def match_identifier(edges: Edges, identifier: Identifier, *, engine: str = "auto") -> Matches:
    """Find one identifier's edge sequence on every scanned line.

    Parameters
    ----------
    edges : Edges
        Edges of the frame along the identifier's axis.
    identifier : Identifier
        The edge sequence; lines that are not a multiple of ``identifier.step`` are skipped.
    engine : {"auto", "numpy", "numba"}
        As for :func:`match_identifiers`.

    Returns
    -------
    Matches
        Every combination of edges that fits, sorted by line.

    Notes
    -----
    Per line (thesis §5.1, Fig. 5.8): (1) primary candidates by direction and contrast;
    (2) second edges on ``side`` within ``distance``; (3) each later edge within eq. 5-8; each
    edge also by direction, contrast and level relative to the primary. Matched edges are
    distinct. With ``exclusive``, a find with any other edge between its outermost edges is
    rejected (§7.1.2, Fig. 7.3).
    """
    return match_identifiers(edges, [identifier], engine=engine)


def match_identifiers(
    edges: Edges, identifiers: Sequence[Identifier] | IdentifierTable, *, engine: str = "auto"
) -> Matches:
    """Find several identifiers' edge sequences on every scanned line, all at once.

    Parameters
    ----------
    edges : Edges
        Edges of the frame along the identifiers' axis.
    identifiers : sequence of Identifier, or IdentifierTable
        The edge sequences, of any lengths (an :class:`IdentifierTable` of them saves building
        it again on every frame).
    engine : {"auto", "numpy", "numba"}
        Compiled kernel (the ``fast`` extra), NumPy, or the kernel when Numba is installed; the
        results are the same.

    Returns
    -------
    Matches
        The finds of every identifier, ``ident`` telling which, sorted by (ident, line); equal,
        identifier by identifier, to :func:`match_identifier`.
    """
    table = (
        identifiers if isinstance(identifiers, IdentifierTable) else IdentifierTable(identifiers)
    )
    if resolve_engine(engine) == "numba":
        return _match_compiled(edges, table)
    return _match(edges, table)


def _match(
    edges: Edges,
    table: IdentifierTable,
    key: np.ndarray | None = None,
    own: np.ndarray | None = None,
) -> Matches:
    """:func:`match_identifiers` in NumPy. ``key`` (sorted) tells the lines apart in place of
    :attr:`Edges.key`, pos being its last digit; with ``own``, edge e is a primary edge of
    identifier ``own[e]`` only."""
    n_edges = len(edges)
    contrast, level = edges.contrast, edges.level
    key = edges.key if key is None else key

    fits = (edges.direction[None, :] == table.direction[0][:, None]) & within(
        contrast[None, :], table.contrast_lo[0][:, None], table.contrast_hi[0][:, None]
    )
    if own is not None:
        fits &= own[None, :] == np.arange(fits.shape[0])[:, None]
    ident, primary = np.nonzero(fits)
    if table.any_step:
        keep = edges.line[primary] % table.step[ident] == 0
        ident, primary = ident[keep], primary[keep]
    chosen = np.full((primary.shape[0], table.width), -1, np.intp)
    chosen[:, 0] = primary
    l1 = np.zeros(primary.shape[0], np.int64)

    done = []
    for k in range(1, table.width):
        finished = table.count[ident] <= k if table.uneven else None
        if finished is not None and finished.any():
            done.append((ident[finished], chosen[finished], l1[finished]))
            live = ~finished
            ident, chosen, l1 = ident[live], chosen[live], l1[live]
        if ident.shape[0] == 0 or n_edges == 0:
            break
        ident, chosen, l1 = _extend(edges, key, contrast, level, table, ident, chosen, l1, k)
    if ident.shape[0]:
        done.append((ident, chosen, l1))
    if not done:
        return _empty(table.width)
    ident = np.concatenate([d[0] for d in done])
    chosen = np.concatenate([d[1] for d in done])
    l1 = np.concatenate([d[2] for d in done])
    if ident.shape[0] == 0:
        return _empty(table.width)

    if table.uneven:
        padded = chosen < 0
        positions = edges.pos[np.where(padded, 0, chosen)]
        first = np.where(padded, np.iinfo(np.int32).max, positions).min(axis=1)
        last = np.where(padded, -1, positions).max(axis=1)
    else:
        positions = edges.pos[chosen]
        first, last = positions.min(axis=1), positions.max(axis=1)
    lines = edges.line[chosen[:, 0]]
    exclusive = table.exclusive[ident]
    if exclusive.any():
        row_base = key[chosen[:, 0]] - edges.pos[chosen[:, 0]]
        inside = np.searchsorted(key, row_base + last, side="right") - np.searchsorted(
            key, row_base + first, side="left"
        )
        keep = ~exclusive | (inside == table.count[ident])
        ident, chosen, l1 = ident[keep], chosen[keep], l1[keep]
        first, last, lines = first[keep], last[keep], lines[keep]
    if table.single:
        return Matches(
            lines.astype(np.int32),
            chosen,
            first.astype(np.int32),
            last.astype(np.int32),
            l1.astype(np.int32),
            ident.astype(np.int32),
        )
    order = np.lexsort((lines, ident))
    return Matches(
        line=lines[order].astype(np.int32),
        index=chosen[order],
        first=first[order].astype(np.int32),
        last=last[order].astype(np.int32),
        l1=l1[order].astype(np.int32),
        ident=ident[order].astype(np.int32),
    )


def _extend(edges, key, contrast, level, table, ident, chosen, l1, k):
    """Each partial find extended by every edge that fits its identifier's k-th edge."""
    length = edges.line_length
    one = table.single

    def per_row(values: np.ndarray, rows: np.ndarray):
        return values[0] if one else values[rows]

    p = chosen[:, 0]
    pos_p = edges.pos[p].astype(np.int64)
    if k == 1:
        near = per_row(table.near, ident)
        far = per_row(table.far, ident)
    else:
        windows = table.windows(length)
        near, far = windows[0][k, ident, l1], windows[1][k, ident, l1]
    if one:
        if table.side[k][0] > 0:
            lo, hi = pos_p + near, np.minimum(pos_p + far, length - 1)
        else:
            lo, hi = np.maximum(pos_p - far, 0), pos_p - near
    else:
        right = table.side[k][ident] > 0
        lo = np.where(right, pos_p + near, np.maximum(pos_p - far, 0))
        hi = np.where(right, np.minimum(pos_p + far, length - 1), pos_p - near)
    base = key[p] - pos_p
    start = np.searchsorted(key, base + lo, side="left")
    stop = np.searchsorted(key, base + hi, side="right")
    owner, cand = expand_ranges(start, np.maximum(stop, start))
    row = None if one else ident[owner]
    c = contrast[cand]
    rel = level[cand] - level[p[owner]]
    # the criteria in their order (.criteria): the place is the search window above
    ok = edges.direction[cand] == per_row(table.direction[k], row)
    ok &= within(c, per_row(table.contrast_lo[k], row), per_row(table.contrast_hi[k], row))
    ok &= within(rel, per_row(table.level_lo[k], row), per_row(table.level_hi[k], row))
    for j in range(1, k):
        ok &= chosen[owner, j] != cand
    owner, cand = owner[ok], cand[ok]
    extended = chosen[owner]
    extended[:, k] = cand
    if k == 1:
        return ident[owner], extended, np.abs(edges.pos[cand].astype(np.int64) - pos_p[owner])
    return ident[owner], extended, l1[owner]


def _match_compiled(edges: Edges, table: IdentifierTable) -> Matches:
    """:func:`match_identifiers` by the compiled kernel, its buffer grown when it overflows."""
    arguments = (
        edges.line,
        edges.pos,
        edges.direction,
        edges.high,
        edges.low,
        edges.line_length,
        table.packed_counts,
        table.packed_allowances,
        *table.windows(edges.line_length),
    )
    cap = max(256, 4 * len(edges))
    found, total = kernels("matching").match(*arguments, cap)
    if total > cap:
        found, _ = kernels("matching").match(*arguments, total)
    return _unpacked(*found)


def match_areas(
    edges: AreaEdges, which: np.ndarray, table: IdentifierTable, *, engine: str
) -> tuple[Matches, np.ndarray]:
    """Identifier ``which[g]`` of ``table`` matched on area g's edges alone, for every area.

    Parameters
    ----------
    edges : AreaEdges
        The areas' edges along their lines (from
        :func:`~vislandmark.extraction.areas.area_edges`).
    which : ndarray of int64, shape (G,)
        Each area's identifier, increasing.
    table : IdentifierTable
        The identifiers.
    engine : {"numpy", "numba"}
        Resolved engine.

    Returns
    -------
    matches : Matches
        The areas' finds one area after the other, each area's sorted by line: sorted by
        (ident, line). ``ident`` is the identifier's index in ``table``; ``index`` points into
        the arrays of ``edges``, −1 padding it to the table's width.
    bounds : ndarray of int64, shape (G + 1,)
        Area g's finds are ``bounds[g]`` up to ``bounds[g + 1]``.
    """
    length = edges.shape[0]
    if engine == "numba":
        found, bounds = kernels("matching").match_areas(
            edges.line,
            edges.pos,
            edges.direction,
            edges.high,
            edges.low,
            edges.bounds,
            length,
            which,
            table.packed_counts,
            table.packed_allowances,
            *table.windows(length),
        )
        return _unpacked(*found), bounds
    # the areas' edges matched as one frame's: each area's lines told apart from the others'
    # by the key, each edge a primary edge of its area's identifier only
    area = np.repeat(np.arange(which.shape[0]), np.diff(edges.bounds))
    lines = int(edges.line.max(initial=0)) + 1
    key = (area * np.int64(lines) + edges.line) * (length + 1) + edges.pos
    joined = Edges(
        edges.line,
        edges.pos,
        edges.direction,
        edges.high,
        edges.low,
        "cols",
        edges.shape,
        edges.step,
    )
    found = _match(joined, table, key, which[area])
    bounds = np.append(np.searchsorted(found.ident, which), len(found)).astype(np.int64)
    return found, bounds


COUNT_FIELDS = ("count", "step", "exclusive", "near", "far")
"""The rows of :attr:`IdentifierTable.packed_counts`, in order (the matching kernel's)."""
ALLOWANCE_FIELDS = (
    "direction",
    "side",
    "contrast_lo",
    "contrast_hi",
    "level_lo",
    "level_hi",
    "ratio_lo",
    "ratio_hi",
    "slack",
)
"""The planes of :attr:`IdentifierTable.packed_allowances`, in order (the matching kernel's)."""


class IdentifierTable:
    """Identifiers' allowances as arrays indexed by (edge, identifier), built once.

    Parameters
    ----------
    identifiers : sequence of Identifier
        At least one, each of at least two edges.
    """

    def __init__(self, identifiers: Sequence[Identifier]) -> None:
        identifiers = list(identifiers)
        if not identifiers:
            raise ValueError("The parameter `identifiers` must hold at least one Identifier")
        short = [k for k, i in enumerate(identifiers) if len(i.edges) < 2]
        if short:
            raise ValueError(
                f"The parameter `identifiers` must hold identifiers of at least two edges "
                f"(a primary edge and one more); identifier {short[0]} has "
                f"{len(identifiers[short[0]].edges)}"
            )
        self.identifiers = identifiers
        n = len(identifiers)
        self.single = n == 1
        self.width = max(len(i.edges) for i in identifiers)
        shape = (self.width, n)
        self.count = np.array([len(i.edges) for i in identifiers])
        self.uneven = bool((self.count != self.width).any())
        self.step = np.array([i.step for i in identifiers])
        self.min_lines = np.array([i.min_lines for i in identifiers])
        self.margin = np.array([i.margin for i in identifiers], np.float64)
        self.any_step = bool((self.step > 1).any())
        self.exclusive = np.array([i.exclusive for i in identifiers])
        self.direction = np.zeros(shape, np.int8)
        self.side = np.zeros(shape, np.int8)
        self.contrast_lo = np.full(shape, np.inf)
        self.contrast_hi = np.full(shape, -np.inf)
        self.level_lo = np.full(shape, -np.inf)
        self.level_hi = np.full(shape, np.inf)
        self.ratio_lo = np.zeros(shape)
        self.ratio_hi = np.zeros(shape)
        self.slack = np.zeros(shape)
        self.near = np.ones(n, np.int64)
        self.far = np.zeros(n, np.int64)
        self._windows: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        for i, ident in enumerate(identifiers):
            for k, spec in enumerate(ident.edges):
                self.direction[k, i] = spec.direction
                self.side[k, i] = spec.side or 0
                self.contrast_lo[k, i], self.contrast_hi[k, i] = spec.contrast
                if spec.level is not None:
                    self.level_lo[k, i], self.level_hi[k, i] = spec.level
                if spec.ratio is not None:
                    self.ratio_lo[k, i], self.ratio_hi[k, i] = spec.ratio
                    self.slack[k, i] = spec.slack
                if spec.distance is not None:
                    self.near[i], self.far[i] = distance_window(spec.distance)
        self.packed_counts = np.stack([getattr(self, f) for f in COUNT_FIELDS]).astype(np.int64)
        self.packed_allowances = np.stack([getattr(self, f) for f in ALLOWANCE_FIELDS]).astype(
            np.float64
        )

    def windows(self, length: int) -> tuple[np.ndarray, np.ndarray]:
        """(near, far) of eq. 5-8 for lines of ``length`` pixels, int64 arrays of shape
        (K, N, length) indexed [edge, identifier, l1] (:func:`.bounds.ratio_windows`); kept
        for the last few lengths asked for."""
        found = self._windows.get(length)
        if found is None:
            if len(self._windows) >= 4:
                self._windows.pop(next(iter(self._windows)))
            found = ratio_windows(self.ratio_lo, self.ratio_hi, self.slack, length)
            self._windows[length] = found
        return found


def _unpacked(fields: np.ndarray, index: np.ndarray) -> Matches:
    """The Matches of the kernels' (fields, index): fields' rows are line, first, last, l1 and
    ident."""
    line, first, last, l1, ident = fields
    return Matches(line, index, first, last, l1, ident)


def _empty(width: int) -> Matches:
    empty = np.empty(0, np.int32)
    return Matches(empty, np.empty((0, width), np.intp), empty, empty, empty, empty)


def expand_ranges(start: np.ndarray, stop: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every (owner, index) with start[owner] <= index < stop[owner], owners in order."""
    counts = stop - start
    owner = np.repeat(np.arange(counts.shape[0]), counts)
    offsets = np.arange(owner.shape[0]) - np.repeat(np.cumsum(counts) - counts, counts)
    return owner, start[owner] + offsets
