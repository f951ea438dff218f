"""Simulated seconds per wall second of the actuator conditions, Pinocchio (and MuJoCo if installed).

Run: python benchmarks/bench_simulate.py [--time-step 5e-4] [--repeats 3] [--design table2]
Prints, per default condition (1.0 s ramp + 0.5 s hold), the best-of-``repeats`` wall time and the
simulated seconds per wall second, plus the cost of one constrained-dynamics evaluation.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from cfb_pin.description.mjcf import MjcfOptions
from cfb_pin.io.design_file import load_design
from cfb_pin.model.conditions import default_conditions
from cfb_pin.multibody.integrate import DEFAULT_TIME_STEP, SimulationSettings
from cfb_pin.validation.models import CARRIER_JOINTS, actuator_model
from cfb_pin.validation.responses import run_condition


def best_of(repeats: int, run) -> float:
    """Smallest wall time of ``repeats`` calls of ``run``, s."""
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--design", default="table2", help="preset or design JSON (default table2)")
    parser.add_argument(
        "--time-step",
        type=float,
        default=DEFAULT_TIME_STEP,
        help=f"Pinocchio RK4 step, s (default {DEFAULT_TIME_STEP:g})",
    )
    parser.add_argument(
        "--mujoco-time-step",
        type=float,
        default=MjcfOptions().timestep,
        help=f"MuJoCo step, s (default {MjcfOptions().timestep:g})",
    )
    parser.add_argument("--repeats", type=int, default=3, help="timings per condition (default 3)")
    args = parser.parse_args()

    design = load_design(args.design)
    actuator = actuator_model(design)
    settings = SimulationSettings(time_step=args.time_step)
    print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    system = actuator.system
    q = actuator.closed_configuration(0.3, -0.2, 0.05)
    v = system.project_velocity(q, np.zeros(system.model.nv), [1.0, -1.0], CARRIER_JOINTS)
    n = 2000
    per_call = best_of(3, lambda: [system.accelerations(q, v, [0.0, 0.0], CARRIER_JOINTS) for _ in range(n)]) / n
    print(
        f"constrained dynamics (KKT, {system.model.nv} dofs, {system.n_loop_rows} loop rows + 2 carrier rows): "
        f"{per_call * 1e6:.1f} us per evaluation"
    )
    print(f"Pinocchio, RK4 step {args.time_step:g} s with projection after every step:")
    for condition in default_conditions():
        wall = best_of(args.repeats, lambda condition=condition: run_condition(actuator, condition, settings))
        steps = int(round(condition.duration / args.time_step))
        print(
            f"  {condition.name:<9} {condition.duration:g} s simulated in {wall:.2f} s: "
            f"{condition.duration / wall:.2f} simulated s per wall s ({wall / steps * 1e6:.0f} us per step)"
        )
    try:
        from cfb_pin.multibody.mujoco_engine import mujoco_available, simulate_condition_mujoco

        available = mujoco_available()
    except ImportError:
        available = False
    if not available:
        print("MuJoCo: not installed (pip install 'cfb_pin[mujoco]')")
        return
    options = MjcfOptions(timestep=args.mujoco_time_step)
    print(f"MuJoCo, step {args.mujoco_time_step:g} s ({options.integrator}), carriers prescribed kinematically:")
    for condition in default_conditions():
        wall = best_of(
            args.repeats, lambda condition=condition: simulate_condition_mujoco(design, condition, options=options)
        )
        print(
            f"  {condition.name:<9} {condition.duration:g} s simulated in {wall:.2f} s: "
            f"{condition.duration / wall:.2f} simulated s per wall s"
        )


if __name__ == "__main__":
    main()
