"""ArrayGA's generation as it was before the lean operators (pymoo's SBX/PM functions, numpy.unique, an eager
pymoo optimum, pymoo's evaluate wrapper): bench_optimize.py times it beside today's loop in the same run.

The operators are the package's pymoo reference (``cfb_pin.optim.ga.operators`` with ``pymoo=True``); what
is kept here is the bookkeeping of the loop before it was made lean."""

from __future__ import annotations

import math

import numpy as np
from pymoo.core.population import Population

from cfb_pin.optim.ga import ArrayGA
from cfb_pin.optim.ga.operators import offspring, survivors

__all__ = ["ArrayGABefore"]


class ArrayGABefore(ArrayGA):
    """The same search (same numbers drawn, same result for a seed) with the previous per-generation code."""

    best_feasible = None  # StallTermination then reads pymoo's optimum, as it did

    def _set_optimum(self) -> None:
        self.opt = Population.new(X=self.X[:1], F=self.F[:1, None], G=self.G[:1])

    def _post_advance(self) -> None:
        self._set_optimum()
        self.best_history.append(float(self.F[0]) if self.CV[0] <= 0 else math.inf)
        self.violation_history.append(float(self.CV[0]))
        self.termination.update(self)
        self.callback(self)
        self.n_iter += 1

    def _evaluate(self, X):
        out = self.problem.evaluate(X, return_values_of=["F", "G"], return_as_dictionary=True)
        self.n_evaluations += X.shape[0]
        return out["F"][:, 0], out["G"]

    def _offspring(self) -> np.ndarray:
        s, lower, upper = self.settings, self.problem.xl, self.problem.xu
        return offspring(
            self.X, lower, upper, self.random_state, population=s.population, crossover_eta=s.crossover_eta,
            crossover_probability=s.crossover_probability, mutation_eta=s.mutation_eta,
            mutation_probability=self._mutation_probability(), pymoo=True,
        )  # fmt: skip

    def _survive(self, X, F, G) -> None:
        order, CV = survivors(X, F, G, self.settings.population, pymoo=True)
        self.X, self.F, self.G, self.CV = X[order], F[order], G[order], CV[order]
