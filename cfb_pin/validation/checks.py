"""Multibody validation runs of a design: the actuator conditions, the branch's quasi-static sweep, the energy check.

Runs the systems of :mod:`cfb_pin.validation.models` through the Pinocchio engine
(:mod:`cfb_pin.multibody.integrate`, :mod:`cfb_pin.multibody.system`). The closed-form torque model
(:mod:`cfb_pin.model.antagonistic`) enters only as the reference the results are compared with.

Defaults (all parameters): carriers prescribed exactly (rheonomic constraints); output inertia and damping
from the actuator file (:class:`cfb_pin.description.urdf.ActuatorLayout`: an aluminium output disc of radius l4 / 2 and
thickness t, Oldham discs of radius b / 2, output damping 5e-4 N m s/rad, i.e. a damping ratio of ~0.08 for
the Table II design, whose output sees ~7.5e-5 kg m^2 in all); no gravity (the actuator lies in a
horizontal plane); RK4 with the step :data:`cfb_pin.multibody.integrate.DEFAULT_TIME_STEP` (5e-4 s) and projection.
Simulation quantities are SI; reports give angles in rad and torques in N mm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..description.urdf import ActuatorLayout
from ..errors import ConfigError
from ..model.antagonistic import branch_curve, reference_response
from ..model.conditions import PAPER_RESPONSES, Condition, Constant, default_conditions
from ..model.design import Design
from ..model.target import PAPER_TARGET, PAPER_WORKSPACE, Target, Workspace
from ..multibody.integrate import SimulationResult, SimulationSettings, simulate
from ..units import nm_to_nmm, nmm_to_nm
from .models import (
    CARRIER_JOINTS,
    OUTPUT_JOINT,
    ActuatorModel,
    OutputDynamics,
    actuator_model,
    branch_model,
    output_dynamics,
)

__all__ = [
    "CARRIER_JOINTS",
    "OUTPUT_JOINT",
    "PAPER_SWEEP_RMSE",
    "ActuatorModel",
    "actuator_model",
    "ConditionReport",
    "run_condition",
    "simulate_condition",
    "SweepReport",
    "quasi_static_sweep",
    "EnergyReport",
    "energy_check",
    "ConvergenceReport",
    "step_halving",
    "ValidationReport",
    "validate_design",
]

#: The paper's RMSE of the ADAMS post-processed torque curve to the target, N mm (its compromise design).
PAPER_SWEEP_RMSE = 2.57


@dataclass(frozen=True)
class ConditionReport:
    """Multibody response to one input condition, beside the analytic reference.

    Attributes:
        name: Condition name.
        condition: The condition's description (JSON-ready).
        time: Recorded times, s.
        u1, u2: Carrier angles of the multibody model, rad.
        q: Output angle of the multibody model, rad.
        q_reference: Quasi-static analytic response, rad.
        d1, d2: Branch flexions of the multibody model (four-bar joint coordinates), rad.
        output_torque: Torque the two branches apply to the output through the Oldham welds (generalized
            loop-constraint force on the output joint), N mm.
        spring_torque: tau_B(d1) - tau_B(d2) of the analytic model at the multibody flexions, N mm.
        carrier_torque: Drive torques of carrier 1 and 2 (n, 2), N mm.
        loop_gap: Largest loop point gap at each recorded time, m.
        loop_angle_gap: Largest weld rotation residual, rad.
        final_q, rmse, max_error: Final multibody q, RMSE and max |q - q_reference|, rad.
        time_step: RK4 step, s.
        wall_time: Integration wall time, s.
        paper: The paper's final q / RMSE / max error for this condition, if it is a default condition.
        dynamics: The output's linearised dynamics at the final carrier angles (what sets the lag).
    """

    name: str
    condition: dict
    time: np.ndarray
    u1: np.ndarray
    u2: np.ndarray
    q: np.ndarray
    q_reference: np.ndarray
    d1: np.ndarray
    d2: np.ndarray
    output_torque: np.ndarray
    spring_torque: np.ndarray
    carrier_torque: np.ndarray
    loop_gap: np.ndarray
    loop_angle_gap: np.ndarray
    final_q: float
    rmse: float
    max_error: float
    time_step: float
    wall_time: float
    paper: dict | None = None
    dynamics: OutputDynamics | None = None

    @property
    def error(self) -> np.ndarray:
        """q - q_reference, rad."""
        return self.q - self.q_reference

    @property
    def simulated_per_wall_second(self) -> float:
        """Simulated seconds per wall-clock second."""
        return float(self.time[-1] - self.time[0]) / self.wall_time if self.wall_time > 0 else math.inf

    def summary(self) -> dict:
        """Scalar results (JSON-ready)."""
        return {
            "name": self.name,
            "final_q": self.final_q,
            "rmse": self.rmse,
            "max_error": self.max_error,
            "max_loop_gap_m": float(np.max(self.loop_gap)),
            "max_loop_angle_gap_rad": float(np.max(self.loop_angle_gap)),
            "max_abs_output_torque_nmm": float(np.max(np.abs(self.output_torque))),
            "time_step_s": self.time_step,
            "wall_time_s": self.wall_time,
            "simulated_seconds_per_wall_second": self.simulated_per_wall_second,
            "paper": self.paper,
            "output_dynamics": None if self.dynamics is None else vars(self.dynamics),
        }

    def to_dict(self) -> dict:
        """Summary, condition and time series (JSON-ready)."""
        series = {
            k: np.asarray(getattr(self, k)).tolist()
            for k in (
                "time",
                "u1",
                "u2",
                "q",
                "q_reference",
                "d1",
                "d2",
                "output_torque",
                "spring_torque",
                "loop_gap",
                "loop_angle_gap",
            )
        }
        series["carrier_torque"] = np.asarray(self.carrier_torque).tolist()
        return {"summary": self.summary(), "condition": self.condition, "series": series}


def _initial_state(actuator: ActuatorModel, condition: Condition):
    (u1, du1, _), (u2, du2, _) = condition.inputs(0.0)
    q_ref0 = float(reference_response(actuator.design, condition, np.array([0.0])).q[0])
    q0 = actuator.closed_configuration(float(u1), float(u2), q_ref0)
    v0 = np.zeros(actuator.system.model.nv)
    v0 = actuator.system.project_velocity(q0, v0, [float(du1), float(du2)], CARRIER_JOINTS)
    return q0, v0


def run_condition(
    actuator: ActuatorModel, condition: Condition, settings: SimulationSettings | None = None
) -> SimulationResult:
    """The raw multibody trajectory of ``condition`` (carriers prescribed, load on the output)."""
    q0, v0 = _initial_state(actuator, condition)
    load = _NmHistory(condition.load)
    return simulate(
        actuator.system,
        q0,
        v0,
        condition.duration,
        prescribed={CARRIER_JOINTS[0]: condition.u1, CARRIER_JOINTS[1]: condition.u2},
        applied={OUTPUT_JOINT: load},
        settings=settings,
    )


@dataclass(frozen=True)
class _NmHistory:
    """A load history in N mm seen in N m (the simulation's unit)."""

    history: object

    def evaluate(self, t):
        value, rate, accel = self.history.evaluate(t)
        return tuple(nmm_to_nm(np.asarray(v, dtype=float)) for v in (value, rate, accel))


def simulate_condition(
    actuator: ActuatorModel, condition: Condition, settings: SimulationSettings | None = None
) -> ConditionReport:
    """Simulate ``condition`` and compare the output angle with the analytic quasi-static reference."""
    result = run_condition(actuator, condition, settings)
    lm = actuator.loop_model
    qi = {name: lm.q_index(name) for name in CARRIER_JOINTS + (OUTPUT_JOINT,)}
    vi_out = actuator.system.v_index(OUTPUT_JOINT)
    u1 = result.q[:, qi[CARRIER_JOINTS[0]]]
    u2 = result.q[:, qi[CARRIER_JOINTS[1]]]
    q = result.q[:, qi[OUTPUT_JOINT]]
    flex = np.array([actuator.flexions(row) for row in result.q])
    reference = reference_response(actuator.design, condition, result.time)
    error = q - reference.q
    curve = branch_curve(actuator.design)
    spring_torque = curve.torque(flex[:, 0]) - curve.torque(flex[:, 1])
    return ConditionReport(
        name=condition.name,
        condition=condition.to_dict(),
        time=result.time,
        u1=u1,
        u2=u2,
        q=q,
        q_reference=reference.q,
        d1=flex[:, 0],
        d2=flex[:, 1],
        output_torque=nm_to_nmm(result.constraint_force[:, vi_out]),
        spring_torque=spring_torque,
        carrier_torque=nm_to_nmm(result.prescribed_force),
        loop_gap=result.loop_gap,
        loop_angle_gap=result.loop_angle_gap,
        final_q=float(q[-1]),
        rmse=float(np.sqrt(np.mean(error**2))),
        max_error=float(np.max(np.abs(error))),
        time_step=result.time_step,
        wall_time=result.wall_time,
        paper=(vars(PAPER_RESPONSES[condition.name]) if condition.name in PAPER_RESPONSES else None),
        dynamics=output_dynamics(actuator, float(u1[-1]), float(u2[-1]), float(reference.q[-1])),
    )


@dataclass(frozen=True)
class SweepReport:
    """Quasi-static flexion sweep of one branch through the multibody model.

    Attributes:
        flexion: Flexions, rad.
        torque: Multibody holding torque (Lagrange-multiplier statics), N mm.
        null_space_torque: The same from the null-space route, N mm.
        analytic_torque: Closed-form tau_B (reference only), N mm.
        target_torque: tau_ref, N mm.
        loop_gap: Closure residual at each flexion, m.
        max_difference: max |torque - analytic_torque|, N mm.
        rmse_to_target: RMSE of the multibody curve to the target, N mm.
        analytic_rmse_to_target: RMSE of the closed-form curve to the target (E_T), N mm.
        max_error_to_target: max |multibody torque - tau_ref|, N mm.
        analytic_max_error_to_target: max |tau_B - tau_ref| of the closed form (e_max), N mm.
        paper_rmse: The paper's ADAMS post-processed RMSE (for its own design and target), N mm.
    """

    flexion: np.ndarray
    torque: np.ndarray
    null_space_torque: np.ndarray
    analytic_torque: np.ndarray
    target_torque: np.ndarray
    loop_gap: np.ndarray
    max_difference: float
    rmse_to_target: float
    analytic_rmse_to_target: float
    max_error_to_target: float
    analytic_max_error_to_target: float
    paper_rmse: float = PAPER_SWEEP_RMSE

    def summary(self) -> dict:
        """Scalar results (JSON-ready)."""
        return {
            "samples": int(self.flexion.size),
            "max_difference_nmm": self.max_difference,
            "rmse_to_target_nmm": self.rmse_to_target,
            "analytic_rmse_to_target_nmm": self.analytic_rmse_to_target,
            "max_error_to_target_nmm": self.max_error_to_target,
            "analytic_max_error_to_target_nmm": self.analytic_max_error_to_target,
            "max_loop_gap_m": float(np.max(self.loop_gap)),
            "paper_adams_rmse_nmm": self.paper_rmse,
        }

    def to_dict(self) -> dict:
        """Summary and curves (JSON-ready)."""
        return {
            "summary": self.summary(),
            "series": {
                k: np.asarray(getattr(self, k)).tolist()
                for k in ("flexion", "torque", "null_space_torque", "analytic_torque", "target_torque", "loop_gap")
            },
        }


def quasi_static_sweep(
    design: Design,
    workspace: Workspace = PAPER_WORKSPACE,
    target: Target = PAPER_TARGET,
    *,
    free_length_offset: float = 0.0,
) -> SweepReport:
    """Holding torque of the branch over the workspace from constrained statics of the multibody model.

    At each flexion the closure is solved (:meth:`cfb_pin.multibody.closure.LoopClosure.sweep_flexion`), the
    spring force acts on its two frames, and the torque on the flexion coordinate that balances it follows from
    dU/dq = J^T lam + tau d(flexion)/dq with the constraint Jacobian J (no closed-form formula).
    ``free_length_offset`` (delta, mm) sweeps an as-built part whose spring is preloaded (MODEL.md s. 14):
    the file's rest length and the analytic reference both use l0 + delta.
    """
    system = branch_model(design, free_length_offset).system
    flexions = workspace.flexions()
    torque, null_torque, gaps = [], [], []
    for solution in system.sweep_flexion(flexions, tolerance=1e-14):
        statics = system.holding_force(solution.q, system.flexion_row(0))
        torque.append(nm_to_nmm(statics.holding_force))
        null_torque.append(nm_to_nmm(statics.null_space_force))
        gaps.append(system.loop_gaps(solution.q)[0])
    torque, null_torque = np.array(torque), np.array(null_torque)
    analytic = branch_curve(design, float(free_length_offset)).torque(flexions)
    target_torque = target.torque(flexions)
    return SweepReport(
        flexion=flexions,
        torque=torque,
        null_space_torque=null_torque,
        analytic_torque=analytic,
        target_torque=target_torque,
        loop_gap=np.array(gaps),
        max_difference=float(np.max(np.abs(torque - analytic))),
        rmse_to_target=float(np.sqrt(np.mean((torque - target_torque) ** 2))),
        analytic_rmse_to_target=float(np.sqrt(np.mean((analytic - target_torque) ** 2))),
        max_error_to_target=float(np.max(np.abs(torque - target_torque))),
        analytic_max_error_to_target=float(np.max(np.abs(analytic - target_torque))),
    )


@dataclass(frozen=True)
class EnergyReport:
    """Energy conservation of the undamped actuator with the carriers held.

    Attributes:
        time: Recorded times, s.
        energy: Kinetic + spring energy, J.
        initial_energy: J (all of it is exchanged between the springs and the moving bodies when the
            carriers sit at zero preload).
        max_drift: max |E - E0|, J.
        max_relative_drift: max |E - E0| / E0.
        max_loop_gap: m.
        time_step: s.
    """

    time: np.ndarray
    energy: np.ndarray
    initial_energy: float
    max_drift: float
    max_relative_drift: float
    max_loop_gap: float
    time_step: float

    def summary(self) -> dict:
        """Scalar results (JSON-ready)."""
        return {
            "initial_energy_J": self.initial_energy,
            "max_drift_J": self.max_drift,
            "max_relative_drift": self.max_relative_drift,
            "max_loop_gap_m": self.max_loop_gap,
            "time_step_s": self.time_step,
            "duration_s": float(self.time[-1]),
        }


def energy_check(
    design: Design,
    *,
    carriers=(0.0, 0.0),
    output_offset: float = 0.2,
    duration: float = 1.0,
    layout: ActuatorLayout | None = None,
    settings: SimulationSettings | None = None,
) -> EnergyReport:
    """Release the undamped output from rest, displaced from equilibrium, with the carriers held.

    Args:
        design: Branch design.
        carriers: Held carrier angles (u1, u2), rad.
        output_offset: Initial output angle relative to (u1 + u2) / 2, rad.
        duration: Simulated time, s.
        layout: Actuator file choices.
        settings: Integration settings.
    """
    actuator = actuator_model(design, layout, damping=0.0)
    u1, u2 = (float(c) for c in carriers)
    q0 = actuator.closed_configuration(u1, u2, 0.5 * (u1 + u2) + float(output_offset))
    v0 = np.zeros(actuator.system.model.nv)
    result = simulate(
        actuator.system,
        q0,
        v0,
        duration,
        prescribed={CARRIER_JOINTS[0]: Constant(u1), CARRIER_JOINTS[1]: Constant(u2)},
        settings=settings,
    )
    energy = np.array([actuator.system.total_energy(q, v) for q, v in zip(result.q, result.v)])
    e0 = float(energy[0])
    if not e0 > 0:
        raise ConfigError(
            "energy_check: the initial energy is zero; give a non-zero output_offset",
            key="output_offset",
            value=output_offset,
        )
    return EnergyReport(
        time=result.time,
        energy=energy,
        initial_energy=e0,
        max_drift=float(np.max(np.abs(energy - e0))),
        max_relative_drift=float(np.max(np.abs(energy - e0)) / e0),
        max_loop_gap=float(np.max(result.loop_gap)),
        time_step=result.time_step,
    )


@dataclass(frozen=True)
class ConvergenceReport:
    """Step-halving check of one condition.

    Attributes:
        name: Condition name.
        time_step: The coarser step, s.
        max_difference: max |q_h(t) - q_{h/2}(t)| over the common recorded times, rad.
    """

    name: str
    time_step: float
    max_difference: float


def step_halving(
    actuator: ActuatorModel, condition: Condition, settings: SimulationSettings | None = None
) -> ConvergenceReport:
    """Run ``condition`` at the step of ``settings`` and at half of it; compare the output angles."""
    settings = SimulationSettings() if settings is None else settings
    half = SimulationSettings(
        time_step=settings.time_step / 2,
        record_interval=settings.record_interval,
        position_tolerance=settings.position_tolerance,
        max_projection_iterations=settings.max_projection_iterations,
    )
    qi = actuator.loop_model.q_index(OUTPUT_JOINT)
    coarse = run_condition(actuator, condition, settings)
    fine = run_condition(actuator, condition, half)
    common = np.intersect1d(np.round(coarse.time, 12), np.round(fine.time, 12))
    a = coarse.q[np.isin(np.round(coarse.time, 12), common), qi]
    b = fine.q[np.isin(np.round(fine.time, 12), common), qi]
    return ConvergenceReport(condition.name, settings.time_step, float(np.max(np.abs(a - b))))


@dataclass(frozen=True)
class ValidationReport:
    """Everything the multibody validation of one design found.

    Attributes:
        design: The design.
        layout: The actuator file choices (output disc, Oldham parts, damping).
        settings: Integration settings of the Pinocchio runs.
        conditions: One report per input condition.
        sweep: The quasi-static branch sweep (None if skipped).
        energy: The energy check (None if skipped).
        convergence: Step-halving checks (empty if skipped).
    """

    design: Design
    layout: ActuatorLayout
    settings: SimulationSettings
    conditions: tuple
    sweep: SweepReport | None = None
    energy: EnergyReport | None = None
    convergence: tuple = ()

    def condition(self, name: str) -> ConditionReport:
        """The report of a condition by name."""
        for report in self.conditions:
            if report.name == name:
                return report
        raise KeyError(f"no condition '{name}'; have {[r.name for r in self.conditions]}")

    def to_dict(self, series: bool = True) -> dict:
        """JSON-ready results (time series included when ``series``)."""
        return {
            "design": self.design.to_dict(),
            "layout": {k: getattr(self.layout, k) for k in self.layout.__dataclass_fields__},
            "settings": {k: getattr(self.settings, k) for k in self.settings.__dataclass_fields__},
            "gravity": [0.0, 0.0, 0.0],
            "conditions": {
                r.name: (r.to_dict() if series else {"summary": r.summary(), "condition": r.condition})
                for r in self.conditions
            },
            "sweep": None
            if self.sweep is None
            else (self.sweep.to_dict() if series else {"summary": self.sweep.summary()}),
            "energy": None if self.energy is None else self.energy.summary(),
            "convergence": {
                c.name: {"time_step_s": c.time_step, "max_difference_rad": c.max_difference} for c in self.convergence
            },
        }


def validate_design(
    design: Design,
    conditions=None,
    *,
    layout: ActuatorLayout | None = None,
    settings: SimulationSettings | None = None,
    sweep: bool = True,
    energy: bool = True,
    convergence: bool = False,
    workspace: Workspace = PAPER_WORKSPACE,
    target: Target = PAPER_TARGET,
    progress=None,
) -> ValidationReport:
    """Run the conditions (default: the paper's three), the sweep, the energy check and optionally step halving.

    Args:
        design: Branch design.
        conditions: Input conditions (default :func:`cfb_pin.model.conditions.default_conditions`).
        layout: Actuator file choices.
        settings: Integration settings.
        sweep: Run the quasi-static sweep over ``workspace``.
        energy: Run the energy check.
        convergence: Re-run every condition at half the step and compare.
        workspace: Flexion samples of the sweep.
        target: Target torque the sweep's RMSE refers to.
        progress: Optional callable receiving one-line progress messages.
    """
    say = progress or (lambda message: None)
    layout = ActuatorLayout() if layout is None else layout
    settings = SimulationSettings() if settings is None else settings
    conditions = default_conditions() if conditions is None else tuple(conditions)
    actuator = actuator_model(design, layout)
    reports = []
    for condition in conditions:
        say(f"condition '{condition.name}' ({condition.duration:g} s at a {settings.time_step:g} s step)")
        reports.append(simulate_condition(actuator, condition, settings))
    checks = []
    if convergence:
        for condition in conditions:
            say(f"step halving of '{condition.name}'")
            checks.append(step_halving(actuator, condition, settings))
    sweep_report = None
    if sweep:
        say(f"quasi-static sweep ({workspace.samples} flexions)")
        sweep_report = quasi_static_sweep(design, workspace, target)
    energy_report = None
    if energy:
        say("energy check (no damping, carriers held)")
        energy_report = energy_check(design, layout=layout, settings=settings)
    return ValidationReport(
        design=design,
        layout=layout,
        settings=settings,
        conditions=tuple(reports),
        sweep=sweep_report,
        energy=energy_report,
        convergence=tuple(checks),
    )
