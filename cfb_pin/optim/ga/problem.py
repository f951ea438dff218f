"""The design problem as a vectorised pymoo problem: F = J, G = the feasibility margins."""

from __future__ import annotations

import numpy as np
from pymoo.core.problem import Problem as PymooProblem

from ...model.design import PARAMETER_NAMES
from ...model.evaluator import BatchEvaluator
from ...model.objective import CONSTRAINT_NAMES
from ...model.problem import Problem

__all__ = ["DesignProblem", "total_violation"]


class DesignProblem(PymooProblem):
    """The design problem as a vectorised pymoo problem: F = J, G = the ten margins (<= 0 feasible).

    Args:
        problem: The cfb_pin design problem (bounds, target, workspace, ...).
        evaluator: Batch evaluator of ``problem`` (built with one thread if not given).
        weights: (w_T, w_I, w_M) to optimize (default: the problem's weights).
    """

    def __init__(self, problem: Problem, evaluator: BatchEvaluator | None = None, weights=None):
        lower, upper = problem.bounds.as_arrays()
        evaluator = evaluator if evaluator is not None else BatchEvaluator(problem, threads=1)
        # an evaluator with extra constraint columns (the robust one's yield) says how many it has
        constraints = getattr(evaluator, "margin_count", len(CONSTRAINT_NAMES))
        super().__init__(n_var=len(PARAMETER_NAMES), n_obj=1, n_ieq_constr=constraints, xl=lower, xu=upper, vtype=float)
        self.design_problem = problem
        self.evaluator = evaluator
        self.weights = problem.weights_for(weights).as_tuple()
        self._weights = np.array(self.weights)

    def objective_and_margins(self, X) -> tuple[np.ndarray, np.ndarray]:
        """J (n,) and the margins (n, len(CONSTRAINT_NAMES)) of the rows of X."""
        result = self.evaluator.evaluate(X, self._weights)
        return result["J"], result.margins

    def _evaluate(self, X, out, *args, **kwargs):
        J, margins = self.objective_and_margins(X)
        out["F"] = J[:, None]
        out["G"] = margins


def total_violation(G: np.ndarray) -> np.ndarray:
    """Total violation CV (n,): the sum of the positive margins of each row of G (n, m)."""
    return np.maximum(G, 0.0).sum(axis=1)
