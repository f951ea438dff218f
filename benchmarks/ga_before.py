"""ArrayGA's generation as it was before the lean operators (pymoo's SBX/PM functions, numpy.unique, an eager
pymoo optimum, pymoo's evaluate wrapper): bench_optimize.py times it beside today's loop in the same run."""

from __future__ import annotations

import math

import numpy as np
from pymoo.core.population import Population
from pymoo.operators.crossover.sbx import cross_sbx
from pymoo.operators.mutation.pm import mut_pm

from cfb_pin.optim.ga import ArrayGA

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
        s, rng = self.settings, self.random_state
        n, n_var = self.X.shape
        lower, upper = self.problem.xl, self.problem.xu
        matings = (s.population + 1) // 2
        parents = np.minimum(rng.integers(0, n, (2, matings)), rng.integers(0, n, (2, matings)))
        pairs = self.X[parents]
        ones = np.ones((matings, 1))
        children = cross_sbx(pairs, lower, upper, s.crossover_eta * ones, 0.5 * ones, 0.5 * ones, random_state=rng)
        copied = rng.random(matings) >= s.crossover_probability
        children[:, copied] = pairs[:, copied]
        children = children.reshape(-1, n_var)[: s.population]
        free = int(np.count_nonzero(upper > lower))
        prob = s.mutation_probability if s.mutation_probability is not None else min(0.5, 1.0 / max(free, 1))
        eta, p = np.full(len(children), s.mutation_eta), np.full(len(children), prob)
        return mut_pm(children, lower, upper, eta, p, False, random_state=rng)

    def _survive(self, X, F, G) -> None:
        _, first = np.unique(X, axis=0, return_index=True)
        unique = np.zeros(len(X), dtype=bool)
        unique[first] = True
        CV = np.maximum(G, 0.0).sum(axis=1)
        order = np.lexsort((F, CV, ~unique))[: self.settings.population]
        self.X, self.F, self.G, self.CV = X[order], F[order], G[order], CV[order]
