"""Newton closure solves per second with Pinocchio, for the branch (flexion sweep) and the actuator.

Run: python benchmarks/bench_kinematics.py [--samples 200] [--repeats 5]
Prints solves per second (best of ``repeats``), Newton iterations and the worst closure residual, and the
worst distance between Pinocchio's P, Q and the closed-form CasADi pose over the workspace.
"""

from __future__ import annotations

import argparse
import platform
import time

import casadi as ca
import numpy as np

from cfb_pin.description.urdf import actuator_urdf, branch_urdf
from cfb_pin.model.design import TABLE_II
from cfb_pin.model.geometry import installation, pose
from cfb_pin.multibody.loader import frame_position, load_model, solve_closure, sweep_branch
from cfb_pin.multibody.mass import mass_properties
from cfb_pin.units import m_to_mm


def best_time(function, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=200, help="flexion samples over [0, 1] rad")
    parser.add_argument("--repeats", type=int, default=5, help="timing repeats (best is reported)")
    args = parser.parse_args()
    print(f"python {platform.python_version()}, {platform.machine()}")
    flexions = np.linspace(0.0, 1.0, args.samples)

    branch = load_model(branch_urdf(TABLE_II))
    solutions = sweep_branch(branch, flexions)
    seconds = best_time(lambda: sweep_branch(branch, flexions), args.repeats)
    iterations = [s.iterations for s in solutions]
    print(
        f"branch sweep (continuation): {args.samples / seconds:,.0f} solves/s, Newton iterations "
        f"mean {np.mean(iterations):.2f} max {max(iterations)}, worst residual "
        f"{max(s.residual for s in solutions):.1e} m"
    )
    cold = [solve_closure(branch, flexions={0: f}) for f in flexions]
    seconds = best_time(lambda: [solve_closure(branch, flexions={0: f}) for f in flexions], args.repeats)
    print(
        f"branch from the installed pose (q = 0): {args.samples / seconds:,.0f} solves/s, iterations max "
        f"{max(s.iterations for s in cold)}"
    )

    x = ca.DM(TABLE_II.to_array())
    inst = installation(x)
    worst = 0.0
    for f, solution in zip(flexions, solutions):
        closed_form = np.array(pose(f, x, inst).P).ravel()
        worst = max(
            worst, float(np.abs(m_to_mm(frame_position(branch, solution.q, "spring_P"))[:2] - closed_form).max())
        )
    print(f"worst |P_pinocchio - P_closed_form| over the sweep: {worst:.1e} mm")
    seconds = best_time(lambda: [mass_properties(branch, s.q) for s in solutions], args.repeats)
    print(f"mass_properties (ccrba): {args.samples / seconds:,.0f} evaluations/s")

    actuator = load_model(actuator_urdf(TABLE_II))
    rng = np.random.default_rng(0)
    states = [
        {"carrier_1": u1, "carrier_2": u2, "output": q} for u1, u2, q in rng.uniform(-0.3, 0.9, size=(args.samples, 3))
    ]
    for state in states:  # keep each branch inside its workspace: |d_i| <= 1 rad
        state["output"] = float(np.clip(state["output"], state["carrier_1"] - 1.0, state["carrier_1"]))
        state["carrier_2"] = float(np.clip(state["carrier_2"], state["output"] - 1.0, state["output"]))
    actuator_solutions = [solve_closure(actuator, fixed=s) for s in states]
    seconds = best_time(lambda: [solve_closure(actuator, fixed=s) for s in states], args.repeats)
    print(
        f"actuator from the installed pose: {args.samples / seconds:,.0f} solves/s, iterations mean "
        f"{np.mean([s.iterations for s in actuator_solutions]):.2f} max "
        f"{max(s.iterations for s in actuator_solutions)}, worst residual "
        f"{max(s.residual for s in actuator_solutions):.1e} m"
    )


if __name__ == "__main__":
    main()
