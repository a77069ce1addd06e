"""Primary-edge feature matching of one identifier against the edges of a frame (thesis §5.1).

Every edge that fits the primary specification is a candidate; every edge on its line that fits
the second specification at the given side and distance extends it; each later edge must lie at
l1·Rmin − Px < l_k < l1·Rmax + Px from the primary edge (eq. 5-8). Every combination is kept,
not only the first found. All lines are matched at once: edges are keyed by (line, pos), the
search windows are found with ``searchsorted`` and expanded into candidate pairs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .edges import Edges
from .targets import EdgeSpec, Identifier


@dataclass(frozen=True, eq=False)
class Matches:
    """Per-line finds of one identifier.

    Attributes
    ----------
    line : ndarray of int32, shape (M,)
        Scanned line of each find.
    index : ndarray of intp, shape (M, K)
        Indices into the :class:`~vislandmark.edges.Edges` of the K matched edges, in the
        identifier's order (primary first).
    first, last : ndarray of int32, shape (M,)
        Positions of the outermost matched edges.
    l1 : ndarray of int32, shape (M,)
        Distance from the primary to the second edge, pixels.
    """

    line: np.ndarray
    index: np.ndarray
    first: np.ndarray
    last: np.ndarray
    l1: np.ndarray

    def __len__(self) -> int:
        return int(self.line.shape[0])

    def subset(self, mask: np.ndarray) -> Matches:
        """The finds selected by a boolean mask or index array, order kept."""
        return Matches(self.line[mask], self.index[mask], self.first[mask], self.last[mask],
                       self.l1[mask])

    @property
    def center(self) -> np.ndarray:
        """Midpoint of the outermost matched edges, pixels along the line."""
        return (self.first + self.last) * 0.5


def match_identifier(edges: Edges, identifier: Identifier) -> Matches:
    """Find the identifier's edge sequence on every scanned line.

    Parameters
    ----------
    edges : Edges
        Edges of the frame along the identifier's axis.
    identifier : Identifier
        The edge sequence; lines that are not a multiple of ``identifier.step`` are skipped.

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
    specs = identifier.edges
    length = edges.line_length
    stride = np.int64(length + 1)
    key = edges.key
    contrast = edges.contrast
    level = edges.level

    primary = np.flatnonzero(_fits(edges, contrast, specs[0]))
    if identifier.step > 1:
        primary = primary[edges.line[primary] % identifier.step == 0]
    chosen = primary[:, None]
    l1 = np.zeros(primary.shape[0], np.int64)

    for k, spec in enumerate(specs[1:], start=1):
        p = chosen[:, 0]
        pos_p = edges.pos[p].astype(np.int64)
        if k == 1:
            near = np.full(p.shape, max(1, math.ceil(spec.distance[0])), np.int64)
            far = np.full(p.shape, math.floor(spec.distance[1]), np.int64)
        else:
            near = np.floor(l1 * spec.ratio[0] - spec.slack).astype(np.int64) + 1
            far = np.ceil(l1 * spec.ratio[1] + spec.slack).astype(np.int64) - 1
            near = np.maximum(near, 1)
        if spec.side > 0:
            lo, hi = pos_p + near, np.minimum(pos_p + far, length - 1)
        else:
            lo, hi = np.maximum(pos_p - far, 0), pos_p - near
        base = key[p] - pos_p
        start = np.searchsorted(key, base + lo, side="left")
        stop = np.searchsorted(key, base + hi, side="right")
        owner, cand = _expand(start, np.maximum(stop, start))
        ok = _fits(edges, contrast, spec, cand)
        if spec.level is not None:
            rel = level[cand] - level[p[owner]]
            ok &= (rel >= spec.level[0]) & (rel <= spec.level[1])
        ok &= np.all(chosen[owner] != cand[:, None], axis=1)
        owner, cand = owner[ok], cand[ok]
        chosen = np.concatenate([chosen[owner], cand[:, None]], axis=1)
        if k == 1:
            l1 = np.abs(edges.pos[cand].astype(np.int64) - pos_p[owner])
        else:
            l1 = l1[owner]

    positions = edges.pos[chosen]
    first = positions.min(axis=1) if chosen.size else np.empty(0, np.int32)
    last = positions.max(axis=1) if chosen.size else np.empty(0, np.int32)
    lines = edges.line[chosen[:, 0]] if chosen.size else np.empty(0, np.int32)
    if identifier.exclusive and chosen.shape[0]:
        row_base = lines.astype(np.int64) * stride
        inside = np.searchsorted(key, row_base + last, side="right") - np.searchsorted(
            key, row_base + first, side="left"
        )
        keep = inside == len(specs)
        chosen, first, last, lines, l1 = (
            chosen[keep],
            first[keep],
            last[keep],
            lines[keep],
            l1[keep],
        )
    order = np.argsort(lines, kind="stable")
    return Matches(
        line=lines[order].astype(np.int32),
        index=chosen[order],
        first=first[order].astype(np.int32),
        last=last[order].astype(np.int32),
        l1=l1[order].astype(np.int32),
    )


def _fits(edges: Edges, contrast: np.ndarray, spec: EdgeSpec, at=slice(None)) -> np.ndarray:
    """Edges (at ``at``) with the spec's direction and contrast range."""
    c = contrast[at]
    return (
        (edges.direction[at] == spec.direction) & (c >= spec.contrast[0]) & (c <= spec.contrast[1])
    )


def _expand(start: np.ndarray, stop: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every (owner, index) with start[owner] <= index < stop[owner], owners in order."""
    counts = stop - start
    owner = np.repeat(np.arange(counts.shape[0]), counts)
    offsets = np.arange(owner.shape[0]) - np.repeat(np.cumsum(counts) - counts, counts)
    return owner, start[owner] + offsets
