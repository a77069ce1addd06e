"""The marks of a map as arrays, with a grid over the floor to find those near a point.

A frame sees the marks within a few metres of the vehicle; :class:`MarkIndex` finds them
without looking at the others, so that associating a frame with a map of a thousand marks
costs what it costs with fourteen.
"""

from __future__ import annotations

import math

import numpy as np

from .._validate import check_number, check_type
from .marks import MarkMap

CELL = 2.0
"""Side of the index's grid cells, metres."""

MARK_HEIGHT_STD = 0.01
"""Standard deviation of a mapped mark's height, metres, when the map does not give one."""


class MarkIndex:
    """A map's marks as arrays, and the grid that finds the marks near a point.

    Parameters
    ----------
    mark_map : MarkMap
    cell : float
        Grid cell side, metres.

    Attributes
    ----------
    marks : tuple of Mark
        In map order; every array below is indexed like it.
    xy : ndarray, shape (M, 2)
        Positions, metres.
    z : ndarray, shape (M,)
        Heights, metres; NaN when unknown.
    facing : ndarray, shape (M, 2)
        Unit vectors of the directions the faces point; (0, 0) when unknown.
    cov : ndarray, shape (M, 2, 2)
        Position covariances, metres^2 (zero when the map gives none).
    z_std : ndarray, shape (M,)
        Standard deviation of each height, metres (:data:`MARK_HEIGHT_STD` by default).
    size_height : ndarray, shape (M,)
        The height of each mark's own ``size``, metres; NaN where it has none (its target's).
    target : ndarray of int, shape (M,)
        Index of each mark's target in :attr:`targets`.
    targets : tuple of str
        The map's target names, in order of first appearance.
    """

    def __init__(self, mark_map: MarkMap, *, cell: float = CELL) -> None:
        check_type(mark_map, "mark_map", MarkMap)
        self.cell = check_number(cell, "cell", low=1e-3)
        self.marks = tuple(mark_map.marks)
        self.ids = tuple(m.id for m in self.marks)
        self.by_id = {m.id: i for i, m in enumerate(self.marks)}
        names: dict[str, int] = {}
        for m in self.marks:
            names.setdefault(m.target, len(names))
        self.targets = tuple(names)
        self.target = np.array([names[m.target] for m in self.marks], dtype=np.int64)
        self.xy = mark_map.xy
        self.z = np.array(
            [math.nan if m.height is None else m.height for m in self.marks], dtype=float
        )
        self.facing = np.array(
            [
                (0.0, 0.0) if m.facing is None else (math.cos(m.facing), math.sin(m.facing))
                for m in self.marks
            ],
            dtype=float,
        ).reshape(-1, 2)
        self.cov = np.zeros((len(self.marks), 2, 2))
        for i, m in enumerate(self.marks):
            cov = getattr(m, "covariance", None)
            if cov is not None:
                self.cov[i] = cov
        self.has_cov = bool(np.any(self.cov))
        self.z_std = np.full(len(self.marks), MARK_HEIGHT_STD)
        self.size_height = np.array(
            [math.nan if m.size is None else m.size[1] for m in self.marks], dtype=float
        )
        self._masks: dict[frozenset, np.ndarray] = {}
        self._cells: dict[tuple[int, int], np.ndarray] = {}
        self._pairs: dict[float, np.ndarray] = {}
        if len(self.marks):
            keys = np.floor(self.xy / self.cell).astype(np.int64)
            order = np.lexsort((keys[:, 1], keys[:, 0]))
            ordered = keys[order]
            starts = np.flatnonzero(np.r_[True, np.any(np.diff(ordered, axis=0) != 0, axis=1)])
            for s, e in zip(starts, np.r_[starts[1:], len(order)]):
                self._cells[(int(ordered[s, 0]), int(ordered[s, 1]))] = np.sort(order[s:e])

    def __len__(self) -> int:
        return len(self.marks)

    def target_code(self, name: str) -> int:
        """The index of a target in :attr:`targets`, or -1 when no mark of it is mapped."""
        try:
            return self.targets.index(name)
        except ValueError:
            return -1

    def codes_of(self, names) -> np.ndarray:
        """:meth:`target_code` of each name, as an array."""
        return np.array([self.target_code(t) for t in names], dtype=np.int64)

    def mask_of(self, names) -> np.ndarray:
        """A boolean array over :attr:`targets`: True for the targets among ``names``."""
        key = frozenset(names)
        mask = self._masks.get(key)
        if mask is None:
            mask = np.array([t in key for t in self.targets], dtype=bool)
            self._masks[key] = mask
        return mask

    def near(self, x: float, y: float, radius: float) -> np.ndarray:
        """Indexes of the marks within ``radius`` metres of (x, y), in map order."""
        lo = np.floor((np.array([x, y]) - radius) / self.cell).astype(int)
        hi = np.floor((np.array([x, y]) + radius) / self.cell).astype(int)
        if (hi[0] - lo[0] + 1) * (hi[1] - lo[1] + 1) > 4 * max(len(self._cells), 1):
            found = np.arange(len(self.marks))
        else:
            chunks = [
                self._cells[(i, j)]
                for i in range(lo[0], hi[0] + 1)
                for j in range(lo[1], hi[1] + 1)
                if (i, j) in self._cells
            ]
            if not chunks:
                return np.zeros(0, dtype=np.int64)
            found = np.concatenate(chunks)
        d = self.xy[found] - (x, y)
        return np.sort(found[d[:, 0] ** 2 + d[:, 1] ** 2 <= radius * radius])

    def pairs_within(self, radius: float) -> np.ndarray:
        """Every ordered pair (a, b), a != b, of marks within ``radius`` metres, shape (P, 2).

        Computed once per radius and kept.
        """
        key = round(float(radius), 6)
        if key not in self._pairs:
            out = []
            for a in range(len(self.marks)):
                near = self.near(self.xy[a, 0], self.xy[a, 1], radius)
                near = near[near != a]
                out.append(np.column_stack([np.full(len(near), a), near]))
            self._pairs[key] = (
                np.concatenate(out).astype(np.int64) if out else np.zeros((0, 2), np.int64)
            )
        return self._pairs[key]

    def facing_from(self, indexes: np.ndarray, x, y) -> np.ndarray:
        """Whether each mark faces the floor point(s) (x, y): True without a facing."""
        d = np.stack([np.asarray(x) - self.xy[indexes, 0], np.asarray(y) - self.xy[indexes, 1]])
        dot = self.facing[indexes, 0] * d[0] + self.facing[indexes, 1] * d[1]
        unknown = (self.facing[indexes, 0] == 0) & (self.facing[indexes, 1] == 0)
        return unknown | (dot > 0)
