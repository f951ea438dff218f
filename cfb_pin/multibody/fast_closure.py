"""Compiled Newton loop closure (SI): the reference Newton method of a LoopClosure in one compiled call.

:class:`CompiledClosure` has the ``solve_closure`` and ``sweep_flexion`` of a
:class:`cfb_pin.multibody.closure.LoopClosure` and returns the same
:class:`~cfb_pin.multibody.closure.ClosureSolution`. One compiled call
(:mod:`cfb_pin.multibody.compiled` builds and caches the libraries) runs up to
:data:`~cfb_pin.multibody.compiled.CLOSURE_ITERATIONS` iterations of the reference algorithm: the active loop
rows of :class:`~cfb_pin.multibody.symbolic.SymbolicMechanism` stacked with the held rows, the minimum-norm
step A^T (A A^T)^-1 b, halved (at most :data:`~cfb_pin.multibody.compiled.LINE_SEARCH` lengths) until the
residual decreases. Where that is not enough (a longer line search, more iterations) the reference method
runs from the seed, so the result is always the reference algorithm's. Unlike the reference, a solve does not
update the closure's Pinocchio data.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import casadi as ca
import numpy as np

from .closure import ClosureSolution, LoopClosure
from .compiled import _LIBRARIES, CLOSURE_ITERATIONS, LINE_SEARCH, _Bound, _compile, _digest, _solve_spd
from .symbolic import SymbolicMechanism, model_numbers, parameter_values, supported, topology

__all__ = ["SWEEP_CHUNK", "CompiledClosure"]

#: Solves of a flexion sweep per compiled call.
SWEEP_CHUNK = 50


def _pieces(m: SymbolicMechanism, k: int):
    """SX functions: (q, W, targets, p) -> (size, minimum-norm step) and (q, W, targets, p) -> size."""
    W = ca.SX.sym("W", k, m.nv)
    targets = ca.SX.sym("targets", k)
    stacked = ca.vertcat(m.residual(), W @ m.q - targets)
    size = ca.mmax(ca.fabs(stacked))
    A = ca.vertcat(m.jacobian(), W)
    step = -A.T @ _solve_spd(A @ A.T, stacked)
    newton = ca.Function("newton", [m.q, W, targets, m.p], [size, step])
    return newton, ca.Function("size", [m.q, W, targets, m.p], [size])


def _iteration(m: SymbolicMechanism, k: int) -> ca.Function:
    """One Newton iteration with line search: (state, W, targets, [tol, cap], p) -> (state, [before, accepted, after]).

    state = [q, size at q (inf at the seed), iterations, stalled]; W (k, nv) are the held rows, ``targets``
    their values. Evaluated lazily (CasADi switches): a converged state costs nothing, a trial length only
    when the longer ones did not decrease the residual.
    """
    newton, size_at = _pieces(m, k)
    nv = m.nv
    state = ca.MX.sym("state", nv + 3)
    W, targets = ca.MX.sym("W", k, nv), ca.MX.sym("targets", k)
    control, p = ca.MX.sym("control", 2), ca.MX.sym("p", m.p.numel())
    q, iterations, stalled = state[:nv], state[nv + 1], state[nv + 2]
    size, step = newton(q, W, targets, p)

    def search(j):
        if j == LINE_SEARCH:
            return ca.vertcat(q, size, 0)
        trial = q + 0.5**j * step
        trial_size = size_at(trial, W, targets, p)
        return ca.if_else(trial_size < size, ca.vertcat(trial, trial_size, 1), search(j + 1), True)

    moved = ca.if_else(size > control[0], search(0), ca.vertcat(q, size, 2), True)
    found = moved[nv + 1]
    accepted = found == 1
    branch = ca.vertcat(moved[:nv], moved[nv], iterations + accepted, ca.if_else(found == 0, 1, stalled))
    branch = ca.vertcat(branch, size, accepted, moved[nv])
    proceed = ca.logic_and(ca.logic_and(state[nv] > control[0], iterations < control[1]), stalled == 0)
    skipped = ca.vertcat(state, state[nv], 0, state[nv])
    out = ca.if_else(proceed, branch, skipped, True)
    out = ca.densify(out)
    return ca.Function("iteration", [state, W, targets, control, p], [out[: nv + 3], out[nv + 3 :]])


def _solver(m: SymbolicMechanism, k: int, name: str) -> ca.Function:
    """(q0, W, targets, control, p) -> (final state, per-iteration [before, accepted, after], [loop, fixed] sizes)."""
    run = _iteration(m, k).mapaccum("iterations", CLOSURE_ITERATIONS)
    nv, n = m.nv, CLOSURE_ITERATIONS
    q0 = ca.MX.sym("q0", nv)
    W = ca.MX.sym("W", k, nv)
    targets = ca.MX.sym("targets", k)
    control = ca.MX.sym("control", 2)
    p = ca.MX.sym("p", m.p.numel())
    start = ca.vertcat(q0, ca.inf, 0, 0)
    states, log = run(start, ca.repmat(W, 1, n), ca.repmat(targets, 1, n), ca.repmat(control, 1, n), ca.repmat(p, 1, n))
    final = states[:, -1]
    fixed_rows = ca.SX.sym("W", k, nv)
    fixed_targets = ca.SX.sym("targets", k)
    sizes = ca.Function(
        "sizes",
        [m.q, fixed_rows, fixed_targets, m.p],
        [ca.vertcat(ca.mmax(ca.fabs(m.residual(all_rows=True))), ca.mmax(ca.fabs(fixed_rows @ m.q - fixed_targets)))],
    )
    outputs = [final, log, sizes(final[:nv], W, targets, p)]
    return ca.Function(name, [q0, W, targets, control, p], [ca.densify(x) for x in outputs])  # dense rows


def _sweeper(m: SymbolicMechanism, name: str) -> ca.Function:
    """(seed, targets (1, SWEEP_CHUNK), flexion row W, control, p) -> output blocks; each solve seeds the next."""
    nv = m.nv
    solver = _solver(m, 1, "solve")
    seed, target = ca.MX.sym("seed", nv), ca.MX.sym("target", 1)
    W, control, p = ca.MX.sym("W", 1, nv), ca.MX.sym("control", 2), ca.MX.sym("p", m.p.numel())
    final, log, sizes = solver(seed, W, target, control, p)
    sample = ca.Function("sample", [seed, target, W, control, p], [final[:nv], ca.vertcat(final, ca.vec(log), sizes)])
    run = sample.mapaccum("samples", SWEEP_CHUNK)
    q0, targets = ca.MX.sym("q0", nv), ca.MX.sym("targets", 1, SWEEP_CHUNK)
    n = SWEEP_CHUNK
    _, blocks = run(q0, targets, ca.repmat(W, 1, n), ca.repmat(control, 1, n), ca.repmat(p, 1, n))
    return ca.Function(name, [q0, targets, W, control, p], [ca.densify(blocks)])


class CompiledClosure:
    """The Newton closure of a :class:`~cfb_pin.multibody.closure.LoopClosure`, compiled (see the module docstring).

    Args:
        closure: The reference closure (its model, loops and four-bars).

    Attributes:
        closure: The reference closure (also the fallback).
        available: False where nothing compiles or a joint has no symbolic form: every solve is the reference's.

    An instance holds its call buffers: use one per thread.
    """

    def __init__(self, closure: LoopClosure):
        self.closure = closure
        self.available = supported(closure.model)
        self._numbers = model_numbers(closure) if self.available else None
        self.parameters = parameter_values(self._numbers) if self.available else None
        self._held: dict = {}

    def _library(self, k: int):
        key = ("closure", topology(self.closure, self._numbers), k, CLOSURE_ITERATIONS, LINE_SEARCH)
        if key not in _LIBRARIES:
            name = f"cfb_closure_{_digest(*key)}"
            _LIBRARIES[key] = _compile(name, _solver(SymbolicMechanism(self.closure, self._numbers), k, name))
        return _LIBRARIES[key]

    def _rows(self, fixed, flexions):
        key = (tuple(fixed or {}), tuple(flexions or {}))
        if key not in self._held:
            rows, _, held = self.closure._held_rows(fixed, flexions)
            k, nv, n = rows.shape[0], self.closure.model.nv, CLOSURE_ITERATIONS
            library = self._library(k) if self.available else None
            if library is not None:
                library = _Bound(library, (nv, k * nv, k, 2, self.parameters.size), (nv + 3, 3 * n, 2))
                library.inputs[1][:] = rows.T.reshape(-1)  # column-major (k, nv)
                library.inputs[4][:] = self.parameters
            self._held[key] = (held, library)
        return self._held[key]

    def solve_closure(
        self,
        q0=None,
        *,
        fixed: Mapping[str, float] | None = None,
        flexions: Mapping | None = None,
        tolerance: float = 1e-13,
        max_iterations: int = 50,
        raise_on_failure: bool = True,
    ) -> ClosureSolution:
        """:meth:`cfb_pin.multibody.closure.LoopClosure.solve_closure` (same arguments, result and errors)."""
        options = {"tolerance": tolerance, "max_iterations": max_iterations, "raise_on_failure": raise_on_failure}
        held, library = self._rows(fixed, flexions)
        if library is None:
            return self.closure.solve_closure(q0, fixed=fixed, flexions=flexions, **options)
        seed, _, goal, control, _ = library.inputs
        seed[:] = self.closure.configuration(q0)
        goal[:] = (*(fixed or {}).values(), *(flexions or {}).values())
        seed[held] = goal[: len(held)]
        control[0], control[1] = tolerance, min(max_iterations, CLOSURE_ITERATIONS)
        library()
        solution = self._result(np.concatenate(library.outputs), goal, fixed, flexions, options)
        return (
            self.closure.solve_closure(q0, fixed=fixed, flexions=flexions, **options) if solution is None else solution
        )

    def _result(self, block: np.ndarray, goal, fixed, flexions, options) -> ClosureSolution | None:
        """The solution from a solver output block [final state, log, sizes], or None: the reference must solve."""
        nv, n = self.closure.model.nv, CLOSURE_ITERATIONS
        tolerance = options["tolerance"]
        size, iterations, stalled = block[nv : nv + 3].tolist()
        loop_size, fixed_size = block[nv + 3 + 3 * n :].tolist()
        if stalled != 0 or (size > tolerance and iterations < options["max_iterations"]):
            return None
        if not math.isfinite(block[: nv + 3].sum()):
            return None
        log = block[nv + 3 : nv + 3 + 3 * n].reshape(n, 3)
        history = (float(log[0, 0]), *log[log[:, 1] == 1, 2].tolist())
        q = block[:nv].copy()
        if not (loop_size <= tolerance and fixed_size <= tolerance):
            self.closure.update(q)  # the reference's verdict and error on an unconverged solve
            extra = self.closure._held_rows(fixed, flexions)[0] @ q - goal
            return self.closure._solution(
                q, extra, int(iterations), list(history), tolerance, options["raise_on_failure"]
            )
        return ClosureSolution(q, loop_size, fixed_size, int(iterations), True, history)

    def _sweep_library(self, loop):
        key = ("sweep", loop)
        if key not in self._held:
            rows = self.closure._held_rows(None, {loop: 0.0})[0]
            nv, library = self.closure.model.nv, None
            if self.available:
                key_lib = ("sweep", topology(self.closure, self._numbers), CLOSURE_ITERATIONS, LINE_SEARCH, SWEEP_CHUNK)
                if key_lib not in _LIBRARIES:
                    name = f"cfb_sweep_{_digest(*key_lib)}"
                    _LIBRARIES[key_lib] = _compile(name, _sweeper(SymbolicMechanism(self.closure, self._numbers), name))
            if self.available and _LIBRARIES[key_lib] is not None:
                block = nv + 5 + 3 * CLOSURE_ITERATIONS
                library = _Bound(
                    _LIBRARIES[key_lib], (nv, SWEEP_CHUNK, nv, 2, self.parameters.size), (block * SWEEP_CHUNK,)
                )
                library.inputs[2][:] = rows.reshape(-1)
                library.inputs[4][:] = self.parameters
            self._held[key] = library
        return self._held[key]

    def sweep_flexion(
        self,
        flexions: Sequence[float],
        q0=None,
        loop: str | int = 0,
        *,
        tolerance: float = 1e-13,
        max_iterations: int = 50,
        raise_on_failure: bool = True,
    ) -> list:
        """:meth:`cfb_pin.multibody.closure.LoopClosure.sweep_flexion`: :data:`SWEEP_CHUNK` solves per compiled call.

        Each solve is seeded by the previous solution, as in the reference; a solve the compiled iterations
        do not finish is the reference's, and the sweep goes on from its solution.
        """
        options = {"tolerance": tolerance, "max_iterations": max_iterations, "raise_on_failure": raise_on_failure}
        library = self._sweep_library(loop)
        angles = [float(angle) for angle in flexions]
        if library is None:
            return self.closure.sweep_flexion(angles, q0, loop, **options)
        seed, targets, _, control, _ = library.inputs
        control[0], control[1] = tolerance, min(max_iterations, CLOSURE_ITERATIONS)
        solutions, start, q = [], 0, self.closure.configuration(q0)
        while start < len(angles):
            chunk = angles[start : start + SWEEP_CHUNK]
            seed[:], targets[:] = q, chunk + chunk[-1:] * (SWEEP_CHUNK - len(chunk))
            library()
            blocks = library.outputs[0].reshape(SWEEP_CHUNK, -1)
            for block, angle in zip(blocks, chunk):
                solution = self._result(block, np.array([angle]), None, {loop: angle}, options)
                start += 1
                if solution is None:  # the reference solves this one; the next chunk starts from its solution
                    solution = self.closure.solve_closure(q, flexions={loop: angle}, **options)
                    solutions.append(solution)
                    q = solution.q
                    break
                solutions.append(solution)
                q = solution.q
        return solutions
