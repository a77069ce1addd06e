"""Compiled kernels of identifier matching (Numba, the ``fast`` extra).

:func:`match` walks the combinations of :func:`~vislandmark.matching.match_identifiers` depth
first and gives them in its order; :func:`match_areas` matches one identifier on each of
several areas' edges, as :func:`~vislandmark.matching.match.match_areas` does.

Imported only through :func:`vislandmark._engine.kernels`.
"""

from __future__ import annotations

import numpy as np

from .._engine import jit
from .._kernels import first_at


@jit
def match(line, pos, direction, high, low, length, counts, allowances, near_k, far_k, cap):
    """Every find of every identifier, in :func:`~vislandmark.matching.match_identifiers`'s
    order: by identifier, then by primary edge, then by each further edge in turn.

    ``counts`` and ``allowances`` are :class:`~vislandmark.matching.IdentifierTable`'s
    ``packed_counts`` and ``packed_allowances``, ``near_k`` and ``far_k`` its ``windows``
    for lines of ``length`` pixels. Returns the first ``cap`` finds as (fields, index): fields
    of int32 with the rows line, first, last, l1 and ident, and index of shape (finds, K);
    and how many finds there are in all (call again with a larger ``cap`` when that is more).
    """
    width = allowances.shape[1]
    fields = np.empty((5, cap), np.int32)
    index = np.empty((cap, width), np.intp)
    n = _match_into(
        line, pos, direction, high, low, length, counts, allowances, near_k, far_k, fields, index, 0
    )
    kept = min(n, cap)
    return (fields[:, :kept].copy(), index[:kept].copy()), n


@jit
def _match_into(
    line, pos, direction, high, low, length, counts, allowances, near_k, far_k, fields, index, start
):
    """:func:`match`'s finds written into ``fields`` and ``index`` from column (row) ``start``
    on, as far as they have room; returns how many finds there are in all."""
    # The search over the edges stays in this one function: a call that takes arrays costs
    # their reference counts, which per edge would make the kernel several times slower.
    # in the order of matching.COUNT_FIELDS and matching.ALLOWANCE_FIELDS
    count, step, exclusive, near1, far1 = counts[0], counts[1], counts[2], counts[3], counts[4]
    t_direction, t_side = allowances[0], allowances[1]
    t_contrast_lo, t_contrast_hi = allowances[2], allowances[3]
    t_level_lo, t_level_hi = allowances[4], allowances[5]
    n_edges = pos.shape[0]
    width, n_ident = t_direction.shape
    contrast = high - low
    level = (high + low) * np.float32(0.5)
    line_start, line_stop = _line_spans(line)
    room = fields.shape[1] - start
    chosen = np.empty(width, np.intp)
    cursor = np.empty(width, np.int64)
    lo = np.empty(width, np.int64)
    hi = np.empty(width, np.int64)
    n = 0
    for ident in range(n_ident):
        last_k = count[ident] - 1
        window_start = 0  # the second edge's window moves right with the primary on a line
        for p in range(n_edges):
            if direction[p] != t_direction[0, ident]:
                continue
            if contrast[p] < t_contrast_lo[0, ident] or contrast[p] > t_contrast_hi[0, ident]:
                continue
            if line[p] % step[ident] != 0:
                continue
            chosen[:] = -1
            chosen[0] = p
            pos_p = np.int64(pos[p])
            l1 = np.int64(0)
            k = 1
            lo[1], hi[1] = _window(pos_p, near1[ident], far1[ident], t_side[1, ident], length)
            if window_start < line_start[p]:
                window_start = line_start[p]
            while window_start < line_stop[p] and pos[window_start] < lo[1]:
                window_start += 1
            cursor[1] = window_start
            while k >= 1:
                c = cursor[k]
                stop = line_stop[p]
                found = -1
                while c < stop and pos[c] <= hi[k]:
                    e = c
                    c += 1
                    if pos[e] < lo[k]:
                        continue
                    if direction[e] != t_direction[k, ident]:
                        continue
                    if (
                        contrast[e] < t_contrast_lo[k, ident]
                        or contrast[e] > t_contrast_hi[k, ident]
                    ):
                        continue
                    rel = level[e] - level[p]
                    if rel < t_level_lo[k, ident] or rel > t_level_hi[k, ident]:
                        continue
                    distinct = True
                    for j in range(1, k):
                        if chosen[j] == e:
                            distinct = False
                    if not distinct:
                        continue
                    found = e
                    break
                cursor[k] = c
                if found < 0:
                    chosen[k] = -1
                    k -= 1
                    continue
                chosen[k] = found
                if k == 1:
                    l1 = abs(np.int64(pos[found]) - pos_p)
                if k < last_k:
                    k += 1
                    near, far = near_k[k, ident, l1], far_k[k, ident, l1]
                    lo[k], hi[k] = _window(pos_p, near, far, t_side[k, ident], length)
                    cursor[k] = first_at(pos, line_start[p], line_stop[p], lo[k])
                    continue
                first, last = _extent(pos, chosen, k)
                if exclusive[ident]:
                    inside = _edges_within(pos, line_start[p], line_stop[p], first, last)
                    if inside != count[ident]:
                        continue
                if n < room:
                    _write_find(fields, index, start + n, line[p], first, last, l1, ident, chosen)
                n += 1
    return n


@jit
def _line_spans(line):
    """For each edge of ``line`` (sorted), where the edges of its line start and where they
    stop (the index after the last)."""
    n_edges = line.shape[0]
    line_start = np.empty(n_edges, np.int64)
    line_stop = np.empty(n_edges, np.int64)
    s = 0
    for e in range(n_edges):
        if e > 0 and line[e] != line[e - 1]:
            for f in range(s, e):
                line_stop[f] = e
            s = e
        line_start[e] = s
    for f in range(s, n_edges):
        line_stop[f] = n_edges
    return line_start, line_stop


@jit
def _window(pos_p, near, far, side, length):
    """(lo, hi), the positions from ``near`` to ``far`` pixels on the ``side`` (> 0: right) of
    the primary edge at ``pos_p``, within a line of ``length`` pixels."""
    if side > 0:
        return pos_p + near, min(pos_p + far, length - 1)
    return max(pos_p - far, 0), pos_p - near


@jit
def _extent(pos, chosen, k):
    """(first, last): the least and the greatest position of the edges ``chosen[: k + 1]``."""
    first, last = pos[chosen[0]], pos[chosen[0]]
    for j in range(1, k + 1):
        first = min(first, pos[chosen[j]])
        last = max(last, pos[chosen[j]])
    return first, last


@jit
def _edges_within(pos, start, stop, first, last):
    """How many of the edges ``start`` up to ``stop`` lie at positions [first, last]."""
    inside = 0
    for e in range(start, stop):
        if first <= pos[e] <= last:
            inside += 1
    return inside


@jit
def _write_find(fields, index, at, line, first, last, l1, ident, chosen):
    """One find into column (row) ``at`` of ``fields`` and ``index``."""
    fields[0, at] = line
    fields[1, at] = first
    fields[2, at] = last
    fields[3, at] = l1
    fields[4, at] = ident
    index[at] = chosen


@jit
def match_areas(
    line, pos, direction, high, low, bounds, length, which, counts, allowances, near_k, far_k
):
    """Identifier ``which[g]`` matched by :func:`match` on the edges ``bounds[g]`` up to
    ``bounds[g + 1]``, for every area g: all finds one area after the other as :func:`match`
    returns them, ``index`` into the whole edge arrays and ident the identifier's index in the
    table, and the areas' bounds in the finds."""
    width = allowances.shape[1]
    n_areas = which.shape[0]
    room = 0
    for g in range(n_areas):
        room += 4 * (bounds[g + 1] - bounds[g]) + 256
    fields = np.empty((5, room), np.int32)
    index = np.empty((room, width), np.intp)
    found = np.zeros(n_areas + 1, np.int64)
    for g in range(n_areas):
        j, a, b, n = which[g], bounds[g], bounds[g + 1], found[g]
        arguments = (line[a:b], pos[a:b], direction[a:b], high[a:b], low[a:b], length)
        tables = (
            counts[:, j : j + 1],
            allowances[:, :, j : j + 1],
            near_k[:, j : j + 1],
            far_k[:, j : j + 1],
        )
        total = _match_into(*arguments, *tables, fields, index, n)
        if n + total > fields.shape[1]:  # grow the room and match the area again
            grown = n + total + 4 * (bounds[n_areas] - b) + 256 * (n_areas - g)
            more_fields = np.empty((5, grown), np.int32)
            more_fields[:, :n] = fields[:, :n]
            more_index = np.empty((grown, width), np.intp)
            more_index[:n] = index[:n]
            fields, index = more_fields, more_index
            _match_into(*arguments, *tables, fields, index, n)
        for f in range(n, n + total):
            fields[4, f] = j
            for c in range(width):
                if index[f, c] >= 0:
                    index[f, c] += a
        found[g + 1] = n + total
    n = found[n_areas]
    return (fields[:, :n].copy(), index[:n].copy()), found
