"""Wall time of ``python -m cfb_pin.optimize`` (default run and full scan), GA-only versus GA + IPOPT, GA overhead.

Run: python benchmarks/bench_optimize.py [--skip-scan] [--out DIR] [--ga-loop-only]

1. The default run (paper problem, weights (0.9, 0, 0.1), GA 260 x <= 3500 generations, IPOPT) as a
   subprocess, wall time from launch to exit, and its metrics beside the Table II design's.
2. The full paper protocol (``--scan``: 36 combinations + the torque-only design on all cores, each
   GA 260 x <= 3500 + IPOPT, selection and comparison), wall time.
3. GA only versus GA + IPOPT: J reached and evaluations used, for the paper's GA and for the quick GA.
4. Per-generation overhead of the GA loop (CPU time outside the evaluator): ArrayGA with its compiled
   generation kernel drawing its own numbers (now), the kernel before that (numpy drew the numbers,
   ``ga_before.py``), the lean numpy operators, before them (``ga_before.py``, pymoo's operators; all
   four the same search) and pymoo's stock GA.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ga_before import ArrayGABefore, ArrayGAKernelBefore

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


class _TimedEvaluator:
    """An evaluator that adds up the CPU time of its own calls (the GA loop's overhead is the rest)."""

    def __init__(self, evaluator):
        self.evaluator, self.seconds = evaluator, 0.0

    def evaluate(self, *args, **kwargs):
        start = time.thread_time()
        try:
            return self.evaluator.evaluate(*args, **kwargs)
        finally:
            self.seconds += time.thread_time() - start

    def __getattr__(self, name):
        return getattr(self.evaluator, name)


def _overhead(problem, evaluator, settings, algorithm=None) -> tuple[float, float, float]:
    """(overhead, evaluation) CPU ms per generation and the J reached, one run of the GA."""
    timed = _TimedEvaluator(evaluator)
    start = time.thread_time()
    if algorithm is None:
        result = run_ga(problem, settings=settings, seed=0, evaluator=timed)
        generations, J = result.generations, result.J
    else:
        from pymoo.optimize import minimize

        result = minimize(DesignProblem(problem, timed), algorithm, make_termination(settings), seed=0)
        generations, J = result.algorithm.n_gen - 1, float(result.F[0])
    total = time.thread_time() - start
    return 1e3 * (total - timed.seconds) / generations, 1e3 * timed.seconds / generations, J


def ga_overhead(problem: Problem, generations: int = 200, rounds: int = 3) -> None:
    """CPU time per generation outside the evaluator: today's ArrayGA, the one before, pymoo's stock GA."""
    from pymoo.algorithms.soo.nonconvex.ga import GA

    from cfb_pin.optim.ga import run as ga_module

    print(f"\nGA loop overhead per generation of 260 (CPU time outside the evaluator, best of {rounds}, 1 thread)")
    settings = GASettings(generations=generations, stall_generations=generations)
    rows = {}
    with BatchEvaluator(problem, threads=1) as evaluator:
        for _ in range(rounds):
            for label, cls, kernel in (
                ("ArrayGA before (pymoo operators)", ArrayGABefore, "off"),
                ("ArrayGA, lean numpy operators", ga_module.ArrayGA, "off"),
                ("ArrayGA, compiled kernel, numpy draws", ArrayGAKernelBefore, "on"),
                ("ArrayGA, compiled kernel (now)", ga_module.ArrayGA, "on"),
            ):
                original, ga_module.ArrayGA = ga_module.ArrayGA, cls
                os.environ["CFB_PIN_GA_KERNEL"] = kernel
                try:
                    overhead, evaluation, J = _overhead(problem, evaluator, settings)
                finally:
                    ga_module.ArrayGA = original
                    os.environ.pop("CFB_PIN_GA_KERNEL")
                best = rows.get(label, (math.inf,))
                rows[label] = min(best, (overhead, evaluation, J))
        for duplicates in (True, False):
            rows[f"pymoo GA (eliminate_duplicates={duplicates})"] = _overhead(
                problem, evaluator, settings, GA(pop_size=260, eliminate_duplicates=duplicates)
            )
    for label, (overhead, evaluation, J) in rows.items():
        print(f"  {label:40s} {overhead:6.2f} ms   (evaluation {evaluation:.2f} ms; J after {generations}: {J:.9f})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-scan", action="store_true", help="skip the full scan (about 5 minutes)")
    parser.add_argument("--out", type=Path, help="keep the results folders here (default: a temporary folder)")
    parser.add_argument("--ga-loop-only", action="store_true", help="only the GA loop overhead (about a minute)")
    args = parser.parse_args()
    if args.ga_loop_only:
        ga_overhead(Problem())
        return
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
