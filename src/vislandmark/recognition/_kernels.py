"""Compiled kernels of recognition (Numba, the ``fast`` extra): clusters of finds, their
sub-pixel boxes, the local areas of the vertical verification and the best vertical find in each.

Each gives what its NumPy twin in :mod:`~vislandmark.recognition.clustering` or
:mod:`~vislandmark.recognition.vertical` gives, in the same order, to the bit.

Imported only through :func:`vislandmark._engine.kernels`.
"""

from __future__ import annotations

import numpy as np

from .._engine import jit


@jit
def cluster_labels(ident, line, first, last, l1, step, params):
    """The cluster label of every find (its cluster's smallest index), as
    :func:`~vislandmark.recognition.clustering.cluster_labels`; finds sorted by (ident, line).
    ``params`` is (tolerance, tolerance ratio, max gap)."""
    tolerance, tolerance_ratio, max_gap = params[0], params[1], np.int64(params[2])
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


@jit
def clusters(ident, line, first, last, l1, step, params, min_lines):
    """The candidates of :func:`~vislandmark.recognition.clustering.clusters`:
    :func:`cluster_labels`, then :func:`_group_clusters`, as (line, first, last, bounds,
    n_lines, ident) with the members' lines and outer positions gathered. ``params`` is
    (tolerance, tolerance ratio, max gap)."""
    labels = cluster_labels(ident, line, first, last, l1, step, params)
    members, bounds, n_lines, which = _group_clusters(labels, line, ident, min_lines)
    return line[members], first[members], last[members], bounds, n_lines, which


@jit
def _root(parent, a):
    while parent[a] != a:
        parent[a] = parent[parent[a]]
        a = parent[a]
    return a


@jit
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


@jit
def refine(log, line, first, last, bounds):
    """Sub-pixel boxes, centres and slopes of clusters along rows, as
    :func:`~vislandmark.recognition.clustering.refine`: (x0, y0, x1, y1, u, v, slope) per
    cluster, the finds of cluster c being ``bounds[c]`` up to ``bounds[c + 1]``."""
    n_clusters = bounds.shape[0] - 1
    out = np.empty((n_clusters, 7), np.float64)
    for c in range(n_clusters):
        x0, x1 = np.inf, -np.inf
        top = line[bounds[c]]
        y0 = y1 = top
        sum_m, v, sum_y, sum_yy, sum_ym = 0.0, 0.0, 0.0, 0.0, 0.0
        for a in range(bounds[c], bounds[c + 1]):
            row = line[a]
            left = _subpixel(log, row, first[a])
            right = _subpixel(log, row, last[a])
            x0 = min(x0, left)
            x1 = max(x1, right)
            y0 = min(y0, row)
            y1 = max(y1, row)
            middle = (left + right) * 0.5
            down = np.float64(row - top)
            sum_m += middle
            v += np.float64(row)
            sum_y += down
            sum_yy += down * down
            sum_ym += down * middle
        count = np.float64(bounds[c + 1] - bounds[c])
        spread = count * sum_yy - sum_y * sum_y
        out[c, 0] = x0
        out[c, 1] = y0 - 0.5
        out[c, 2] = x1
        out[c, 3] = y1 + 0.5
        out[c, 4] = sum_m / count
        out[c, 5] = v / count
        out[c, 6] = (count * sum_ym - sum_y * sum_m) / spread if spread > 0 else 0.0
    return out


@jit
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


@jit
def column_ends(log, spans):
    """The first and last positions of each vertical find of ``spans`` (rows of
    :func:`best_in_areas`) refined to sub-pixel down their columns, as
    :func:`~vislandmark.recognition.clustering.subpixel` along columns: (Q, 2) float64."""
    out = np.empty((spans.shape[0], 2), np.float64)
    height = log.shape[0]
    for q in range(spans.shape[0]):
        for k in range(2):
            col, pos = spans[q, 5 + k], spans[q, 3 + k]
            if pos < 2 or pos > height - 3:
                out[q, k] = np.float64(pos)
                continue
            s0 = np.float64(log[pos - 2, col])
            s1 = np.float64(log[pos - 1, col])
            s2 = np.float64(log[pos, col])
            s3 = np.float64(log[pos + 1, col])
            s4 = np.float64(log[pos + 2, col])
            g_minus = abs(s2 - s0)
            g_zero = abs(s3 - s1)
            g_plus = abs(s4 - s2)
            curvature = g_minus - 2 * g_zero + g_plus
            offset = 0.5 * (g_minus - g_plus) / curvature if curvature < 0 else 0.0
            out[q, k] = pos + min(max(offset, -1.0), 1.0)
    return out


@jit
def local_areas(refined, candidate, which, margins, height, width):
    """The local areas of :func:`~vislandmark.recognition.vertical.local_areas` (``which``
    sorted): the queries (j, x0, y0, x1, y1), each group's identifier and the rectangle
    (x0, y0, x1, y1) around its areas, and the groups' bounds in the queries."""
    n = candidate.shape[0]
    queries = np.empty((n, 5), np.int64)
    for q in range(n):
        box, margin = refined[candidate[q]], margins[which[q]]
        grow = margin * (box[2] - box[0])
        queries[q, 0] = which[q]
        queries[q, 1] = max(0, np.floor(box[0] - grow))
        queries[q, 2] = max(0, np.floor(box[1] - grow))
        queries[q, 3] = min(width, np.ceil(box[2] + grow) + 1)
        queries[q, 4] = min(height, np.ceil(box[3] + grow) + 1)
    n_groups = 0
    for q in range(n):
        if q == 0 or which[q] != which[q - 1]:
            n_groups += 1
    identifier = np.empty(n_groups, np.int64)
    rectangles = np.empty((n_groups, 4), np.int64)
    bounds = np.empty(n_groups + 1, np.int64)
    g = -1
    for q in range(n):
        if q == 0 or which[q] != which[q - 1]:
            g += 1
            bounds[g] = q
            identifier[g] = which[q]
            rectangles[g] = queries[q, 1:]
        for c in range(2):
            rectangles[g, c] = min(rectangles[g, c], queries[q, 1 + c])
            rectangles[g, 2 + c] = max(rectangles[g, 2 + c], queries[q, 3 + c])
    bounds[n_groups] = n
    return queries, identifier, rectangles, bounds


@jit
def best_in_areas(ident, line, first, last, labels, queries, query_bounds, find_bounds):
    """For each query (j, x0, y0, x1, y1): identifier j's cluster with the most distinct lines
    among its finds inside x0 <= line < x1, y0 <= first, last < y1 (the smallest label on a
    tie), as (n_lines, first line, last line, first position, last position, the line of the
    first position, the line of the last position; the first find's on a tie); n_lines 0 when
    there is none, as :func:`~vislandmark.recognition.vertical.best_in_areas`. The queries of
    group g are ``query_bounds[g]`` up to ``query_bounds[g + 1]``, and look only at the finds
    ``find_bounds[g]`` up to ``find_bounds[g + 1]``, whose labels lie there too."""
    n = line.shape[0]
    out = np.zeros((queries.shape[0], 7), np.int64)
    distinct = np.zeros(n, np.int64)
    last_line = np.empty(n, np.int64)
    for g in range(query_bounds.shape[0] - 1):
        fa, fb = find_bounds[g], find_bounds[g + 1]
        for q in range(query_bounds[g], query_bounds[g + 1]):
            j, x0, y0, x1, y1 = (
                queries[q, 0],
                queries[q, 1],
                queries[q, 2],
                queries[q, 3],
                queries[q, 4],
            )
            distinct[fa:fb] = 0
            last_line[fa:fb] = -1
            for a in range(fa, fb):
                if ident[a] == j and x0 <= line[a] < x1 and first[a] >= y0 and last[a] < y1:
                    label = labels[a]
                    if last_line[label] != line[a]:
                        last_line[label] = line[a]
                        distinct[label] += 1
            top = fa
            for label in range(fa, fb):
                if distinct[label] > distinct[top]:
                    top = label
            if fa == fb or distinct[top] == 0:
                continue
            line0 = line1 = first0 = last1 = at0 = at1 = np.int64(-1)  # all >= 0
            for a in range(fa, fb):
                if (
                    labels[a] == top
                    and ident[a] == j
                    and x0 <= line[a] < x1
                    and first[a] >= y0
                    and last[a] < y1
                ):
                    if line0 < 0:
                        line0, line1, first0, last1 = line[a], line[a], first[a], last[a]
                        at0 = at1 = line[a]
                    line0 = min(line0, line[a])
                    line1 = max(line1, line[a])
                    if first[a] < first0:
                        first0, at0 = first[a], line[a]
                    if last[a] > last1:
                        last1, at1 = last[a], line[a]
            out[q, 0] = distinct[top]
            out[q, 1] = line0
            out[q, 2] = line1
            out[q, 3] = first0
            out[q, 4] = last1
            out[q, 5] = at0
            out[q, 6] = at1
    return out
