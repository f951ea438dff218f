"""Wall time of ``python -m cfb_pin.optimize`` (default run and full scan), GA-only versus GA + IPOPT, GA overhead.

Run: python benchmarks/bench_optimize.py [--skip-scan] [--out DIR]

1. The default run (paper problem, weights (0.9, 0, 0.1), GA 260 x <= 3500 generations, IPOPT) as a
   subprocess, wall time from launch to exit, and its metrics beside the Table II design's.
2. The full paper protocol (``--scan``: 36 combinations + the torque-only design on all cores, each
   GA 260 x <= 3500 + IPOPT, selection and comparison), wall time.
3. GA only versus GA + IPOPT: J reached and evaluations used, for the paper's GA and for the quick GA.
4. Per-generation overhead of the GA loop (everything but the evaluation): cfb_pin's ArrayGA versus
   pymoo's stock GA on the same problem and evaluator, which is why ArrayGA exists.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from cfb_pin.model.design import TABLE_II
from cfb_pin.model.evaluator import BatchEvaluator, evaluate
from cfb_pin.model.problem import Problem
from cfb_pin.optim.ga import DesignProblem, GASettings, make_termination, run_ga
from cfb_pin.optim.polish import PolishSettings
from cfb_pin.optim.protocol import run_protocol, weights_seed


def run_cli(args: list[str], out: Path) -> tuple[float, dict, str]:
    """Wall time (s), results.json and stdout of one ``python -m cfb_pin.optimize`` run."""
    start = time.perf_counter()
    completed = subprocess.run(
        [sys.executable, "-m", "cfb_pin.cli.optimize", *args, "--out", str(out), "--quiet"],
        capture_output=True,
        text=True,
        check=True,
    )
    return time.perf_counter() - start, json.loads((out / "results.json").read_text()), completed.stdout


def ga_versus_ipopt(problem: Problem) -> None:
    print("\nGA only versus GA + IPOPT (weights 0.9/0/0.1, seed of the default run, 2 threads)")
    print(f"  {'':32s} {'J':>10s} {'evaluations':>12s} {'IPOPT f/grad/hess':>18s} {'wall (s)':>9s}")
    seed = weights_seed(0, problem.weights)
    table_ii = evaluate(TABLE_II, problem).J
    with BatchEvaluator(problem, threads=os.cpu_count() or 1) as evaluator:
        for label, settings in (
            ("paper GA (260 x <= 3500)", GASettings()),
            ("quick GA (60 x <= 300)", GASettings.quick()),
        ):
            start = time.perf_counter()
            run = run_protocol(
                problem, ga_settings=settings, polish_settings=PolishSettings(), seed=seed, evaluator=evaluator
            )
            wall = time.perf_counter() - start
            attempts = run.polish.attempts
            calls = [sum(a.evaluations[k] for a in attempts) for k in ("f", "grad_f", "hess_l")]
            print(
                f"  {label + ', GA only':32s} {run.ga.J:10.6f} {run.ga.evaluations:12d} {'-':>18s} "
                f"{run.ga.seconds:9.1f}"
            )
            print(
                f"  {label + ', + IPOPT':32s} {run.metrics['J']:10.6f} {run.ga.evaluations + calls[0]:12d} "
                f"{'/'.join(map(str, calls)):>18s} {wall:9.1f}   ({len(attempts)} starts, {run.polish.status})"
            )
    print(f"  {'Table II design':32s} {table_ii:10.6f}")


def ga_overhead(problem: Problem, generations: int = 150) -> None:
    from pymoo.algorithms.soo.nonconvex.ga import GA
    from pymoo.optimize import minimize

    print(f"\nGA loop overhead per generation of 260 (excluding evaluation), {generations} generations, 1 thread")
    with BatchEvaluator(problem, threads=1) as evaluator:
        population = problem.bounds.as_arrays()
        rows = population[0] + (population[1] - population[0]) * np.random.default_rng(0).random((260, 11))
        start = time.perf_counter()
        for _ in range(50):
            evaluator.evaluate(rows)
        evaluation = (time.perf_counter() - start) / 50
        settings = GASettings(generations=generations, stall_generations=generations)
        start = time.perf_counter()
        run_ga(problem, settings=settings, seed=0, evaluator=evaluator)
        ours = (time.perf_counter() - start) / generations
        for duplicates in (True, False):
            start = time.perf_counter()
            minimize(
                DesignProblem(problem, evaluator),
                GA(pop_size=260, eliminate_duplicates=duplicates),
                make_termination(settings),
                seed=0,
            )
            stock = (time.perf_counter() - start) / generations
            print(f"  pymoo GA (eliminate_duplicates={duplicates!s:5s}) {1e3 * (stock - evaluation):6.2f} ms")
    print(
        f"  cfb_pin ArrayGA                          {1e3 * (ours - evaluation):6.2f} ms"
        f"   (evaluation itself: {1e3 * evaluation:.2f} ms per generation)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-scan", action="store_true", help="skip the full scan (about 5 minutes)")
    parser.add_argument("--out", type=Path, help="keep the results folders here (default: a temporary folder)")
    args = parser.parse_args()
    root = args.out or Path(tempfile.mkdtemp(prefix="cfb_pin_bench_"))
    print(
        f"cfb_pin optimization benchmark: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}; results in {root}"
    )

    wall, document, _ = run_cli([], root / "default")
    metrics, reference = document["metrics"], document["reference"]["metrics"]
    print(
        f"\ndefault run (python -m cfb_pin.optimize): {wall:.1f} s wall "
        f"(GA {document['ga']['seconds']:.1f} s, {document['ga']['generations']} generations, "
        f"{document['ga']['evaluations']} evaluations, stopped by {document['ga']['stopped_by']}; "
        f"IPOPT {document['polish']['status']})"
    )
    print(f"  {'':10s} {'this run':>12s} {'Table II':>12s}")
    for key in ("J", "E_T", "I_mean", "M", "d_G"):
        print(f"  {key:10s} {metrics[key]:12.6g} {reference[key]:12.6g}")

    if not args.skip_scan:
        wall, document, stdout = run_cli(["--scan"], root / "scan")
        print(f"\nfull scan (python -m cfb_pin.optimize --scan, {os.cpu_count()} processes): {wall:.1f} s wall")
        print("  " + "\n  ".join(line for line in stdout.splitlines()[1:]))

    problem = Problem()
    ga_versus_ipopt(problem)
    ga_overhead(problem)


if __name__ == "__main__":
    main()
