"""Which of a drive's placed marks are the known marks: joint compatibility of two maps.

A survey started from a loose start pose places every mark it follows in the start pose's
frame: the whole placed map is off the known one by that pose's error (and bent by the
odometry's drift), and where identical marks repeat along an aisle, any one of them may be
the known one nearest its place. :func:`join` decides by joint compatibility (Neira & Tardós
2001, as for one frame's detections): a set of pairings (placed mark, known mark of its
target) is compatible when the stacked differences of their positions, with the placed marks'
*joint* covariance from the graph (whose correlations carry the common error of the start pose
and the drift) and the known marks' std, and of their heights, pass a chi-square gate. Each
compatible set is scored by its log-likelihood against every placed mark being new: minus
half its squared distance, plus :data:`PAIRING_GAIN` a pairing. The best set's pairings stand
only where no rival contradicts them: a rival is a set within
:data:`~vislandmark.tracking.association.AMBIGUITY` of its score (the odds at which one frame's
association calls a rival hypothesis an alternative); a known mark a rival pairs otherwise is
reported as ambiguous, and paired with nothing. Two placed marks never seen in one frame may
both be one known mark (a mark followed twice, before and after a gap). A known mark without
``std`` is taken as exact (:data:`~vislandmark.mapping.sightings.KNOWN_MARK_STD`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..pose import MarkMap, chi2_quantile
from ..pose.index import MARK_HEIGHT_STD
from ..tracking.association import AMBIGUITY
from .sightings import KNOWN_MARK_STD

GATE = 0.999
"""Probability of the chi-square gate on the joint distance."""


PAIRING_GAIN = math.log(20.0)
"""What pairing a placed mark with a known mark adds to a set's log-likelihood: a placed mark
that fits a known mark is taken to be it twenty times as often as another mark of its target
that the known map lacks."""

MAX_NODES = 200_000
"""Most nodes of the search before it gives up as ambiguous."""


@dataclass(frozen=True)
class Joining:
    """The known mark each placed mark is, as far as the geometry tells.

    Attributes
    ----------
    pairs : dict of str to str
        Placed mark id -> known mark id.
    ambiguous : tuple of str
        Known marks that more than one placed mark could be.
    d2 : float
        The joint squared Mahalanobis distance of the pairs.
    """

    pairs: dict[str, str]
    ambiguous: tuple[str, ...]
    d2: float


def join(placed, covariance, known: MarkMap, *, gate: float = GATE) -> Joining:
    """Pair a survey's placed marks with the known marks by joint compatibility.

    Parameters
    ----------
    placed : sequence of MarkEstimate
        The placed marks (``SurveyResult.placed``): id, target, x, y, height, height_std.
    covariance : array_like, shape (3 P, 3 P)
        Their (x, y, height)'s joint covariance (``SurveyResult.placed_covariance``), m^2.
    known : MarkMap
    gate : float, keyword only
        Probability of the chi-square gate.

    Returns
    -------
    Joining
    """
    cov = np.asarray(covariance, dtype=float)
    known_marks = list(known.marks)
    options: list[list[int]] = []
    for j, p in enumerate(placed):
        fits = []
        for k, m in enumerate(known_marks):
            if m.target != p.target:
                continue
            d2, dof = _distance([j], [k], placed, cov, known_marks)
            if d2 <= chi2_quantile(gate, dof):
                fits.append(k)
        options.append(fits)
    search = _Search(placed, cov, known_marks, options, gate)
    search.run()
    if search.truncated or not search.leaves:
        return Joining({}, tuple(sorted({known_marks[k].id for o in options for k in o})), 0.0)
    scores = [PAIRING_GAIN * len(pairs) - d2 / 2 for pairs, d2 in search.leaves]
    top = int(np.argmax(scores))
    best_pairs, best_d2 = search.leaves[top]
    best = dict(best_pairs)
    ambiguous: set[int] = set()
    for (pairs, _), score in zip(search.leaves, scores):
        if score < scores[top] - AMBIGUITY:
            continue
        for j, k in pairs:
            if best.get(j) != k:
                ambiguous.add(k)
                if j in best:
                    ambiguous.add(best[j])
    return Joining(
        {placed[j].id: known_marks[k].id for j, k in best.items() if k not in ambiguous},
        tuple(sorted(known_marks[k].id for k in ambiguous)),
        float(best_d2),
    )


def _distance(js, ks, placed, cov, known_marks) -> tuple[float, int]:
    """The joint squared distance of pairings placed ``js`` -> known ``ks``, and its dof."""
    rows, nu, extra = [], [], []
    for j, k in zip(js, ks):
        p, m = placed[j], known_marks[k]
        sx, sy = m.std if m.std is not None else (KNOWN_MARK_STD, KNOWN_MARK_STD)
        rows += [3 * j, 3 * j + 1]
        nu += [m.x - p.x, m.y - p.y]
        extra += [sx * sx, sy * sy]
        if p.height is not None and m.height is not None and cov[3 * j + 2, 3 * j + 2] > 0:
            rows.append(3 * j + 2)
            nu.append(m.height - p.height)
            extra.append(MARK_HEIGHT_STD**2)
    s = cov[np.ix_(rows, rows)] + np.diag(extra)
    v = np.array(nu)
    try:
        return float(v @ np.linalg.solve(s, v)), len(v)
    except np.linalg.LinAlgError:
        return math.inf, len(v)


class _Search:
    """Branch and bound over the placed marks: each paired with one of its fitting known
    marks or none, keeping only jointly compatible sets (two placed marks seen in one frame
    are never one known mark; two never seen together may be, a mark followed twice).

    Every set whose score could come within :data:`AMBIGUITY` of the best is a leaf: a
    branch is cut when even pairing every placed mark left could not bring it there (the
    squared distance only grows as pairings are added)."""

    def __init__(self, placed, cov, known_marks, options, gate) -> None:
        self.placed, self.cov, self.known = placed, cov, known_marks
        self.gate = gate
        self.order = [j for j in range(len(placed)) if options[j]]
        self.options = options
        self.leaves: list[tuple[tuple[tuple[int, int], ...], float]] = []
        self.best_score = -math.inf
        self.nodes = 0
        self.truncated = False

    def run(self) -> None:
        self._visit(0, (), 0.0)

    def _visit(self, pos: int, chosen: tuple[tuple[int, int], ...], d2: float) -> None:
        self.nodes += 1
        if self.nodes > MAX_NODES:
            self.truncated = True
            return
        reach = PAIRING_GAIN * (len(chosen) + len(self.order) - pos) - d2 / 2
        if reach < self.best_score - AMBIGUITY:
            return
        if pos == len(self.order):
            self.best_score = max(self.best_score, PAIRING_GAIN * len(chosen) - d2 / 2)
            self.leaves.append((chosen, d2))
            return
        j = self.order[pos]
        frames = _seen(self.placed[j])
        for k in self.options[j]:
            if any(k == k2 and frames & _seen(self.placed[j2]) for j2, k2 in chosen):
                continue
            pairs = (*chosen, (j, k))
            d2_pairs, dof = _distance(*zip(*pairs), self.placed, self.cov, self.known)
            if d2_pairs <= chi2_quantile(self.gate, dof):
                self._visit(pos + 1, pairs, d2_pairs)
        self._visit(pos + 1, chosen, d2)


def _seen(mark) -> set[int]:
    """The frames a placed mark was seen in, its outlying sightings' too."""
    return set(mark.frames) | set(mark.outliers)
