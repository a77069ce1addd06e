"""The tracker's pose hypotheses: each a filter with a log-weight, split by the associations a
frame allows, merged where they meet, pruned where unlikely (:class:`HypothesisSet`)."""

from __future__ import annotations

import math

import numpy as np

from ..pose.geometry import wrap_angle
from .filter import PoseFilter

PRUNE = math.log(1e5)
"""Hypotheses whose weight falls this far below the best are dropped."""

SPLIT = math.log(1e3)
"""An association within this of a hypothesis's best splits it."""

MAX_SPLIT = 4
"""Most children one hypothesis splits into in a frame."""

MERGE = 1.0
"""Two hypotheses whose poses differ by a squared Mahalanobis distance under this merge."""


class PoseHypothesis:
    """One pose hypothesis: its filter, log-weight, birth frame, motion-noise factor, the
    pairs of its last association and whether it is confirmed."""

    __slots__ = ("filter", "weight", "born", "factor", "nis", "pairs", "confirmed")

    def __init__(
        self, filt: PoseFilter, weight: float, born: int, confirmed: bool, factor: float
    ) -> None:
        self.filter = filt
        self.weight = weight
        self.born = born
        self.factor = factor
        self.nis = 1.0
        self.pairs: tuple = ()
        self.confirmed = confirmed

    def child(self, weight: float) -> PoseHypothesis:
        """A copy with its own filter and ``weight``."""
        twin = PoseHypothesis(self.filter.copy(), weight, self.born, self.confirmed, self.factor)
        twin.nis = self.nis
        return twin


class HypothesisSet:
    """The hypotheses, most probable first, their weights normalised.

    Parameters
    ----------
    limit : int
        Most hypotheses carried; :meth:`prune` reports an overflow beyond it.
    """

    def __init__(self, limit: int) -> None:
        self.limit = limit
        self.items: list[PoseHypothesis] = []

    def __len__(self) -> int:
        return len(self.items)

    def __iter__(self):
        return iter(self.items)

    def __bool__(self) -> bool:
        return bool(self.items)

    @property
    def best(self) -> PoseHypothesis:
        """The most probable hypothesis."""
        return self.items[0]

    @property
    def means(self) -> np.ndarray:
        """(H, 3): every hypothesis's (x, y, heading)."""
        return np.array([h.filter.mean for h in self.items])

    @property
    def covariances(self) -> np.ndarray:
        """(H, 3, 3): every hypothesis's pose covariance."""
        return np.array([h.filter.pose_covariance for h in self.items])

    def clear(self) -> None:
        """Drop every hypothesis."""
        self.items = []

    @staticmethod
    def split(h: PoseHypothesis, associations) -> list[tuple[PoseHypothesis, object]]:
        """Hypothesis ``h`` and its children, one per association within :data:`SPLIT` of the
        best (at most :data:`MAX_SPLIT`), each paired with its association; their weights
        are not yet scored."""
        best = associations[0].score
        options = [a for a in associations if a.score >= best - SPLIT][:MAX_SPLIT]
        kids = [h] + [h.child(h.weight) for _ in options[1:]]
        return list(zip(kids, options))

    def prune(self, hyps: list[PoseHypothesis]) -> bool:
        """Carry ``hyps``: sorted, the unlikely dropped, those at one pose merged, the weights
        normalised. True when more than :attr:`limit` distinct poses remained (those beyond
        it are dropped)."""
        hyps.sort(key=lambda h: -h.weight)
        top = hyps[0].weight
        hyps = [h for h in hyps if h.weight >= top - PRUNE]
        means = np.array([h.filter.mean for h in hyps])
        covs = np.array([h.filter.pose_covariance for h in hyps])
        kept: list[int] = []
        overflow = False
        for j, h in enumerate(hyps):
            twin = _twin(means, covs, kept, j)
            if twin is not None:
                k = hyps[twin]
                k.weight = float(np.logaddexp(k.weight, h.weight))
                k.confirmed = k.confirmed or h.confirmed
                k.born = min(k.born, h.born)
                continue
            if len(kept) == self.limit:
                overflow = True
                break
            kept.append(j)
        out = [hyps[j] for j in kept]
        total = float(np.logaddexp.reduce([h.weight for h in out]))
        for h in out:
            h.weight -= total
        self.items = out
        return overflow


def _twin(means, covs, kept: list[int], j: int) -> int | None:
    """The first of the ``kept`` hypotheses at the pose of hypothesis ``j``: the squared
    Mahalanobis distance of their means, with their covariances summed, under :data:`MERGE`."""
    if not kept:
        return None
    d = means[kept] - means[j]
    d[:, 2] = wrap_angle(d[:, 2])
    s = covs[kept] + covs[j]
    d2 = np.einsum("ki,ki->k", d, np.linalg.solve(s, d[:, :, None])[:, :, 0])
    close = np.flatnonzero(d2 < MERGE)
    return kept[int(close[0])] if len(close) else None
