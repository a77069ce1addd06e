"""Joint compatibility branch and bound (Neira & Tardós 2001) over one frame's pairings.

:class:`Search` explores, detection by detection, every pairing with a mark that fits alone
(or none), keeping only sets whose innovations are jointly compatible under the gate, and
scores each complete set (:class:`JointAssociation`);
:mod:`vislandmark.tracking.association` prepares the pairings and ranks the result.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .score import miss_score, pairing_gain

ORDER_SIGMAS = 3.0
"""Two detections may swap their left-to-right order against their marks' by this many
standard deviations of their bearings' difference (sqrt(2) sigma)."""


@dataclass(frozen=True)
class JointAssociation:
    """One joint association of a frame.

    Attributes
    ----------
    pairs : tuple of (int, int)
        (detection index, mark index into the :class:`~vislandmark.pose.index.MarkIndex`),
        in detection order.
    d2 : float
        Joint squared Mahalanobis distance of the innovations.
    dof : int
        Measurements paired (bearings plus elevations).
    score : float
        Log-likelihood against every detection false (see the module's notes).
    info : tuple of float
        Its information at the pose it was searched from: sum H' R^-1 nu (3 values), then
        sum H' R^-1 H (its lower triangle, 6 values: 00, 10, 11, 20, 21, 22), for
        :meth:`~vislandmark.tracking.PoseFilter.update_information`.
    """

    pairs: tuple[tuple[int, int], ...]
    d2: float
    dof: int
    score: float
    info: tuple[float, ...] = ()

    @property
    def marks(self) -> dict[int, int]:
        """Mark index per paired detection."""
        return dict(self.pairs)


class FrameLists:
    """One frame's compatible pairings for every hypothesis, as Python lists for the search.

    Parameters
    ----------
    frame : FrameCandidates
    sightings : Sightings
    log_false : ndarray, shape (3, 2)
        The clutter's density (:func:`~vislandmark.tracking.score.false_log_density`).
    model : AssociationModel
    covs : ndarray, shape (H, 3, 3)
        The hypotheses' covariances.
    """

    def __init__(self, frame, sightings, log_false, model, covs) -> None:
        pd = frame.detect[frame.pair_h, frame.pair_k]
        gain = pairing_gain(pd, frame.dim, frame.logdet_r, log_false, frame.ranged)
        self.starts = frame.starts.tolist()
        self.det = frame.pair_i.tolist()
        self.mark = frame.pair_k.tolist()
        self.dim = frame.dim.tolist()
        self.a = frame.a.tolist()
        self.b = frame.b.tolist()
        self.m = frame.m.tolist()
        self.h0 = frame.h0.tolist()
        self.gain = gain.tolist()
        self.marks = frame.marks.tolist()
        self.predicted = frame.bearing.tolist()
        self.baseline = miss_score(frame.detect, axis=1).tolist()
        inv = np.linalg.inv(covs)
        self.p_inv = inv[:, [0, 1, 1, 2, 2, 2], [0, 0, 1, 0, 1, 2]].tolist()
        self.logdet_p = np.linalg.slogdet(covs)[1].tolist()
        self.covs = covs.tolist()
        self.conflicts = sightings.conflicts.tolist()
        self.seen = sightings.bearing.tolist()
        n = len(sightings)
        self.gates = [model.quantile(d) if d else 0.0 for d in range(3 * n + 3)]
        self.order_slack = ORDER_SIGMAS * math.sqrt(2) * model.sigma
        self.max_nodes = model.max_nodes
        self.n = n


class Search:
    """The branch and bound of :func:`~vislandmark.tracking.association.joint_associations` for one
    hypothesis ``h`` of a frame, in information form.

    With R block-diagonal, the joint distance of a set of pairings is
    D^2 = sum nu' R^-1 nu - b' M^-1 b, with b = sum H' R^-1 nu and M = P^-1 + sum H' R^-1 H
    (Woodbury), and log det S = sum log det R + log det P + log det M: each node adds one
    pairing's terms and solves one symmetric 3 x 3 system (by Cholesky, in floats).
    """

    def __init__(self, lists: FrameLists, h: int, slack: int) -> None:
        self.lists = lists
        self.h = h
        self.slack = slack
        lo, hi = lists.starts[h], lists.starts[h + 1]
        self.options: list[list[int]] = [[] for _ in range(lists.n)]
        for p in range(lo, hi):
            self.options[lists.det[p]].append(p)
        self.order = sorted(
            (i for i in range(lists.n) if self.options[i]), key=lambda i: len(self.options[i])
        )
        self.after = [len(self.order) - pos for pos in range(len(self.order) + 1)]
        self.p_inv = lists.p_inv[h]
        self.predicted = lists.predicted[h]
        self.cov = lists.covs[h]
        self.leaves: list[JointAssociation] = []
        self.best_count = 0
        self.nodes = 0
        self.truncated = False

    def run(self) -> None:
        self._visit(0, [], 0.0, [0.0, 0.0, 0.0], self.p_inv, 0, 0.0, 0.0)
        if not self.leaves:
            self.leaves.append(self._leaf([], 0.0, 0, 0.0, [0.0] * 3, self.p_inv))

    def _visit(self, pos, chosen, a, b, m, dof, d2, logdet) -> None:
        self.nodes += 1
        if self.nodes > self.lists.max_nodes:
            self.truncated = True
            return
        if len(chosen) + self.after[pos] < self.best_count - self.slack:
            return
        if pos == len(self.order):
            self.best_count = max(self.best_count, len(chosen))
            if len(chosen) >= self.best_count - self.slack:
                self.leaves.append(self._leaf(chosen, d2, dof, logdet, b, m))
            return
        i = self.order[pos]
        L = self.lists
        conflicts = L.conflicts[i]
        for p in self.options[i]:
            k = L.mark[p]
            if any(k == L.mark[q] or conflicts[L.det[q]] for q in chosen):
                continue
            if chosen and not self._in_order(p, chosen):
                continue
            a2 = a + L.a[p]
            bp = L.b[p]
            b2 = [b[0] + bp[0], b[1] + bp[1], b[2] + bp[2]]
            mp = L.m[p]
            m2 = [
                m[0] + mp[0],
                m[1] + mp[1],
                m[2] + mp[2],
                m[3] + mp[3],
                m[4] + mp[4],
                m[5] + mp[5],
            ]
            quad, ld = _solve_quadratic(m2, b2)
            d2p = a2 - quad
            dof2 = dof + L.dim[p]
            if ld is None or d2p > L.gates[dof2]:
                continue
            self._visit(pos + 1, [*chosen, p], a2, b2, m2, dof2, d2p, ld)
        self._visit(pos + 1, chosen, a, b, m, dof, d2, logdet)

    def _in_order(self, p, chosen) -> bool:
        """False when pairing ``p`` swaps the left-to-right order of two detections."""
        L = self.lists
        i, k = L.det[p], L.mark[p]
        seen, predicted, cov = L.seen, self.predicted, self.cov
        hp = L.h0[p]
        for q in chosen:
            j, l_ = L.det[q], L.mark[q]
            s = (seen[i] - seen[j] + math.pi) % (2 * math.pi) - math.pi
            t = (predicted[k] - predicted[l_] + math.pi) % (2 * math.pi) - math.pi
            if s * t >= 0 or abs(s) <= L.order_slack:
                continue
            hq = L.h0[q]
            dh = (hp[0] - hq[0], hp[1] - hq[1], hp[2] - hq[2])
            var = sum(dh[r] * cov[r][c] * dh[c] for r in range(3) for c in range(3))
            if abs(t) > 3 * math.sqrt(max(var, 0.0)):
                return False
        return True

    def _leaf(self, chosen, d2, dof, logdet, b, m) -> JointAssociation:
        L = self.lists
        score = -0.5 * (d2 + (logdet + L.logdet_p[self.h] if chosen else 0.0))
        score += L.baseline[self.h]
        for p in chosen:
            score += L.gain[p]
        pairs = tuple(sorted((L.det[p], L.marks[L.mark[p]]) for p in chosen))
        info = (*b, *(mi - pi for mi, pi in zip(m, self.p_inv)))
        return JointAssociation(pairs, d2, dof, score, info)


def _solve_quadratic(m, b):
    """(b' M^-1 b, log det M) for a symmetric 3 x 3 M given as (m00, m10, m11, m20, m21, m22);
    (0, None) when M is not positive definite."""
    l00 = m[0]
    if l00 <= 0:
        return 0.0, None
    l00 = math.sqrt(l00)
    l10 = m[1] / l00
    d1 = m[2] - l10 * l10
    if d1 <= 0:
        return 0.0, None
    l11 = math.sqrt(d1)
    l20 = m[3] / l00
    l21 = (m[4] - l20 * l10) / l11
    d2 = m[5] - l20 * l20 - l21 * l21
    if d2 <= 0:
        return 0.0, None
    l22 = math.sqrt(d2)
    y0 = b[0] / l00
    y1 = (b[1] - l10 * y0) / l11
    y2 = (b[2] - l20 * y0 - l21 * y1) / l22
    return y0 * y0 + y1 * y1 + y2 * y2, 2 * (math.log(l00) + math.log(l11) + math.log(l22))
