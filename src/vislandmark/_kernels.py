"""Compiled kernels of the sparse stages (Numba, the ``fast`` extra).

The dense full-frame passes (log table, central difference, threshold) stay with OpenCV; what
follows them works on some thousands of candidate pixels and edges, where a NumPy call costs more
in overhead than in work. These kernels do the same arithmetic as the NumPy code they stand in for
(:mod:`~vislandmark.edgepick` and :mod:`~vislandmark.contrast` after the threshold,
:func:`~vislandmark.matching.match_identifiers`, the recognizer's clusters, sub-pixel boxes and
vertical look-up) and give the same results in the same order; the tests hold them to that.

Imported only through :func:`vislandmark._engine.kernels`, so that ``import vislandmark`` does
not load Numba. Compiled on first use and cached beside this file (or in Numba's user cache).
"""

from __future__ import annotations

import numba
import numpy as np


def _jit(fn):
    try:
        return numba.njit(cache=True, nogil=True)(fn)
    except RuntimeError:  # no writable cache location: compile on every start instead
        return numba.njit(nogil=True)(fn)


@_jit
def lookup(frame, values):
    """``values[frame]`` for a C-contiguous frame of readings, and the largest reading (readings
    past the table's end look up its last entry; the caller refuses them)."""
    flat = frame.reshape(-1)
    out = np.empty(flat.shape[0], np.uint8)
    last = values.shape[0] - 1
    top = 0
    for i in range(flat.shape[0]):
        reading = flat[i]
        top = max(top, reading)
        out[i] = values[min(reading, last)]
    return out.reshape(frame.shape), top


@_jit
def _edge_arrays(n):
    """Room for n edges: empty (line, pos, direction, high, low) arrays."""
    return (
        np.empty(n, np.int32),
        np.empty(n, np.int32),
        np.empty(n, np.int8),
        np.empty(n, np.float32),
        np.empty(n, np.float32),
    )


@_jit
def _first_edges(arrays, n):
    """Copies of the first n edges of (line, pos, direction, high, low) arrays."""
    return (
        arrays[0][:n].copy(),
        arrays[1][:n].copy(),
        arrays[2][:n].copy(),
        arrays[3][:n].copy(),
        arrays[4][:n].copy(),
    )


@_jit
def _nonzero(mask):
    """Flat indices of the non-zero bytes of a C-contiguous uint8 array, in order, skipping
    zero bytes eight at a time."""
    flat = mask.reshape(-1)
    total = flat.shape[0]
    n_words = total // 8
    words = flat[: n_words * 8].view(np.uint64)
    out = np.empty(total, np.int64)
    n = 0
    for j in range(n_words):
        if words[j] == 0:
            continue
        for i in range(8 * j, 8 * j + 8):
            if flat[i] != 0:
                out[n] = i
                n += 1
    for i in range(8 * n_words, total):
        if flat[i] != 0:
            out[n] = i
            n += 1
    return out[:n]


@_jit
def edges_from_mask(window, mask, min_contrast, first_line, step, xa, x0, x1, length):
    """Edges of a thresholded window: runs, eq. 4-5 positions, eq. 4-7 sides, the filters.

    ``mask`` (C-contiguous, shape (h, w − 2)) is non-zero where |G| at column x + 1 of
    ``window`` exceeds the threshold. Returns (line, pos, direction, high, low) with lines and
    positions already in frame coordinates, and only the edges that
    :func:`~vislandmark.edges.extract_edges` keeps.
    """
    return _edges_from_candidates(
        window, _nonzero(mask), min_contrast, first_line, step, xa, x0, x1, length
    )


@_jit
def area_edges(log, queries, threshold, min_contrast, step):
    """The edges along the columns of each query's area (x0, y0, x1, y1 in columns 1 to 4 of
    ``queries``), each as
    :func:`~vislandmark.edges.extract_edges` gives them for ``axis="cols", roi=area``, one
    after the other: (line, pos, direction, high, low, bounds), area q's edges being
    ``bounds[q]`` up to ``bounds[q + 1]``. The central difference and the threshold are
    computed here, pixel by pixel, which is faster than OpenCV's passes over small areas."""
    areas = queries[:, 1:]
    height, width = log.shape
    margin = height if threshold == 0 else 255 // threshold + 4
    n_areas = areas.shape[0]
    total = 0
    for q in range(n_areas):
        first_line = -(-areas[q, 0] // step) * step
        n_cols = max(0, (areas[q, 2] - first_line + step - 1) // step)
        total += n_cols * (min(height, areas[q, 3] + margin) - max(0, areas[q, 1] - margin))
    out_line, out_pos, out_dir, out_high, out_low = _edge_arrays(total)
    bounds = np.zeros(n_areas + 1, np.int64)
    n = 0
    for q in range(n_areas):
        x0, y0, x1, y1 = areas[q, 0], areas[q, 1], areas[q, 2], areas[q, 3]
        first_line = -(-x0 // step) * step
        n_cols = max(0, (x1 - first_line + step - 1) // step)
        ya, yb = max(0, y0 - margin), min(height, y1 + margin)
        if n_cols > 0 and yb - ya >= 3:
            window = np.empty((n_cols, yb - ya), np.uint8)
            for r in range(n_cols):
                for y in range(ya, yb):
                    window[r, y - ya] = log[y, first_line + r * step]
            mw = yb - ya - 2
            candidates = np.empty(n_cols * mw, np.int64)
            m = 0
            for r in range(n_cols):
                for x in range(1, yb - ya - 1):
                    g = np.int32(window[r, x + 1]) - np.int32(window[r, x - 1])
                    if g > threshold or g < -threshold:
                        candidates[m] = r * mw + x - 1
                        m += 1
            line, pos, direction, high, low = _edges_from_candidates(
                window, candidates[:m], min_contrast, first_line, step, ya, y0, y1, height
            )
            k = line.shape[0]
            out_line[n : n + k] = line
            out_pos[n : n + k] = pos
            out_dir[n : n + k] = direction
            out_high[n : n + k] = high
            out_low[n : n + k] = low
            n += k
        bounds[q + 1] = n
    return _first_edges((out_line, out_pos, out_dir, out_high, out_low), n) + (bounds,)


@_jit
def gather_areas(line, pos, direction, high, low, queries):
    """The edges (sorted by line and position) inside each query's area (x0, y0, x1, y1 in
    columns 1 to 4 of ``queries``): lines x0 <= line < x1, positions y0 <= pos < y1, one area
    after the other, as :func:`area_edges` returns them."""
    areas = queries[:, 1:]
    n_areas = areas.shape[0]
    spans = np.empty((n_areas, 2), np.int64)
    total = 0
    for q in range(n_areas):
        spans[q, 0] = _first_at(line, 0, line.shape[0], areas[q, 0])
        spans[q, 1] = _first_at(line, spans[q, 0], line.shape[0], areas[q, 2])
        total += spans[q, 1] - spans[q, 0]
    out_line, out_pos, out_dir, out_high, out_low = _edge_arrays(total)
    bounds = np.zeros(n_areas + 1, np.int64)
    n = 0
    for q in range(n_areas):
        for e in range(spans[q, 0], spans[q, 1]):
            if areas[q, 1] <= pos[e] < areas[q, 3]:
                out_line[n] = line[e]
                out_pos[n] = pos[e]
                out_dir[n] = direction[e]
                out_high[n] = high[e]
                out_low[n] = low[e]
                n += 1
        bounds[q + 1] = n
    return _first_edges((out_line, out_pos, out_dir, out_high, out_low), n) + (bounds,)


@_jit
def _edges_from_candidates(window, candidates, min_contrast, first_line, step, xa, x0, x1, length):
    """The edges of :func:`edges_from_mask` from the flat indices (into the (h, w − 2) mask)
    of the candidate pixels, in order."""
    w = window.shape[1]
    mw = w - 2
    m = candidates.shape[0]
    out_line, out_pos, out_dir, out_high, out_low = _edge_arrays(m)
    threshold_contrast = np.float32(min_contrast)
    half = np.float32(0.5)
    n = 0
    c = 0
    row, row_start = 0, 0
    while c < m:
        while candidates[c] >= row_start + mw:
            row += 1
            row_start += mw
        first = candidates[c] - row_start + 1
        sign = 1 if window[row, first + 1] > window[row, first - 1] else -1
        last = first
        c += 1
        while c < m and candidates[c] == candidates[c - 1] + 1:
            x = last + 1
            if x > mw or (1 if window[row, x + 1] > window[row, x - 1] else -1) != sign:
                break
            last = x
            c += 1
        p = first + (last - first) // 2
        pos = p + xa
        if p < 4 or p > w - 5 or pos < x0 or pos >= x1 or pos < 4 or pos > length - 5:
            continue
        left = (np.float32(window[row, p - 3]) + np.float32(window[row, p - 4])) * half
        right = (np.float32(window[row, p + 3]) + np.float32(window[row, p + 4])) * half
        if sign > 0:
            high, low = right, left
        else:
            high, low = left, right
        contrast = high - low
        if contrast >= threshold_contrast and contrast > 0:
            out_line[n] = first_line + row * step
            out_pos[n] = pos
            out_dir[n] = sign
            out_high[n] = high
            out_low[n] = low
            n += 1
    return _first_edges((out_line, out_pos, out_dir, out_high, out_low), n)


@_jit
def _first_at(pos, start, stop, value):
    """The first index in [start, stop) whose sorted ``pos`` is >= value (stop if none)."""
    while start < stop:
        middle = (start + stop) // 2
        if pos[middle] < value:
            start = middle + 1
        else:
            stop = middle
    return start


@_jit
def _round9(value):
    """``np.round(value, 9)`` as NumPy computes it: the eq. 5-8 bounds of
    :func:`~vislandmark.matching.match_identifiers` are rounded so."""
    return np.rint(value * 1e9) / 1e9


@_jit
def match(line, pos, direction, high, low, length, counts, allowances, cap):
    """Every find of every identifier, in :func:`~vislandmark.matching.match_identifiers`'s
    order: by identifier, then by primary edge, then by each further edge in turn.

    ``counts`` and ``allowances`` are :class:`~vislandmark.matching.IdentifierTable`'s
    ``packed_counts`` and ``packed_allowances``. Returns (line, index, first, last, l1, ident)
    of the first ``cap`` finds, and how many there are in all (call again with a larger
    ``cap`` when that is more).
    """
    # in the order of matching.COUNT_FIELDS and matching.ALLOWANCE_FIELDS
    count, step, exclusive, near1, far1 = counts[0], counts[1], counts[2], counts[3], counts[4]
    t_direction, t_side = allowances[0], allowances[1]
    t_contrast_lo, t_contrast_hi = allowances[2], allowances[3]
    t_level_lo, t_level_hi = allowances[4], allowances[5]
    t_ratio_lo, t_ratio_hi, t_slack = allowances[6], allowances[7], allowances[8]
    n_edges = pos.shape[0]
    width, n_ident = t_direction.shape
    contrast = high - low
    level = (high + low) * np.float32(0.5)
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
    out_line = np.empty(cap, np.int32)
    out_index = np.empty((cap, width), np.intp)
    out_first = np.empty(cap, np.int32)
    out_last = np.empty(cap, np.int32)
    out_l1 = np.empty(cap, np.int32)
    out_ident = np.empty(cap, np.int32)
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
            near, far = near1[ident], far1[ident]
            if t_side[1, ident] > 0:
                lo[1], hi[1] = pos_p + near, min(pos_p + far, length - 1)
            else:
                lo[1], hi[1] = max(pos_p - far, 0), pos_p - near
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
                    low = _round9(l1 * t_ratio_lo[k, ident] - t_slack[k, ident])
                    high = _round9(l1 * t_ratio_hi[k, ident] + t_slack[k, ident])
                    near = max(np.int64(np.floor(low)) + 1, 1)
                    far = np.int64(np.ceil(high)) - 1
                    if t_side[k, ident] > 0:
                        lo[k], hi[k] = pos_p + near, min(pos_p + far, length - 1)
                    else:
                        lo[k], hi[k] = max(pos_p - far, 0), pos_p - near
                    cursor[k] = _first_at(pos, line_start[p], line_stop[p], lo[k])
                    continue
                first, last = pos[p], pos[p]
                for j in range(1, k + 1):
                    first = min(first, pos[chosen[j]])
                    last = max(last, pos[chosen[j]])
                if exclusive[ident]:
                    inside = 0
                    for e in range(line_start[p], line_stop[p]):
                        if first <= pos[e] <= last:
                            inside += 1
                    if inside != count[ident]:
                        continue
                if n >= cap:
                    n += 1
                    continue
                out_line[n] = line[p]
                out_index[n] = chosen
                out_first[n] = first
                out_last[n] = last
                out_l1[n] = l1
                out_ident[n] = ident
                n += 1
    kept = min(n, cap)
    return (
        out_line[:kept].copy(),
        out_index[:kept].copy(),
        out_first[:kept].copy(),
        out_last[:kept].copy(),
        out_l1[:kept].copy(),
        out_ident[:kept].copy(),
    ), n


@_jit
def _cluster_labels(ident, line, first, last, l1, step, tolerance, tolerance_ratio, max_gap):
    """The recognizer's cluster label of every find (its cluster's smallest index); finds
    sorted by (ident, line)."""
    n = line.shape[0]
    parent = np.arange(n)
    for a in range(n):
        reach = (max_gap + 1) * np.int64(step[ident[a]])
        b = a + 1
        while b < n and ident[b] == ident[a] and line[b] == line[a]:
            b += 1
        while b < n and ident[b] == ident[a] and line[b] <= line[a] + reach:
            tol = tolerance + tolerance_ratio * np.float64(max(l1[a], l1[b]))
            if (
                abs(np.float64(first[a]) - np.float64(first[b])) <= tol
                and abs(np.float64(last[a]) - np.float64(last[b])) <= tol
            ):
                ra, rb = _root(parent, a), _root(parent, b)
                if ra < rb:
                    parent[rb] = ra
                elif rb < ra:
                    parent[ra] = rb
            b += 1
    for a in range(n):
        parent[a] = _root(parent, a)
    return parent


@_jit
def clusters(ident, line, first, last, l1, step, params, min_lines):
    """The recognizer's candidates: :func:`_cluster_labels`, then :func:`_group_clusters`, as
    (line, first, last, bounds, n_lines, ident) with the members' lines and outer positions
    gathered. ``params`` is (tolerance, tolerance ratio, max gap)."""
    labels = _cluster_labels(
        ident, line, first, last, l1, step, params[0], params[1], np.int64(params[2])
    )
    members, bounds, n_lines, which = _group_clusters(labels, line, ident, min_lines)
    return line[members], first[members], last[members], bounds, n_lines, which


@_jit
def identifier_spans(
    line,
    pos,
    direction,
    high,
    low,
    bounds,
    length,
    groups,
    queries,
    query_bounds,
    counts,
    allowances,
    params,
):
    """The vertical find of each query (j, x0, y0, x1, y1), queries sorted by identifier: for
    each group g (one identifier j = ``groups[g, 0]``, its edges ``bounds[g]`` up to
    ``bounds[g + 1]`` of the edge arrays, from :func:`area_edges` or :func:`gather_areas` over
    the group's rectangle), j matched on them and its finds clustered; for each of the group's
    queries (``query_bounds[g]`` up to ``query_bounds[g + 1]``) the cluster with the most
    distinct lines inside its area, as :func:`_best_in_areas` gives it. ``params`` is
    (tolerance, tolerance ratio, max gap)."""
    out = np.zeros((queries.shape[0], 5), np.int64)
    for g in range(groups.shape[0]):
        j = groups[g, 0]
        a, b = bounds[g], bounds[g + 1]
        q0, q1 = query_bounds[g], query_bounds[g + 1]
        if a == b or q0 == q1:
            continue
        one_counts = counts[:, j : j + 1]
        one_allowances = allowances[:, :, j : j + 1]
        cap = 4 * (b - a) + 256
        arguments = (line[a:b], pos[a:b], direction[a:b], high[a:b], low[a:b], length)
        found, total = match(*arguments, one_counts, one_allowances, cap)
        if total > cap:
            found, total = match(*arguments, one_counts, one_allowances, total)
        m_line, _, m_first, m_last, m_l1, m_ident = found
        labels = _cluster_labels(
            m_ident,
            m_line,
            m_first,
            m_last,
            m_l1,
            one_counts[1],
            params[0],
            params[1],
            np.int64(params[2]),
        )
        own = queries[q0:q1].copy()
        own[:, 0] = 0
        out[q0:q1] = _best_in_areas(m_ident, m_line, m_first, m_last, labels, own)
    return out


@_jit
def _root(parent, a):
    while parent[a] != a:
        parent[a] = parent[parent[a]]
        a = parent[a]
    return a


@_jit
def _group_clusters(labels, line, ident, min_lines):
    """The clusters with at least their identifier's ``min_lines`` distinct lines, in label
    order: (members, bounds, n_lines, ident), the members of cluster c being
    ``members[bounds[c]:bounds[c + 1]]`` in increasing order. Finds sorted by (ident, line)."""
    n = labels.shape[0]
    distinct = np.zeros(n, np.int64)
    size = np.zeros(n, np.int64)
    last_line = np.full(n, -1, np.int64)
    for a in range(n):
        label = labels[a]
        size[label] += 1
        if last_line[label] != line[a]:
            last_line[label] = line[a]
            distinct[label] += 1
    offset = np.zeros(n + 1, np.int64)
    kept = 0
    for label in range(n):
        if size[label] > 0 and distinct[label] >= min_lines[ident[label]]:
            offset[label] = kept
            kept += size[label]
        else:
            offset[label] = -1
    members = np.empty(kept, np.int64)
    fill = offset.copy()
    for a in range(n):
        at = fill[labels[a]]
        if at >= 0:
            members[at] = a
            fill[labels[a]] = at + 1
    n_clusters = 0
    for label in range(n):
        if offset[label] >= 0:
            n_clusters += 1
    bounds = np.empty(n_clusters + 1, np.int64)
    n_lines = np.empty(n_clusters, np.int64)
    which = np.empty(n_clusters, np.int64)
    c = 0
    for label in range(n):
        if offset[label] >= 0:
            bounds[c] = offset[label]
            n_lines[c] = distinct[label]
            which[c] = ident[label]
            c += 1
    bounds[n_clusters] = kept
    return members, bounds, n_lines, which


@_jit
def _best_in_areas(ident, line, first, last, labels, queries):
    """For each query (j, x0, y0, x1, y1): identifier j's cluster with the most distinct lines
    among its finds inside x0 <= line < x1, y0 <= first, last < y1 (the smallest label on a
    tie), as (n_lines, first line, last line, first position, last position); n_lines 0 when
    there is none, as the recognizer's ``_best_in_areas`` gives them."""
    n = line.shape[0]
    out = np.zeros((queries.shape[0], 5), np.int64)
    distinct = np.zeros(n, np.int64)
    last_line = np.empty(n, np.int64)
    for q in range(queries.shape[0]):
        j, x0, y0, x1, y1 = (
            queries[q, 0],
            queries[q, 1],
            queries[q, 2],
            queries[q, 3],
            queries[q, 4],
        )
        distinct[:] = 0
        last_line[:] = -1
        for a in range(n):
            if ident[a] == j and x0 <= line[a] < x1 and first[a] >= y0 and last[a] < y1:
                label = labels[a]
                if last_line[label] != line[a]:
                    last_line[label] = line[a]
                    distinct[label] += 1
        top = 0
        for label in range(n):
            if distinct[label] > distinct[top]:
                top = label
        if n == 0 or distinct[top] == 0:
            continue
        line0 = line1 = first0 = last1 = np.int64(-1)  # lines and positions are >= 0
        for a in range(n):
            if (
                labels[a] == top
                and ident[a] == j
                and x0 <= line[a] < x1
                and first[a] >= y0
                and last[a] < y1
            ):
                if line0 < 0:
                    line0, line1, first0, last1 = line[a], line[a], first[a], last[a]
                line0 = min(line0, line[a])
                line1 = max(line1, line[a])
                first0 = min(first0, first[a])
                last1 = max(last1, last[a])
        out[q, 0] = distinct[top]
        out[q, 1] = line0
        out[q, 2] = line1
        out[q, 3] = first0
        out[q, 4] = last1
    return out


@_jit
def vertical_queries(refined, candidate, which, margins, height, width):
    """The recognizer's ``_vertical_queries`` (``which`` sorted): the queries, the groups (one
    per identifier, the rectangle around its areas), the groups' bounds in the queries, the
    union of the areas and the groups' pixels in all."""
    n = candidate.shape[0]
    queries = np.empty((n, 5), np.int64)
    for q in range(n):
        box, margin = refined[candidate[q]], margins[which[q]]
        grow_x = margin * (box[2] - box[0])
        grow_y = margin * (box[3] - box[1])
        queries[q, 0] = which[q]
        queries[q, 1] = max(0, np.floor(box[0] - grow_x))
        queries[q, 2] = max(0, np.floor(box[1] - grow_y))
        queries[q, 3] = min(width, np.ceil(box[2] + grow_x) + 1)
        queries[q, 4] = min(height, np.ceil(box[3] + grow_y) + 1)
    n_groups = 0
    for q in range(n):
        if q == 0 or which[q] != which[q - 1]:
            n_groups += 1
    groups = np.empty((n_groups, 5), np.int64)
    bounds = np.empty(n_groups + 1, np.int64)
    union = np.array([width, height, 0, 0], np.int64)
    g = -1
    for q in range(n):
        if q == 0 or which[q] != which[q - 1]:
            g += 1
            bounds[g] = q
            groups[g] = queries[q]
        for c in range(2):
            groups[g, 1 + c] = min(groups[g, 1 + c], queries[q, 1 + c])
            groups[g, 3 + c] = max(groups[g, 3 + c], queries[q, 3 + c])
            union[c] = min(union[c], queries[q, 1 + c])
            union[2 + c] = max(union[2 + c], queries[q, 3 + c])
    bounds[n_groups] = n
    pixels = 0
    for g in range(n_groups):
        pixels += (groups[g, 3] - groups[g, 1]) * (groups[g, 4] - groups[g, 2])
    return queries, groups, bounds, union, pixels


@_jit
def refine(log, line, first, last, bounds):
    """Sub-pixel boxes and centres of clusters along rows, as the recognizer's ``_refine``:
    (x0, y0, x1, y1, u, v) per cluster, the finds of cluster c being ``bounds[c]`` up to
    ``bounds[c + 1]``."""
    n_clusters = bounds.shape[0] - 1
    out = np.empty((n_clusters, 6), np.float64)
    for c in range(n_clusters):
        x0, x1 = np.inf, -np.inf
        y0 = y1 = line[bounds[c]]
        u, v = 0.0, 0.0
        for a in range(bounds[c], bounds[c + 1]):
            row = line[a]
            left = _subpixel(log, row, first[a])
            right = _subpixel(log, row, last[a])
            x0 = min(x0, left)
            x1 = max(x1, right)
            y0 = min(y0, row)
            y1 = max(y1, row)
            u += (left + right) * 0.5
            v += np.float64(row)
        count = bounds[c + 1] - bounds[c]
        out[c, 0] = x0
        out[c, 1] = y0 - 0.5
        out[c, 2] = x1
        out[c, 3] = y1 + 0.5
        out[c, 4] = u / count
        out[c, 5] = v / count
    return out


@_jit
def _subpixel(log, row, pos):
    if pos < 2 or pos > log.shape[1] - 3:
        return np.float64(pos)
    s0 = np.float64(log[row, pos - 2])
    s1 = np.float64(log[row, pos - 1])
    s2 = np.float64(log[row, pos])
    s3 = np.float64(log[row, pos + 1])
    s4 = np.float64(log[row, pos + 2])
    g_minus = abs(s2 - s0)
    g_zero = abs(s3 - s1)
    g_plus = abs(s4 - s2)
    curvature = g_minus - 2 * g_zero + g_plus
    offset = 0.5 * (g_minus - g_plus) / curvature if curvature < 0 else 0.0
    return pos + min(max(offset, -1.0), 1.0)
