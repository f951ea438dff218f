"""Evaluate designs: one design in full detail, or whole populations through compiled code."""

from __future__ import annotations

import functools
import hashlib
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import DesignError
from ._codegen import compile_function
from .design import N_PARAMETERS, Design, validate_design_array
from .objective import CONSTRAINT_NAMES, METRIC_NAMES, SAMPLE_OUTPUTS, design_metrics
from .problem import PROBLEM_PARAMETER_NAMES, Problem
from .target import Workspace

__all__ = ["Evaluation", "BatchResult", "BatchEvaluator", "design_function", "evaluate"]


@functools.cache
def design_function(workspace: Workspace, with_samples: bool = False) -> ca.Function:
    """The design-level CasADi function of (x[11], weights[3], params, free_length_offset) on ``workspace``.

    Outputs ``metrics`` (METRIC_NAMES) and ``margins`` (CONSTRAINT_NAMES), plus the per-sample matrix
    (SAMPLE_OUTPUTS x N) when ``with_samples``. The lean version (no samples) has its common
    subexpressions eliminated, which hoists every per-design constant out of the per-sample work.
    """
    x = ca.SX.sym("x", N_PARAMETERS)
    weights = ca.SX.sym("weights", 3)
    params = ca.SX.sym("params", len(PROBLEM_PARAMETER_NAMES))
    offset = ca.SX.sym("free_length_offset")
    metrics, margins, per_sample = design_metrics(
        x, weights, params, workspace.flexions(), full=with_samples, free_length_offset=offset
    )
    outputs, names = [metrics, margins], ["metrics", "margins"]
    if with_samples:
        outputs.append(per_sample)
        names.append("samples")
    else:
        outputs = list(ca.cse(outputs))
    tag = hashlib.sha1(repr(workspace).encode()).hexdigest()[:8]
    suffix = "_full" if with_samples else ""
    return ca.Function(
        f"cfb_design_{tag}{suffix}",
        [x, weights, params, offset],
        outputs,
        ["x", "weights", "params", "free_length_offset"],
        names,
    )


@dataclass(frozen=True)
class Evaluation:
    """Everything the model says about one design on one problem.

    Attributes:
        design: The design.
        J, J_T, J_I, J_M: Objective and its terms (dimensionless).
        E_T: Torque RMSE, N mm.
        I_mean: Mean equivalent inertia about O, g mm^2.
        M: Total mass, g.
        d_G: Mean centre-of-mass offset, mm.
        l0: Installed spring length, mm.
        violation: Sum of positive margins.
        feasible: All margins <= 0.
        penalized: J plus the infeasibility penalty.
        margins: {constraint name: margin} (<= 0 feasible).
        flexion: Workspace samples, rad (N,).
        samples: {SAMPLE_OUTPUTS name: array (N,)} (torque N mm, stiffness N mm/rad, lengths mm, ...).
        target_torque: tau_ref at the samples, N mm.
    """

    design: Design
    J: float
    J_T: float
    J_I: float
    J_M: float
    E_T: float
    I_mean: float
    M: float
    d_G: float
    l0: float
    violation: float
    feasible: bool
    penalized: float
    margins: dict
    flexion: np.ndarray
    samples: dict
    target_torque: np.ndarray

    @property
    def torque(self) -> np.ndarray:
        """tau_B at the samples, N mm."""
        return self.samples["torque"]

    def metrics(self) -> dict:
        """Scalar metrics as a JSON-ready dict."""
        return {
            name: (bool(getattr(self, name)) if name == "feasible" else float(getattr(self, name)))
            for name in METRIC_NAMES
        }


def evaluate(design, problem: Problem | None = None, *, free_length_offset: float = 0.0) -> Evaluation:
    """Evaluate one design (Design or array of 11) on ``problem`` (default: the paper problem).

    ``free_length_offset`` is delta = spring free length - installed length l0, mm (MODEL.md s. 14;
    0: free at installation). Uses CasADi's virtual machine on the same graph as the batch evaluator.
    """
    offset = _offsets(free_length_offset, 1)
    problem = Problem() if problem is None else problem
    if not isinstance(design, Design):
        design = Design.from_array(design)
    function = design_function(problem.workspace, with_samples=True)
    metrics, margins, per_sample = function(
        design.to_array(), problem.weights.as_tuple(), problem.parameters(), float(offset[0])
    )
    metrics = np.asarray(metrics).ravel()
    margins = np.asarray(margins).ravel()
    per_sample = np.asarray(per_sample)
    values = dict(zip(METRIC_NAMES, metrics.tolist()))
    values["feasible"] = bool(values["feasible"])
    flexion = problem.workspace.flexions()
    return Evaluation(
        design=design,
        **values,
        margins=dict(zip(CONSTRAINT_NAMES, margins.tolist())),
        flexion=flexion,
        samples={name: per_sample[i].copy() for i, name in enumerate(SAMPLE_OUTPUTS)},
        target_torque=problem.target.torque(flexion),
    )


@dataclass(frozen=True)
class BatchResult:
    """Metrics of a population; every array has one row per design.

    Attributes:
        metrics: (n, len(METRIC_NAMES)) array, columns METRIC_NAMES.
        margins: (n, len(CONSTRAINT_NAMES)) array, columns CONSTRAINT_NAMES.
    """

    metrics: np.ndarray
    margins: np.ndarray

    def __getitem__(self, name: str) -> np.ndarray:
        """A metric (``"J"``, ``"E_T"``, ...) or margin (``"grashof"``, ...) column by name."""
        if name in METRIC_NAMES:
            column = self.metrics[:, METRIC_NAMES.index(name)]
            return column.astype(bool) if name == "feasible" else column
        if name in CONSTRAINT_NAMES:
            return self.margins[:, CONSTRAINT_NAMES.index(name)]
        raise KeyError(f"unknown metric '{name}'; known: {', '.join(METRIC_NAMES + CONSTRAINT_NAMES)}")

    def __len__(self) -> int:
        return self.metrics.shape[0]


def _offsets(values, n: int) -> np.ndarray:
    """Free-length offsets for the batch driver: shape (1,) shared by all rows or (n, 1), float64, mm."""
    if values is None:
        return np.zeros(1)
    try:
        array = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DesignError(
            f"free_length_offset must be numbers (mm): {exc}", parameter="free_length_offset", value=values
        ) from exc
    if array.ndim == 0:
        array = array.reshape(1)
    elif array.shape == (n,):
        array = np.ascontiguousarray(array.reshape(n, 1))
    else:
        raise DesignError(
            f"free_length_offset must be one number or one per row ({n}), got shape {array.shape}",
            parameter="free_length_offset",
            value=array.shape,
            allowed=f"a number or shape ({n},)",
        )
    bad = ~np.isfinite(array.ravel())
    if bad.any():
        raise DesignError(
            f"free_length_offset must be finite, got {array.ravel()[bad][0]}",
            parameter="free_length_offset",
            value=float(array.ravel()[bad][0]),
            allowed="finite number of mm",
        )
    return array


class BatchEvaluator:
    """Evaluates (n, 11) populations with one compiled CasADi function applied to every row.

    The compiled library's batch driver runs in ``threads`` worker threads (ctypes releases the GIL),
    each on a contiguous block of rows. Without a compiler, CasADi's virtual machine is mapped over
    the rows instead (same graph, slower).

    Args:
        problem: The design problem (default: the paper problem).
        compiled: Compile to C with the system compiler (cached); False uses CasADi's VM.
        threads: Worker threads (default: the number of cores).
    """

    def __init__(self, problem: Problem | None = None, *, compiled: bool = True, threads: int | None = None):
        self.problem = Problem() if problem is None else problem
        self.threads = max(1, int(threads if threads is not None else (os.cpu_count() or 1)))
        base = design_function(self.problem.workspace)
        self._compiled = compile_function(base) if compiled else None
        self.function = base if self._compiled is None else self._compiled.function
        self._params = np.ascontiguousarray(self.problem.parameters())
        self._weights = np.array(self.problem.weights.as_tuple())
        self._maps: dict[int, ca.Function] = {}
        self._pool = ThreadPoolExecutor(self.threads - 1) if self.threads > 1 and self._compiled else None

    @property
    def is_compiled(self) -> bool:
        """True when the compiled C code is used (False: CasADi's virtual machine)."""
        return self._compiled is not None

    def _run_compiled(self, rows, weights, offsets, metrics, margins):
        n = rows.shape[0]
        if self._pool is None or n < 2 * self.threads:
            self._compiled.batch([rows, weights, self._params, offsets], [metrics, margins])
            return
        edges = np.linspace(0, n, self.threads + 1).astype(int)
        blocks = [
            (
                [rows[a:b], weights, self._params, offsets if offsets.ndim == 1 else offsets[a:b]],
                [metrics[a:b], margins[a:b]],
            )
            for a, b in zip(edges[:-1], edges[1:])
        ]
        jobs = [self._pool.submit(self._compiled.batch, *block) for block in blocks[1:]]
        self._compiled.batch(*blocks[0])  # the calling thread takes the first block
        for job in jobs:
            job.result()

    def _run_vm(self, rows, weights, offsets):
        n = rows.shape[0]
        if n not in self._maps:
            parallel = self.threads > 1 and n > 1
            self._maps[n] = (
                self.function.map(n, "thread", min(self.threads, n)) if parallel else self.function.map(n, "serial")
            )
        offsets = np.broadcast_to(offsets.ravel(), (n,)).reshape(1, n)
        metrics, margins = self._maps[n](rows.T, weights, self._params, offsets)
        return np.asarray(metrics).T.copy(), np.asarray(margins).T.copy()

    def evaluate(self, population, weights=None, *, free_length_offsets=None, check_bounds: bool = True) -> BatchResult:
        """Evaluate a population.

        Args:
            population: (n, 11) or (11,) designs, units of the design vector.
            weights: Optional (w_T, w_I, w_M) overriding the problem's weights.
            free_length_offsets: delta per row (n,) or one number for all, mm: spring free length minus
                installed length l0 (MODEL.md s. 14); default 0 (free at installation).
            check_bounds: Reject rows outside the problem's bounds with a DesignError.
        """
        rows = validate_design_array(population, self.problem.bounds if check_bounds else None)
        rows = np.ascontiguousarray(np.atleast_2d(rows), dtype=float)
        w = self._weights if weights is None else np.ascontiguousarray(weights, dtype=float)
        n = rows.shape[0]
        offsets = _offsets(free_length_offsets, n)
        if n == 0:
            return BatchResult(np.zeros((0, len(METRIC_NAMES))), np.zeros((0, len(CONSTRAINT_NAMES))))
        if self._compiled is None:
            return BatchResult(*self._run_vm(rows, w, offsets))
        metrics = np.empty((n, len(METRIC_NAMES)))
        margins = np.empty((n, len(CONSTRAINT_NAMES)))
        self._run_compiled(rows, w, offsets, metrics, margins)
        return BatchResult(metrics, margins)

    def close(self) -> None:
        """Stop the worker threads."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
