"""Global localisation that scales: many coarse pose candidates over the whole map, carried by
the odometry until they collapse (the role AMCL's particles play).

Where a frame allows more poses than the tracker's hypotheses can carry (marks that repeat, or
identical marks at irregular places: four bearings among fifteen such marks fit hundreds of
poses), the frame's proposals are not dropped but kept as candidates, each a pose and the
log-likelihood ratio its frames have earned against every detection being false
(:func:`~vislandmark.tracking.proposals.screen`). Between frames every candidate moves by the
odometry's increment; each frame that brings new information (the vehicle has moved) adds its
score, so that a candidate that predicts marks where none are seen, or misses those that are,
falls behind. A frame's new proposals re-anchor the candidates they fall near (the proposal
takes the best score among them, and replaces them: a fresh solution of the frame's bearings
instead of a pose that has drifted with the odometry) and are born beside the others with no
earlier evidence.

Candidates within :data:`CLUSTER` of each other are one pose: a cluster's probability is that
of its best candidate (not their sum, so that a pose proposed by many triples does not count
many times). When the clusters that matter are few enough for the tracker to follow, each is
verified against the frame and born as a hypothesis; until then the tracker is ambiguous and
lists the best clusters with their count.
"""

from __future__ import annotations

import math

import numpy as np

from ..pose.geometry import wrap_angle
from .motion import step

MAX_CANDIDATES = 20000
"""Most candidates carried; beyond, the least likely are dropped and the search says it is
incomplete."""

PRUNE = math.log(1e6)
"""Candidates whose score falls this far below the best are dropped."""

CLUSTER = (0.3, math.radians(8.0))
"""Candidates within this distance (metres) and heading (radians) are one pose."""

ANCHOR = (0.25, math.radians(6.0))
"""A new proposal within this distance (metres) and heading (radians) of a moved candidate,
plus what the odometry may have erred since (:data:`ANCHOR_GROWTH`), re-anchors it."""

ANCHOR_GROWTH = (0.1, math.radians(5.0))
"""How much the anchoring gate widens per metre driven since a candidate was last anchored:
metres and radians."""

MERGED = 256
"""The best cells of candidates whose poses are merged into clusters one by one."""

GRID = (0.05, math.radians(1.0))
"""Candidates in one cell of this size (metres, radians) are one; the best is kept."""


class PoseSearch:
    """Coarse pose candidates carried through frames.

    Attributes
    ----------
    poses : ndarray, shape (N, 3)
        x, y (metres), heading (radians).
    scores : ndarray, shape (N,)
        Log-likelihood ratios earned (against every detection false).
    travel : ndarray, shape (N,)
        Metres driven since each was last anchored to a proposal.
    truncated : bool
        Candidates within :data:`PRUNE` of the best were dropped by :data:`MAX_CANDIDATES`.
    """

    def __init__(self, limit: int = MAX_CANDIDATES) -> None:
        self.limit = limit
        self.clear()

    def clear(self) -> None:
        """Drop every candidate."""
        self.poses = np.zeros((0, 3))
        self.scores = np.zeros(0)
        self.travel = np.zeros(0)
        self.truncated = False
        self._clusters = None

    def __len__(self) -> int:
        return len(self.scores)

    def move(self, d: float, dturn: float) -> None:
        """Move every candidate by one odometry increment (metres, radians)."""
        if len(self):
            self.poses = step(self.poses, d, dturn)
            self.travel = self.travel + abs(d)
            self._clusters = None

    def update(self, proposals: np.ndarray, scored) -> None:
        """Take a frame: re-anchor the candidates to its ``proposals`` (P, 3), add the new
        ones, and add every candidate's score of the frame.

        ``scored`` is called with an (M, 3) array of poses and returns their scores of this
        frame (:func:`~vislandmark.tracking.proposals.screen`'s first output).
        """
        proposals = _unique(np.asarray(proposals, dtype=float).reshape(-1, 3))
        inherited = np.zeros(len(proposals))
        keep = np.ones(len(self), dtype=bool)
        if len(self) and len(proposals):
            near = self._anchored(proposals)
            has = near.any(axis=1)
            best = np.where(near, self.scores[None, :], -np.inf).max(axis=1)
            inherited = np.where(has, np.maximum(best, 0.0), 0.0)
            keep = ~near.any(axis=0)
        poses = np.concatenate([self.poses[keep], proposals])
        scores = np.concatenate([self.scores[keep], inherited])
        travel = np.concatenate([self.travel[keep], np.zeros(len(proposals))])
        if len(poses):
            scores = scores + scored(poses)
        self._carry(poses, scores, travel)

    def _anchored(self, proposals: np.ndarray) -> np.ndarray:
        """(P, N): which candidates each proposal re-anchors."""
        dxy = proposals[:, None, :2] - self.poses[None, :, :2]
        dist = np.hypot(dxy[..., 0], dxy[..., 1])
        turn = np.abs(wrap_angle(proposals[:, None, 2] - self.poses[None, :, 2]))
        reach = ANCHOR[0] + ANCHOR_GROWTH[0] * self.travel
        swing = ANCHOR[1] + ANCHOR_GROWTH[1] * self.travel
        return (dist <= reach[None, :]) & (turn <= swing[None, :])

    def _carry(self, poses, scores, travel) -> None:
        """Keep the candidates worth carrying: one a grid cell, within :data:`PRUNE` of the
        best, at most :attr:`limit`."""
        if len(scores) == 0:
            self.clear()
            return
        order = np.argsort(-scores, kind="stable")
        poses, scores, travel = poses[order], scores[order], travel[order]
        first = _first_per_cell(poses)
        poses, scores, travel = poses[first], scores[first], travel[first]
        alive = scores >= scores[0] - PRUNE
        self.truncated = int(alive.sum()) > self.limit
        alive[self.limit :] = False
        self.poses, self.scores, self.travel = poses[alive], scores[alive], travel[alive]
        self._clusters = None

    def clusters(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The candidates gathered into poses: each cluster's best candidate, its probability
        and how many candidates it holds, most probable first.

        The candidates are first gathered by cells of :data:`CLUSTER`'s size, then, among the
        :data:`MERGED` best cells, a cell's best candidate within :data:`CLUSTER` of a better
        one joins it (the cells beyond count one pose each).

        Returns
        -------
        poses : ndarray, shape (C, 3)
        probabilities : ndarray, shape (C,)
            Summing to 1 over the clusters.
        sizes : ndarray of int, shape (C,)
        """
        if self._clusters is None:
            self._clusters = self._gather()
        return self._clusters

    def _gather(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if not len(self):
            return np.zeros((0, 3)), np.zeros(0), np.zeros(0, dtype=np.int64)
        key = _cell_keys(self.poses, CLUSTER)
        _, first, cell = np.unique(key, return_index=True, return_inverse=True)
        order = np.argsort(-self.scores[first], kind="stable")
        cells = first[order]
        counts = np.bincount(cell.reshape(-1), minlength=len(first))[order]
        top = min(len(cells), MERGED)
        poses = self.poses[cells[:top]]
        dxy = poses[:, None, :2] - poses[None, :, :2]
        turn = np.abs(wrap_angle(poses[:, None, 2] - poses[None, :, 2]))
        near = (np.hypot(dxy[..., 0], dxy[..., 1]) <= CLUSTER[0]) & (turn <= CLUSTER[1])
        free = np.ones(top, dtype=bool)
        heads, sizes = [], []
        for j in range(top):
            if not free[j]:
                continue
            member = free & near[j]
            free &= ~member
            heads.append(cells[j])
            sizes.append(int(counts[:top][member].sum()))
        heads += cells[top:].tolist()
        sizes += counts[top:].tolist()
        best = self.scores[heads]
        weights = np.exp(best - best.max())
        return self.poses[heads], weights / weights.sum(), np.array(sizes)


def _unique(poses: np.ndarray) -> np.ndarray:
    """The poses with one a :data:`GRID` cell (the first)."""
    if len(poses) < 2:
        return poses
    return poses[np.sort(_first_per_cell(poses))]


def _first_per_cell(poses: np.ndarray) -> np.ndarray:
    """Indexes of the first pose of each :data:`GRID` cell, in the poses' order."""
    _, first = np.unique(_cell_keys(poses, GRID), return_index=True)
    return np.sort(first)


def _cell_keys(poses: np.ndarray, cell) -> np.ndarray:
    """One integer a pose's cell of ``cell`` = (metres, radians) size: poses share a key
    exactly when they share the cell (in x, y and the wrapped heading)."""
    k = np.column_stack(
        [np.floor(poses[:, :2] / cell[0]), np.floor(wrap_angle(poses[:, 2]) / cell[1])]
    ).astype(np.int64)
    k -= k.min(axis=0)
    span = k.max(axis=0) + 1
    return (k[:, 0] * span[1] + k[:, 1]) * span[2] + k[:, 2]
