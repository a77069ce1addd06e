"""Levenberg-Marquardt over the survey's factor graph, and its marginal covariances.

GTSAM linearises the graph's own factors and eliminates the linear system; the survey's NumPy
factors (:mod:`~vislandmark.mapping.factors`) add theirs as ``JacobianFactor`` s. The iteration
is Levenberg-Marquardt written out (damping lambda I in the tangent spaces, as GTSAM's), because
GTSAM's optimisers would need every factor to be a GTSAM one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import gtsam
import numpy as np

from .factors import State

MAX_ITERATIONS = 100
"""Most Levenberg-Marquardt iterations of one solve."""

LAMBDA_START = 1e-5
"""Levenberg-Marquardt's damping when an undamped step first fails."""

LAMBDA_LEAST = 1e-10
"""The least damping: below it, the step is undamped."""

LAMBDA_MOST = 1e6
"""The greatest damping tried before an iteration gives up."""

LAMBDA_FACTOR = 10.0
"""The damping grows by this after a failed step and shrinks by it after a success."""

LEAST_COST = 1e-12
"""A solve's decrease is measured against its cost, or against this when the cost is smaller
(a graph that fits exactly stops)."""


class SolveError(ArithmeticError):
    """The linear system of a solve is singular: some variable is not determined."""


@dataclass
class Problem:
    """A factor graph with its values, ready to solve.

    Attributes
    ----------
    graph : gtsam.NonlinearFactorGraph
        GTSAM's factors (bearings, priors).
    blocks : list
        The survey's NumPy factors, each with ``error(state)`` and ``linearize(state)``.
    values : gtsam.Values
        The initial values.
    lo : int
        The first frame (every frame from it to the last one in ``values`` has a pose).
    marks, heights : list of int
        The mark indices whose position, and whose height, are variables.
    calibrated : bool
        Whether the odometry's calibration is a variable.
    """

    graph: gtsam.NonlinearFactorGraph
    blocks: list
    values: gtsam.Values
    lo: int
    marks: list
    heights: list
    calibrated: bool
    _damping: dict = field(default_factory=dict, repr=False)

    def state(self, values) -> State:
        """The values as arrays."""
        return State(values, self.lo, self.marks, self.heights, self.calibrated)

    def cost(self, values) -> float:
        """The graph's error: half the squared whitened residuals, Huber's loss where robust."""
        state = self.state(values)
        return self.graph.error(values) + sum(b.error(state) for b in self.blocks)

    def linearize(self, values) -> gtsam.GaussianFactorGraph:
        """The linear system about ``values``."""
        linear = self.graph.linearize(values)
        state = self.state(values)
        for block in self.blocks:
            for factor in block.linearize(state):
                linear.push_back(factor)
        return linear

    def damping(self, lam: float) -> list:
        """sqrt(lam) I on every variable, as factors (kept for each lambda used)."""
        if lam not in self._damping:
            root = math.sqrt(lam)
            factors = []
            for key in self.values.keys():
                dim = _dim(key)
                factors.append(
                    gtsam.JacobianFactor(
                        key, root * np.eye(dim), np.zeros(dim), gtsam.noiseModel.Unit.Create(dim)
                    )
                )
            self._damping[lam] = factors
        return self._damping[lam]


def _dim(key: int) -> int:
    """The tangent dimension of a variable, from its key's letter."""
    return {"x": 3, "l": 2, "h": 1, "c": 2}[chr(gtsam.Symbol(key).chr())]


def optimize(
    problem: Problem,
    *,
    tolerance: float,
    max_iterations: int = MAX_ITERATIONS,
):
    """Levenberg-Marquardt from ``problem.values`` to the least cost.

    Each iteration first tries the step of the last damping that worked, starting undamped
    (Gauss-Newton); when a step raises the cost, lambda grows from :data:`LAMBDA_START` by
    :data:`LAMBDA_FACTOR` until one lowers it, and after each success shrinks by as much (to
    none below :data:`LAMBDA_LEAST`). It stops after
    ``max_iterations``, or when an iteration lowers the cost by less than ``tolerance`` times
    the cost.

    Returns
    -------
    values : gtsam.Values
    iterations : int

    Raises
    ------
    SolveError
        The linear system is singular (a variable no factor determines).
    """
    values = problem.values
    cost = problem.cost(values)
    lam = 0.0
    iterations = 0
    while iterations < max_iterations:
        iterations += 1
        linear = problem.linearize(values)
        decrease = None
        while lam <= LAMBDA_MOST:
            damped = linear
            if lam > 0:
                damped = linear.clone()
                for factor in problem.damping(lam):
                    damped.push_back(factor)
            try:
                delta = damped.optimize()
            except RuntimeError as exc:
                raise SolveError(str(exc).strip().splitlines()[0]) from None
            trial = values.retract(delta)
            trial_cost = problem.cost(trial)
            if np.isfinite(trial_cost) and trial_cost <= cost:
                decrease = cost - trial_cost
                values, cost = trial, trial_cost
                lam = lam / LAMBDA_FACTOR if lam / LAMBDA_FACTOR >= LAMBDA_LEAST else 0.0
                break
            lam = LAMBDA_START if lam == 0 else lam * LAMBDA_FACTOR
        if decrease is None or decrease <= tolerance * max(cost, LEAST_COST):
            break
    return values, iterations


def marginals(problem: Problem, values) -> gtsam.Marginals:
    """GTSAM's marginals of the linear system about ``values`` (undamped).

    Raises
    ------
    SolveError
        The system is singular: some variable is not determined by the measurements.
    """
    try:
        return gtsam.Marginals(problem.linearize(values), values)
    except RuntimeError as exc:
        raise SolveError(str(exc).strip().splitlines()[0]) from None
