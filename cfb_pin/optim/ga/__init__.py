"""Genetic search over the design box: a pymoo problem, a lean array GA and a stall termination (MODEL.md s. 9).

The three pieces follow pymoo's separation and are joined as :func:`pymoo.optimize.minimize` joins them
(``setup``, then ``next`` until the termination; :func:`run_ga` skips only pymoo's ``Result``):

- :class:`DesignProblem` (a pymoo ``Problem``) evaluates whole populations with the compiled
  :class:`~cfb_pin.model.evaluator.BatchEvaluator`: ``F`` is the objective J, ``G`` the ten feasibility margins.
- :class:`ArrayGA` (a pymoo ``Algorithm``) is a generational (mu + lambda) GA with pymoo's SBX
  crossover and polynomial mutation, binary tournaments and fitness survival. It keeps the population
  as numpy arrays instead of pymoo ``Individual`` objects and runs each generation through a small
  compiled kernel (:mod:`cfb_pin.optim.ga.kernel`; the lean numpy operators of
  :mod:`cfb_pin.optim.ga.operators` without a compiler), both drawing the same numbers and giving the
  same children as pymoo's ``cross_sbx``/``mut_pm``. pymoo's stock ``GA`` spends 20-30 ms per generation
  of 260 on its bookkeeping against ~0.2 ms here, while the compiled evaluation takes ~2 ms
  (``benchmarks/bench_optimize.py``); with pymoo's loop the paper's 3500 generations would take about
  a minute and a half instead of ~9 s.
- :class:`StallTermination` (a pymoo ``Termination``) stops when the best feasible J changed by less
  than ``ftol`` over the last ``period`` generations; :func:`make_termination` adds the generation cap.

Constraints are handled by feasibility first (Deb's rule, pymoo's default for single-objective GAs):
a feasible design beats an infeasible one, two feasible designs compare by J and two infeasible ones
by their total violation CV (the sum of the positive margins, the evaluator's ``violation``). The
penalized J is not used for selection because its fixed offset does not dominate J everywhere (with
w_I = 0.5, J of a feasible heavy design exceeds the default offset of 10), whereas feasibility first
does not depend on any penalty scale.
"""

from __future__ import annotations

from ..settings import GASettings
from .algorithm import ArrayGA
from .problem import DesignProblem, total_violation
from .run import GAResult, checkpoint_fingerprint, run_ga
from .termination import StallTermination, make_termination

__all__ = [
    "GASettings",
    "GAResult",
    "DesignProblem",
    "ArrayGA",
    "StallTermination",
    "make_termination",
    "checkpoint_fingerprint",
    "run_ga",
    "total_violation",
]
