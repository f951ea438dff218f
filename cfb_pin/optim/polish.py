"""Local polishing of GA designs with IPOPT through CasADi: exact derivatives, every condition smooth.

The NLP is the same J as the GA (:func:`cfb_pin.model.objective.design_metrics`) in variables scaled to the
unit box, z = (x - lower) / (upper - lower), with exact gradients and Hessians from the symbolic
model. Every feasibility condition of MODEL.md s. 8 is a smooth inequality ``g <= 0``; a condition that
holds at every sample is one row per sample instead of the evaluator's max over samples (see
:data:`SMOOTH_CONSTRAINT_GROUPS`). A polished design is kept only if it is feasible (largest row
<= ``feasibility_tolerance`` and the evaluator's margins all <= 0) and its J is no worse than the GA's.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..model.design import N_PARAMETERS, Design
from ..model.evaluator import BatchEvaluator
from ..model.geometry import installation, pose, unpack
from ..model.mass_properties import gear_hole_margin
from ..model.objective import CONSTRAINT_NAMES, LEAN_SAMPLE_OUTPUTS, METRIC_NAMES, design_metrics
from ..model.problem import PROBLEM_PARAMETER_NAMES, Problem
from ..model.problem import problem_parameter as _param
from ..model.target import Workspace
from .settings import PolishSettings

__all__ = [
    "SMOOTH_CONSTRAINT_GROUPS",
    "PolishSettings",
    "PolishAttempt",
    "PolishResult",
    "NLP_METRICS",
    "smooth_constraints",
    "bounded_nlp",
    "polish",
]

#: Which evaluator margin (CONSTRAINT_NAMES) each group of smooth rows refines, in row order.
#: Per-sample groups have one row per workspace sample.
SMOOTH_CONSTRAINT_GROUPS = (
    ("shortest_link", "l1 - l2, l1 - l3, l1 - l4 (mm)", 3),
    ("grashof", "l1 + l4 - l2 - l3 (mm)", 1),
    ("spring_length", "(l0 - nominal) - deviation and (nominal - l0) - deviation (mm)", 2),
    ("installation_closure", "-discriminant of Q0", 1),
    ("installation_crossed", "the two segment-crossing tests at dtheta = 0", 2),
    ("closure", "-discriminant_j, per sample", "N"),
    ("crossed", "crossing_eq_j and crossing_op_j, per sample", "2N"),
    ("dead_point_input", "sin^2(20 deg) - sin_input_j^2, per sample", "N"),
    ("dead_point_coupler", "sin^2(20 deg) - sin_coupler_j^2, per sample", "N"),
    ("gear_hole", "r_h / r_p - 0.8", 1),
    ("torque_band", "tau_B_j - tau_ref_j - B and tau_ref_j - tau_B_j - B (N mm), per sample; only with a band", "2N"),
)


def smooth_constraints(x, params, per_sample, reference=None):
    """Every feasibility condition as smooth rows ``g <= 0`` (CasADi), grouped as SMOOTH_CONSTRAINT_GROUPS.

    Args:
        x: Design vector (SX 11x1).
        params: Problem parameters (order of PROBLEM_PARAMETER_NAMES).
        per_sample: The (LEAN_SAMPLE_OUTPUTS x N) matrix returned by ``design_metrics(..., full=False)``.
        reference: tau_ref at the samples (N mm, SX N x 1) when the problem has a torque band: adds the
            band's 2N rows; None leaves them out (no band: its margin is -inf).

    Returns:
        (g, groups): the column of rows, and for each row the index of the evaluator margin it refines
        (the evaluator's margin is the max of its rows, or of their pair for ``crossed``).
    """
    p = unpack(x)
    install = installation(x)
    installed = pose(0, x, install)
    row = {name: per_sample[i, :].T for i, name in enumerate(LEAN_SAMPLE_OUTPUTS)}
    samples = per_sample.shape[1]
    nominal, deviation = _param(params, "spring_length"), _param(params, "spring_deviation")
    sin2 = _param(params, "sin2_dead_point")
    blocks = {
        "shortest_link": ca.vertcat(p.l1 - p.l2, p.l1 - p.l3, p.l1 - p.l4),
        "grashof": p.l1 + p.l4 - p.l2 - p.l3,
        "spring_length": ca.vertcat(
            install.spring_length - nominal - deviation, nominal - install.spring_length - deviation
        ),
        "installation_closure": -install.discriminant,
        "installation_crossed": ca.vertcat(*installed.crossing_margins),
        "closure": -row["discriminant"],
        "crossed": ca.vertcat(row["crossing_eq"], row["crossing_op"]),
        "dead_point_input": sin2 - row["sin_input"] ** 2,
        "dead_point_coupler": sin2 - row["sin_coupler"] ** 2,
        "gear_hole": gear_hole_margin(x),
    }
    sizes = {
        "closure": samples,
        "crossed": 2 * samples,
        "dead_point_input": samples,
        "dead_point_coupler": samples,
        "torque_band": 2 * samples,
    }
    if reference is not None:
        error, band = row["torque"] - reference, _param(params, "torque_band")
        blocks["torque_band"] = ca.vertcat(error - band, -error - band)
    names = [name for name, _, _ in SMOOTH_CONSTRAINT_GROUPS if name in blocks]
    counts = {name: count for name, _, count in SMOOTH_CONSTRAINT_GROUPS}
    groups = []
    for name in names:
        groups += [CONSTRAINT_NAMES.index(name)] * sizes.get(name, counts[name])
    return ca.vertcat(*[blocks[name] for name in names]), np.array(groups)


@dataclass(frozen=True)
class PolishAttempt:
    """One IPOPT run from one start.

    Attributes:
        start: Start design (11,).
        start_J: J of the start.
        start_violation: Evaluator violation of the start.
        x: IPOPT's final design (11,), clipped to the bounds.
        J: Its J (evaluator).
        status: IPOPT's return status (e.g. ``Solve_Succeeded``).
        success: IPOPT reported success.
        iterations: IPOPT iterations.
        max_constraint: Largest smooth row g at the end (<= 0 feasible).
        violation: Evaluator's total violation at the end.
        feasible: max_constraint <= feasibility_tolerance and the evaluator says feasible.
        seconds: Wall time of the solve, s.
        evaluations: IPOPT's calls of the NLP functions ({"f", "g", "grad_f", "jac_g", "hess_l"}).
    """

    start: np.ndarray
    start_J: float
    start_violation: float
    x: np.ndarray
    J: float
    status: str
    success: bool
    iterations: int
    max_constraint: float
    violation: float
    feasible: bool
    seconds: float
    evaluations: dict

    def to_dict(self) -> dict:
        """JSON-ready summary."""
        return {
            "start_J": self.start_J,
            "start_violation": self.start_violation,
            "J": self.J,
            "status": self.status,
            "success": self.success,
            "iterations": self.iterations,
            "max_constraint": self.max_constraint,
            "violation": self.violation,
            "feasible": self.feasible,
            "evaluations": dict(self.evaluations),
            "seconds": self.seconds,
        }


@dataclass(frozen=True)
class PolishResult:
    """Outcome of polishing: the kept design and every attempt.

    Attributes:
        design: The kept design: the best feasible polished design if it is no worse than the
            reference (the first start, the GA's best), else the reference itself.
        J: Its objective.
        violation: Its evaluator violation.
        accepted: True if a polished design was kept.
        reference_J: J of the reference (GA best).
        reference_violation: Violation of the reference.
        attempts: One :class:`PolishAttempt` per start.
        chosen: Index of the attempt kept (None when the reference was kept).
    """

    design: Design
    J: float
    violation: float
    accepted: bool
    reference_J: float
    reference_violation: float
    attempts: tuple
    chosen: int | None

    @property
    def status(self) -> str:
        """IPOPT's status of the kept attempt (or of the first attempt when none was kept)."""
        if not self.attempts:
            return "not_run"
        return self.attempts[self.chosen if self.chosen is not None else 0].status

    @property
    def max_constraint(self) -> float:
        """Largest smooth constraint row of the kept attempt (or the first attempt)."""
        if not self.attempts:
            return math.nan
        return self.attempts[self.chosen if self.chosen is not None else 0].max_constraint

    def to_dict(self) -> dict:
        """JSON-ready summary."""
        return {
            "accepted": self.accepted,
            "J": self.J,
            "violation": self.violation,
            "status": self.status,
            "max_constraint": self.max_constraint,
            "reference_J": self.reference_J,
            "reference_violation": self.reference_violation,
            "chosen": self.chosen,
            "attempts": [a.to_dict() for a in self.attempts],
        }


#: Metrics the bounded NLP (:func:`bounded_nlp`) minimizes or bounds, in the order of its ``c`` and ``b`` parameters.
NLP_METRICS = ("E_T", "I_mean", "M", "d_G")


@functools.lru_cache(maxsize=8)
def _nlp(
    workspace: Workspace, settings: PolishSettings, band: bool = False, minimax: bool = False, bounded: bool = False
):
    """IPOPT solver of one workspace; (weights, params, reference, lower bounds, box spans) are NLP parameters.

    With ``band`` the torque band's rows join the constraints. With ``minimax`` the torque term is an
    epigraph variable t >= |tau_B_j - tau_ref_j| / max|tau_ref| (2N more rows), the NLP's last variable,
    so the objective stays smooth; at the optimum t = e_max / max|tau_ref|, the GA's J_T.
    With ``bounded`` (not with ``minimax``) the objective is J(weights) + sum_k c_k m_k and the rows
    m_k / b_k - 1 <= 0 follow, m = NLP_METRICS, with (c, b) appended to the parameters; a bound row is
    switched off by its upper bound (+inf). Returns (solver, constraint rows of (z, params, reference,
    lower, span), smooth row groups, KKT function of (x, p, lam_g, lam_x) -> (stationarity, all rows)).
    """
    z = ca.SX.sym("z", N_PARAMETERS)
    weights = ca.SX.sym("weights", 3)
    params = ca.SX.sym("params", len(PROBLEM_PARAMETER_NAMES))
    reference = ca.SX.sym("reference", workspace.samples)
    lower = ca.SX.sym("lower", N_PARAMETERS)
    span = ca.SX.sym("span", N_PARAMETERS)
    x = lower + span * z
    metrics, _, per_sample = design_metrics(x, weights, params, reference, workspace.flexions(), full=False)
    g, groups = smooth_constraints(x, params, per_sample, reference if band else None)
    variables, objective, rows = z, metrics[METRIC_NAMES.index("J")], g
    p = [weights, params, reference, lower, span]
    if minimax:
        t = ca.SX.sym("t")
        error = (per_sample[LEAN_SAMPLE_OUTPUTS.index("torque"), :].T - reference) / ca.mmax(ca.fabs(reference))
        variables, rows = ca.vertcat(z, t), ca.vertcat(g, error - t, -error - t)
        objective = (
            weights[0] * t
            + weights[1] * metrics[METRIC_NAMES.index("J_I")]
            + weights[2] * metrics[METRIC_NAMES.index("J_M")]
        )
    elif bounded:
        c, b = ca.SX.sym("c", len(NLP_METRICS)), ca.SX.sym("b", len(NLP_METRICS))
        chosen = ca.vertcat(*[metrics[METRIC_NAMES.index(name)] for name in NLP_METRICS])
        objective, rows, p = objective + ca.dot(c, chosen), ca.vertcat(g, chosen / b - 1), p + [c, b]
    nlp = {"x": variables, "p": ca.vertcat(*p), "f": objective, "g": rows}
    options = {
        "print_time": False,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "ipopt.max_iter": settings.max_iterations,
        "ipopt.tol": settings.tolerance,
        "ipopt.acceptable_tol": 100 * settings.tolerance,
        "ipopt.constr_viol_tol": settings.constraint_tolerance,
        "ipopt.bound_relax_factor": 0.0,
        "ipopt.mu_strategy": "adaptive",
    }
    solver = ca.nlpsol("cfb_bounded" if bounded else "cfb_polish", "ipopt", nlp, options)
    constraints = ca.Function("cfb_polish_g", [z, params, reference, lower, span], [g])
    lam_g, lam_x = ca.SX.sym("lam_g", rows.shape[0]), ca.SX.sym("lam_x", variables.shape[0])
    stationarity = ca.gradient(objective, variables) + ca.jtimes(rows, variables, lam_g, True) + lam_x
    kkt = ca.Function("cfb_kkt", [variables, nlp["p"], lam_g, lam_x], [stationarity, rows])
    return solver, constraints, groups, kkt


def bounded_nlp(workspace: Workspace, settings: PolishSettings | None = None, band: bool = False):
    """The bounded variant of the polishing NLP (see :func:`_nlp`): (solver, constraints, groups, kkt).

    Built once per process and workspace; the epsilon-constraint refinement (:mod:`cfb_pin.optim.epsilon`)
    solves it with J's weights at zero, one metric in the objective and E_T (or another metric) bounded.
    ``band``: the problem has a torque band (its rows join the constraints).
    """
    return _nlp(workspace, PolishSettings() if settings is None else settings, band, False, True)


def _snap_to_bounds(z, settings, constraint_rows, evaluate_rows):
    """Put variables within ``bound_snap`` of a bound exactly on it, if that keeps feasibility and J.

    An interior-point method stops a little inside active bounds (here ~1e-9 of the range); snapping
    gives the exact bound values a reader expects (b = 10, theta0 = 1.2) at no cost in J.
    """
    g, result = constraint_rows(z), evaluate_rows(z)
    snapped = np.where(z < settings.bound_snap, 0.0, np.where(z > 1.0 - settings.bound_snap, 1.0, z))
    if settings.bound_snap > 0 and not np.array_equal(snapped, z):
        g_snapped, result_snapped = constraint_rows(snapped), evaluate_rows(snapped)
        if (
            bool(result_snapped["feasible"][0])
            and np.max(g_snapped) <= max(np.max(g), 0.0)
            and result_snapped["J"][0] <= result["J"][0]
        ):
            return snapped, g_snapped, result_snapped
    return z, g, result


@dataclass(frozen=True)
class _Setup:
    """The compiled NLP of a polishing run and its numeric inputs (design box scaled to [0, 1])."""

    solver: object
    constraints: object
    params: np.ndarray
    tau_ref: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    span: np.ndarray
    p: np.ndarray
    upper_z: np.ndarray
    ubg: np.ndarray
    minimax: bool


def _setup(problem: Problem, settings: PolishSettings, w: np.ndarray) -> _Setup:
    minimax = problem.fit.norm == "minimax"
    solver, constraints, groups, _ = _nlp(problem.workspace, settings, problem.fit.torque_band is not None, minimax)
    params, tau_ref = problem.parameters(), problem.reference()
    lower, upper = problem.bounds.as_arrays()
    span = upper - lower
    upper_z = np.where(span > 0, 1.0, 0.0)
    ubg = np.full(len(groups), -settings.constraint_margin)
    if minimax:  # the epigraph rows |error_j| / max|tau_ref| - t <= 0
        ubg, upper_z = np.concatenate([ubg, np.zeros(2 * tau_ref.size)]), np.append(upper_z, np.inf)
    p = np.concatenate([w, params, tau_ref, lower, span])
    return _Setup(solver, constraints, params, tau_ref, lower, upper, span, p, upper_z, ubg, minimax)


def _attempt(start: np.ndarray, setup: _Setup, evaluator, w: np.ndarray, settings: PolishSettings) -> PolishAttempt:
    """One IPOPT run from ``start`` (an IPOPT error is recorded as a failed attempt that keeps the start)."""
    lower, span = setup.lower, setup.span
    before = evaluator.evaluate(start[None, :], w)
    z0 = np.clip(np.where(span > 0, (start - lower) / np.where(span > 0, span, 1.0), 0.0), 0.0, 1.0)
    x0 = np.append(z0, before["max_torque_error"][0] / np.max(np.abs(setup.tau_ref))) if setup.minimax else z0
    t0 = time.perf_counter()
    try:
        solution = setup.solver(x0=x0, p=setup.p, lbx=0.0, ubx=setup.upper_z, ubg=setup.ubg)
        stats = setup.solver.stats()
        z = np.clip(np.asarray(solution["x"]).ravel()[:N_PARAMETERS], 0.0, 1.0)
    except RuntimeError as exc:  # IPOPT gave up with an error: record it, keep the start
        stats = {"return_status": f"error: {str(exc).splitlines()[0][:200]}", "success": False, "iter_count": 0}
        z = z0
    seconds = time.perf_counter() - t0
    z, g, after = _snap_to_bounds(
        z,
        settings,
        lambda zz: np.asarray(setup.constraints(zz, setup.params, setup.tau_ref, lower, span)).ravel(),
        lambda zz: evaluator.evaluate((lower + span * zz)[None, :], w),
    )
    max_g = float(np.max(g)) if g.size else -math.inf
    finite = bool(np.isfinite(after["J"][0]) and np.all(np.isfinite(g)))
    return PolishAttempt(
        start=start.copy(),
        start_J=float(before["J"][0]),
        start_violation=float(before["violation"][0]),
        x=np.clip(lower + span * z, lower, setup.upper),
        J=float(after["J"][0]),
        status=str(stats.get("return_status", "unknown")),
        success=bool(stats.get("success", False)),
        iterations=int(stats.get("iter_count", -1)),
        max_constraint=max_g,
        violation=float(after["violation"][0]),
        feasible=finite and max_g <= settings.feasibility_tolerance and bool(after["feasible"][0]),
        seconds=seconds,
        evaluations={name: int(stats.get(f"n_call_nlp_{name}", 0)) for name in ("f", "g", "grad_f", "jac_g", "hess_l")},
    )


def polish(
    problem: Problem,
    starts,
    *,
    weights=None,
    settings: PolishSettings | None = None,
    evaluator: BatchEvaluator | None = None,
) -> PolishResult:
    """Polish designs with IPOPT and keep the best one only if it is feasible and no worse.

    Args:
        problem: The design problem (bounds, target, workspace, constraints...).
        starts: Start designs (k, 11) or (11,); the first is the reference (the GA's best).
        weights: (w_T, w_I, w_M) or :class:`Weights` (default: the problem's).
        settings: IPOPT settings.
        evaluator: A batch evaluator of ``problem`` to reuse.
    """
    settings = PolishSettings() if settings is None else settings
    weights = problem.weights_for(weights)
    w = np.array(weights.as_tuple())
    starts = np.atleast_2d(np.asarray(starts, dtype=float))
    evaluator = evaluator if evaluator is not None else BatchEvaluator(problem, threads=1)
    reference = evaluator.evaluate(starts[:1], w)
    reference_J, reference_violation = float(reference["J"][0]), float(reference["violation"][0])
    if not settings.enabled:
        return PolishResult(
            Design.from_array(starts[0]),
            reference_J,
            reference_violation,
            False,
            reference_J,
            reference_violation,
            (),
            None,
        )
    setup = _setup(problem, settings, w)
    attempts = [_attempt(start, setup, evaluator, w, settings) for start in starts]
    candidates = [i for i, a in enumerate(attempts) if a.feasible]
    chosen = min(candidates, key=lambda i: (attempts[i].J, i)) if candidates else None
    if chosen is not None and (reference_violation > 0 or attempts[chosen].J <= reference_J):
        kept = attempts[chosen]
        return PolishResult(
            Design.from_array(kept.x),
            kept.J,
            kept.violation,
            True,
            reference_J,
            reference_violation,
            tuple(attempts),
            chosen,
        )
    return PolishResult(
        Design.from_array(starts[0]),
        reference_J,
        reference_violation,
        False,
        reference_J,
        reference_violation,
        tuple(attempts),
        None,
    )
