"""Genetic search over the design box: a pymoo problem, a lean array GA and a stall termination (MODEL.md s. 9).

The three pieces follow pymoo's separation and are joined by one :func:`pymoo.optimize.minimize` call:

- :class:`DesignProblem` (a pymoo ``Problem``) evaluates whole populations with the compiled
  :class:`~cfb_pin.model.evaluator.BatchEvaluator`: ``F`` is the objective J, ``G`` the ten feasibility margins.
- :class:`ArrayGA` (a pymoo ``Algorithm``) is a generational (mu + lambda) GA with pymoo's SBX
  crossover and polynomial mutation (the lean equivalents of :mod:`cfb_pin.optim.operators`, which
  draw the same numbers and give the same children), binary tournaments and fitness survival. It keeps the
  population as numpy arrays instead of pymoo ``Individual`` objects: pymoo's stock ``GA`` spends
  10-14 ms per generation of 260 on that bookkeeping against ~1.4 ms here, while the compiled
  evaluation takes ~3.8 ms (``benchmarks/bench_optimize.py``); with pymoo's loop the paper's 3500
  generations would take about a minute instead of 15 s.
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

import hashlib
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pymoo.core.algorithm import Algorithm
from pymoo.core.callback import Callback
from pymoo.core.population import Population
from pymoo.core.problem import Problem as PymooProblem
from pymoo.core.termination import TerminateIfAny, Termination
from pymoo.optimize import minimize
from pymoo.termination.max_gen import MaximumGenerationTermination

from .._checks import check_integer
from ..errors import ConfigError
from ..io.atomic import json_ready
from ..model.design import PARAMETER_NAMES, Design
from ..model.evaluator import BatchEvaluator
from ..model.objective import CONSTRAINT_NAMES
from ..model.problem import Problem
from .checkpoint import load_checkpoint, save_checkpoint
from .operators import first_occurrences, polynomial_mutation, sbx
from .settings import GASettings

__all__ = [
    "GASettings",
    "GAResult",
    "DesignProblem",
    "ArrayGA",
    "StallTermination",
    "make_termination",
    "checkpoint_fingerprint",
    "run_ga",
]


@dataclass(frozen=True)
class GAResult:
    """Outcome of one genetic search.

    Attributes:
        design: Best design (the feasible one with the lowest J, else the least infeasible).
        x: The same as an array (11,), design units.
        J: Its objective (dimensionless).
        violation: Its total constraint violation (0 when feasible).
        feasible: Whether any feasible design was found (then ``design`` is feasible).
        generations: Generations run, the initial population included.
        evaluations: Designs evaluated.
        stopped_by: ``"stall"`` or ``"max_generations"``.
        best_history: Best feasible J after each generation (inf before the first feasible design).
        violation_history: Smallest total violation in the population after each generation.
        population: Final population (population, 11), sorted best first.
        population_J: J of the final population.
        population_violation: Total violation of the final population.
        seed: Seed of the random generator.
        settings: The GA settings.
        weights: (w_T, w_I, w_M) optimized.
        seconds: Wall time, s.
    """

    design: Design
    x: np.ndarray
    J: float
    violation: float
    feasible: bool
    generations: int
    evaluations: int
    stopped_by: str
    best_history: np.ndarray
    violation_history: np.ndarray
    population: np.ndarray
    population_J: np.ndarray
    population_violation: np.ndarray
    seed: int
    settings: GASettings
    weights: tuple
    seconds: float = field(compare=False)

    def distinct_best(self, count: int, min_distance: float = 1e-3) -> np.ndarray:
        """Up to ``count`` of the best final designs, each at least ``min_distance`` apart.

        Distances are measured in the unit box of the problem bounds (fixed parameters ignored).
        Feasible designs come first, in order of J. Returns an array (k, 11), k <= count.
        """
        order = np.argsort(self.population_J + np.where(self.population_violation > 0, np.inf, 0.0), kind="stable")
        span = np.ptp(self.population, axis=0)
        span[span == 0] = 1.0
        chosen: list[int] = []
        for i in order:
            if len(chosen) == count:
                break
            if self.population_violation[i] > 0 and chosen:
                break
            if all(np.linalg.norm((self.population[i] - self.population[j]) / span) >= min_distance for j in chosen):
                chosen.append(int(i))
        return self.population[chosen]

    def to_dict(self) -> dict:
        """JSON-ready summary (history as lists; the final population is left out)."""
        return {
            "design": self.design.to_dict(),
            "J": self.J,
            "violation": self.violation,
            "feasible": self.feasible,
            "generations": self.generations,
            "evaluations": self.evaluations,
            "stopped_by": self.stopped_by,
            "seed": self.seed,
            "weights": list(self.weights),
            "settings": self.settings.to_dict(),
            "seconds": self.seconds,
            "best_history": [None if not math.isfinite(v) else float(v) for v in self.best_history],
            "violation_history": [float(v) for v in self.violation_history],
        }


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


def _violation(G: np.ndarray) -> np.ndarray:
    return np.maximum(G, 0.0).sum(axis=1)


class ArrayGA(Algorithm):
    """Generational (mu + lambda) GA on numpy arrays with pymoo's SBX and polynomial mutation.

    Each generation: binary tournaments on the ranked population (feasibility first), SBX on pairs
    of parents, polynomial mutation, evaluation of the children as one batch, and survival of the best
    ``population`` of parents + children with exact duplicates removed. Reproducible for a given seed.

    Args:
        settings: GA settings (population, operators; the termination is a separate object).
        **kwargs: Passed to pymoo's ``Algorithm`` (``callback``, ...).
    """

    def __init__(
        self,
        settings: GASettings | None = None,
        *,
        checkpoint=None,
        checkpoint_every: int = 100,
        fingerprint: str = "",
        **kwargs,
    ):
        super().__init__(**kwargs)
        self.settings = GASettings() if settings is None else settings
        self.checkpoint = None if checkpoint is None else Path(checkpoint)
        self.checkpoint_every = check_integer(checkpoint_every, "ga.checkpoint_every", 1)
        self.fingerprint = fingerprint
        self.resumed_generations = 0
        self.X = self.F = self.G = self.CV = None
        self._opt = None
        self.n_evaluations = 0
        self.best_history: list[float] = []
        self.violation_history: list[float] = []

    # -- checkpoints -----------------------------------------------------------------------------------

    def _setup(self, problem, **kwargs) -> None:
        if self.checkpoint is not None and self.checkpoint.exists():
            loaded = load_checkpoint(self.checkpoint)  # plain data only: never unpickled
            if loaded is not None and loaded[1].get("fingerprint") == self.fingerprint:
                try:
                    self._restore(*loaded)
                except (KeyError, TypeError, ValueError):
                    pass  # a damaged checkpoint is ignored: the search starts afresh

    def _state(self) -> tuple[dict, dict]:
        stall = self.termination.criteria[1]
        arrays = {
            "X": self.X,
            "F": self.F,
            "G": self.G,
            "CV": self.CV,
            "best_history": self.best_history,
            "violation_history": self.violation_history,
            "stall_history": stall.history,
        }
        meta = {
            "fingerprint": self.fingerprint,
            "n_iter": int(self.n_iter),
            "n_evaluations": int(self.n_evaluations),
            "rng": self.random_state.bit_generator.state,
            "stalled_for": int(stall.stalled_for),
            "anchor": [int(stall._anchor[0]), float(stall._anchor[1])],
        }
        return arrays, meta

    def _restore(self, arrays: dict, meta: dict) -> None:
        """Resume from a checkpoint's arrays and metadata (checked first: nothing changes if they do not fit)."""
        X, F, G, CV = (arrays[k] for k in ("X", "F", "G", "CV"))
        n, n_iter = len(X), meta["n_iter"]
        if (
            X.shape != (n, self.problem.n_var)
            or F.shape != (n,)
            or CV.shape != (n,)
            or G.shape != (n, self.problem.n_ieq_constr)
            or not isinstance(n_iter, int)
            or n_iter < 2
            or len(arrays["best_history"]) != n_iter - 1
        ):
            raise ValueError("checkpoint arrays do not fit this problem")
        generator = type(self.random_state.bit_generator)()
        generator.state = meta["rng"]  # validates the stored state
        stall = self.termination.criteria[1]
        stall.history, stall.stalled_for = list(arrays["stall_history"]), int(meta["stalled_for"])
        stall._anchor = (int(meta["anchor"][0]), float(meta["anchor"][1]))
        self.X, self.F, self.G, self.CV = X, F, G, CV
        self.n_iter, self.n_evaluations = n_iter, int(meta["n_evaluations"])
        self.best_history, self.violation_history = list(arrays["best_history"]), list(arrays["violation_history"])
        self.random_state.bit_generator.state = meta["rng"]
        self.start_time = time.time()
        self.is_initialized = True
        self.resumed_generations = self.n_iter - 1
        self._set_optimum()

    def _save_checkpoint(self) -> None:
        save_checkpoint(self.checkpoint, *self._state())

    # -- pymoo interface -------------------------------------------------------------------------------

    def next(self) -> None:
        """One generation (the first call samples and evaluates the initial population)."""
        if not self.is_initialized:
            self._initialize()
            X = self._sample()
        else:
            X = self._offspring()
        F, G = self._evaluate(X)
        if self.is_initialized:
            X, F, G = (np.concatenate(pair) for pair in ((self.X, X), (self.F, F), (self.G, G)))
        self._survive(X, F, G)
        self.is_initialized = True
        self._post_advance()

    @property
    def opt(self):
        """pymoo's optimum (a one-design Population), built when asked for: the loop itself never needs it."""
        if self._opt is None and getattr(self, "X", None) is not None:
            self._opt = Population.new(X=self.X[:1], F=self.F[:1, None], G=self.G[:1])
        return self._opt

    @opt.setter
    def opt(self, value) -> None:
        self._opt = value

    @property
    def best_feasible(self) -> float:
        """J of the best design if it is feasible, else inf (what StallTermination follows)."""
        return float(self.F[0]) if self.CV[0] <= 0 else math.inf

    def _set_optimum(self) -> None:
        self._opt = None  # rebuilt from the sorted population on the next access

    def _post_advance(self) -> None:
        self._set_optimum()
        self.best_history.append(self.best_feasible)
        self.violation_history.append(float(self.CV[0]))
        self.termination.update(self)
        self.callback(self)
        self.n_iter += 1
        if (
            self.checkpoint is not None
            and (self.n_iter - 1) % self.checkpoint_every == 0
            and not self.termination.has_terminated()
        ):
            self._save_checkpoint()

    def result(self):
        """pymoo's Result, with the final population as a pymoo Population."""
        self.pop = Population.new(X=self.X, F=self.F[:, None], G=self.G)
        return super().result()

    # -- the generation --------------------------------------------------------------------------------

    def _evaluate(self, X):
        self.n_evaluations += X.shape[0]
        self.evaluator.n_eval = self.n_evaluations
        if isinstance(self.problem, DesignProblem):  # the arrays directly, without pymoo's wrapping
            return self.problem.objective_and_margins(X)
        out = self.problem.evaluate(X, return_values_of=["F", "G"], return_as_dictionary=True)
        return out["F"][:, 0], out["G"]

    def _sample(self) -> np.ndarray:
        lower, upper = self.problem.xl, self.problem.xu
        return lower + (upper - lower) * self.random_state.random((self.settings.population, self.problem.n_var))

    def _offspring(self) -> np.ndarray:
        s, rng = self.settings, self.random_state
        n, n_var = self.X.shape
        lower, upper = self.problem.xl, self.problem.xu
        matings = (s.population + 1) // 2
        # The population is sorted best first (feasibility first, then J), so a binary tournament
        # is the smaller of two random ranks.
        parents = np.minimum(rng.integers(0, n, (2, matings)), rng.integers(0, n, (2, matings)))
        pairs = self.X[parents]  # (2, matings, n_var)
        children = sbx(pairs, lower, upper, s.crossover_eta, rng)
        copied = rng.random(matings) >= s.crossover_probability
        children[:, copied] = pairs[:, copied]
        children = children.reshape(-1, n_var)[: s.population]
        free = int(np.count_nonzero(upper > lower))
        prob = s.mutation_probability if s.mutation_probability is not None else min(0.5, 1.0 / max(free, 1))
        return polynomial_mutation(children, lower, upper, s.mutation_eta, prob, rng)

    def _survive(self, X, F, G) -> None:
        unique = first_occurrences(X)
        CV = _violation(G)
        # Rank: unique designs first, then feasibility first (CV), then J; stable for reproducibility.
        order = np.lexsort((F, CV, ~unique))[: self.settings.population]
        self.X, self.F, self.G, self.CV = X[order], F[order], G[order], CV[order]


class StallTermination(Termination):
    """Stop when the best feasible J changed by less than ``ftol`` over the last ``period`` generations.

    At generation g (counting the initial population as 1) the search stops when g > period and
    best(g - period) - best(g) < ftol, best(g) being the lowest feasible J of ``algorithm.opt``. It does
    not stop before a feasible design exists. Works with any pymoo algorithm that sets ``opt``.

    Args:
        ftol: Absolute tolerance on J.
        period: Stall window, generations.
    """

    def __init__(self, ftol: float = 1e-8, period: int = 600):
        super().__init__()
        self.ftol = float(ftol)
        self.period = int(period)
        self.history: list[float] = []
        self.stalled_for = 0
        self._anchor = (0, math.inf)

    def _update(self, algorithm) -> float:
        best = getattr(algorithm, "best_feasible", None)
        if best is None:  # any pymoo algorithm: its optimum
            opt = algorithm.opt
            feasible = np.asarray(opt.get("feas"), dtype=bool).ravel()
            values = np.asarray(opt.get("F"), dtype=float)[:, 0][feasible]
            best = float(values.min()) if values.size else math.inf
        self.history.append(best)
        index = len(self.history) - 1
        if not math.isfinite(best):
            self.stalled_for = 0
            return 0.0
        # For display: generations since the best last improved by at least ftol.
        if not self._anchor[1] - best < self.ftol:
            self._anchor = (index, best)
        self.stalled_for = index - self._anchor[0]
        if index >= self.period and self.history[index - self.period] - best < self.ftol:
            return 1.0
        return min(self.stalled_for / self.period, 0.999)


def make_termination(settings: GASettings) -> Termination:
    """Stop at ``settings.generations`` or after ``settings.stall_generations`` stalled generations."""
    return TerminateIfAny(
        MaximumGenerationTermination(settings.generations), StallTermination(settings.ftol, settings.stall_generations)
    )


class _Progress(Callback):
    """Feeds a tqdm bar after each generation."""

    def __init__(self, bar):
        super().__init__()
        self.bar = bar

    def notify(self, algorithm):
        best = algorithm.best_history[-1]
        stall = algorithm.termination.criteria[1]
        self.bar.update(algorithm.n_gen - self.bar.n)
        self.bar.set_postfix_str(
            f"J={best:.6g} stall={stall.stalled_for}"
            if math.isfinite(best)
            else f"CV={algorithm.violation_history[-1]:.3g}",
            refresh=False,
        )


def checkpoint_fingerprint(problem: Problem, weights, settings: GASettings, seed: int) -> str:
    """Identifies a GA run; a checkpoint is resumed only into a run with the same fingerprint."""
    weights = problem.weights_for(weights)
    text = json.dumps(
        json_ready(
            {
                "problem": problem.to_dict(),
                "weights": weights.as_tuple(),
                "settings": settings.to_dict(),
                "seed": int(seed),
            }
        ),
        sort_keys=True,
    )
    return hashlib.sha256(text.encode()).hexdigest()


def run_ga(
    problem: Problem,
    *,
    weights=None,
    settings: GASettings | None = None,
    seed: int = 0,
    evaluator: BatchEvaluator | None = None,
    progress: bool = False,
    description: str = "GA",
    checkpoint=None,
    checkpoint_every: int = 100,
) -> GAResult:
    """Run the genetic search on ``problem``.

    Args:
        problem: The design problem (bounds: the search box; fixed parameters have lower == upper).
        weights: (w_T, w_I, w_M) or :class:`Weights` (default: the problem's).
        settings: GA settings (default: the paper's).
        seed: Seed of the random generator; the same seed gives the same result.
        evaluator: A batch evaluator of ``problem`` to reuse (default: a new one with one thread).
        progress: Show a tqdm progress bar over generations.
        description: Label of the progress bar.
        checkpoint: Optional file: the GA state is saved there every ``checkpoint_every`` generations,
            a matching checkpoint found there is resumed (same result as an uninterrupted run), and the
            file is removed when the search ends.
        checkpoint_every: Generations between checkpoints.
    """
    settings = GASettings() if settings is None else settings
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f"seed must be a non-negative integer, got {seed!r}", key="seed", value=seed)
    pymoo_problem = DesignProblem(problem, evaluator, weights)
    fingerprint = checkpoint_fingerprint(problem, pymoo_problem.weights, settings, seed) if checkpoint else ""
    bar = None
    callback = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=settings.generations, desc=description, unit="gen", leave=False, mininterval=0.5)
        callback = _Progress(bar)
    algorithm = ArrayGA(
        settings, callback=callback, checkpoint=checkpoint, checkpoint_every=checkpoint_every, fingerprint=fingerprint
    )
    start = time.perf_counter()
    try:
        minimize(
            pymoo_problem,
            algorithm,
            make_termination(settings),
            seed=int(seed),
            copy_algorithm=False,
            copy_termination=False,
        )
    finally:
        if bar is not None:
            bar.close()
    seconds = time.perf_counter() - start
    if checkpoint is not None:
        Path(checkpoint).unlink(missing_ok=True)
    x = np.clip(algorithm.X[0].copy(), *problem.bounds.as_arrays())
    stall = algorithm.termination.criteria[1]
    stopped_by = "stall" if stall.has_terminated() else "max_generations"
    return GAResult(
        design=Design.from_array(x),
        x=x,
        J=float(algorithm.F[0]),
        violation=float(algorithm.CV[0]),
        feasible=bool(algorithm.CV[0] <= 0),
        generations=int(algorithm.n_gen - 1),
        evaluations=int(algorithm.n_evaluations),
        stopped_by=stopped_by,
        best_history=np.array(algorithm.best_history),
        violation_history=np.array(algorithm.violation_history),
        population=algorithm.X.copy(),
        population_J=algorithm.F.copy(),
        population_violation=algorithm.CV.copy(),
        seed=int(seed),
        settings=settings,
        weights=pymoo_problem.weights,
        seconds=seconds,
    )
