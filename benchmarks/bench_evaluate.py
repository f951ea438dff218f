"""Designs per second of the batch evaluator (full objective and constraints), serial and threaded.

Run: python benchmarks/bench_evaluate.py [--population 260] [--repeats 200]
Prints the best-of-5 throughput for CasADi's virtual machine, compiled serial and compiled threaded.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from cfb_pin.model.evaluator import BatchEvaluator
from cfb_pin.model.problem import Problem


def throughput(evaluator: BatchEvaluator, population: np.ndarray, repeats: int) -> float:
    """Best-of-5 designs per second over ``repeats`` evaluations of ``population``."""
    evaluator.evaluate(population)  # warm-up: builds the map
    best = float("inf")
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(repeats):
            evaluator.evaluate(population)
        best = min(best, (time.perf_counter() - start) / repeats)
    return population.shape[0] / best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--population", type=int, default=260, help="designs per evaluation (default 260)")
    parser.add_argument("--repeats", type=int, default=200, help="evaluations per timing (default 200)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    problem = Problem()
    lower, upper = problem.bounds.as_arrays()
    rng = np.random.default_rng(args.seed)
    population = lower + (upper - lower) * rng.random((args.population, lower.size))
    print(
        f"cfb_pin batch evaluator: {args.population} random designs, {problem.workspace.samples} samples, "
        f"full objective and constraints; {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores"
    )
    start = time.perf_counter()
    compiled = BatchEvaluator(problem, threads=1)
    print(f"  build + compile (or load from cache): {time.perf_counter() - start:.1f} s")
    rows = [
        ("CasADi virtual machine, serial", BatchEvaluator(problem, compiled=False, threads=1), 5),
        ("compiled, serial", compiled, args.repeats),
        ("compiled, 2 threads", BatchEvaluator(problem, threads=2), args.repeats),
    ]
    for label, evaluator, repeats in rows:
        print(f"  {label:34s} {throughput(evaluator, population, repeats):>10,.0f} designs/s")


if __name__ == "__main__":
    main()
