"""Designs per second of the batch evaluator (full objective and constraints): before and after the SIMD code.

Run: python benchmarks/bench_evaluate.py [--population 260] [--repeats 100] [--rounds 7] [--fast]
Every evaluator is timed in the same run, round-robin (so a busy machine slows them alike), and the
best round counts: the same mathematics in plain vectorised numpy (``numpy_model.py``, one thread),
CasADi's virtual machine, CasADi's scalar library (the code before the SIMD path), the SIMD library
(exact mode; ``--fast`` adds the fast mode), serial and on 2 threads. Then what the 2 cores can give: two
threads each evaluating its own population serially (no split, so no hand-over), and the ceiling the exact
mode's divisions and square roots alone set per core (``divider_ceiling.py``).
"""

from __future__ import annotations

import argparse
import os
import platform
import threading
import time

import numpy as np
from divider_ceiling import divider_ceiling
from numpy_model import numpy_metrics

from cfb_pin.model.evaluator import BatchEvaluator, design_function
from cfb_pin.model.problem import Problem


class NumpyEvaluator:
    """:func:`numpy_model.numpy_metrics` behind the evaluator's ``evaluate``/``close``."""

    def __init__(self, problem: Problem):
        self.problem = problem

    def evaluate(self, population):
        return numpy_metrics(population, self.problem)

    def close(self) -> None:
        pass


def best_rates(evaluators: dict, population: np.ndarray, repeats: dict, rounds: int) -> dict:
    """Best-of-``rounds`` designs per second of each evaluator, timed round-robin."""
    best = dict.fromkeys(evaluators, float("inf"))
    for evaluator in evaluators.values():
        evaluator.evaluate(population)  # warm-up
    for _ in range(rounds):
        for label, evaluator in evaluators.items():
            start = time.perf_counter()
            for _ in range(repeats[label]):
                evaluator.evaluate(population)
            best[label] = min(best[label], (time.perf_counter() - start) / repeats[label])
    return {label: population.shape[0] / seconds for label, seconds in best.items()}


def independent_rate(problem: Problem, population: np.ndarray, repeats: int, rounds: int, threads: int = 2) -> float:
    """Designs/s of ``threads`` threads, each evaluating its own copy of ``population`` serially, best round."""
    evaluators = [BatchEvaluator(problem, threads=1) for _ in range(threads)]
    copies = [population.copy() for _ in range(threads)]

    def work(evaluator, rows):
        for _ in range(repeats):
            evaluator.evaluate(rows)

    best = float("inf")
    for _ in range(rounds):
        workers = [threading.Thread(target=work, args=pair) for pair in zip(evaluators, copies)]
        start = time.perf_counter()
        for worker in workers:
            worker.start()
        for worker in workers:
            worker.join()
        best = min(best, time.perf_counter() - start)
    return threads * repeats * population.shape[0] / best


def print_ceiling(problem: Problem, rates: dict, independent: float) -> None:
    """The exact mode's ceiling on this machine: its divisions and square roots per design, per core."""
    ceiling = divider_ceiling(design_function(problem.workspace))
    if ceiling is None:
        print("  (no compiler: no divider ceiling)")
        return
    print(
        f"  divide/sqrt unit ({ceiling['isa']} x{ceiling['width']}): {ceiling['division_ns']:.2f} ns per vector "
        f"division, {ceiling['root_ns']:.2f} ns per square root; {ceiling['mix'][0]} + {ceiling['mix'][1]} of them "
        f"{ceiling['mix_ns']:.1f} ns (sum {ceiling['mix_predicted_ns']:.1f} ns: one unit does both)"
    )
    serial = rates["SIMD library (now), serial"]
    print(
        f"  exact mode: {ceiling['divisions']} divisions + {ceiling['roots']} square roots per design -> at most "
        f"{ceiling['ceiling']:,.0f} designs/s per core, {2 * ceiling['ceiling']:,.0f} on 2 cores (serial SIMD "
        f"reaches {serial / ceiling['ceiling']:.0%} of it; 2 threads on their own populations {independent:,.0f})"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--population", type=int, default=260, help="designs per evaluation (default 260)")
    parser.add_argument("--repeats", type=int, default=100, help="evaluations per timing (default 100)")
    parser.add_argument("--rounds", type=int, default=7, help="timings per evaluator, best counts (default 7)")
    parser.add_argument("--fast", action="store_true", help="also time the fast SIMD mode (one more compile)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    problem = Problem()
    lower, upper = problem.bounds.as_arrays()
    rng = np.random.default_rng(args.seed)
    population = lower + (upper - lower) * rng.random((args.population, lower.size))
    print(
        f"cfb_pin batch evaluator: {args.population} random designs, {problem.workspace.samples} samples, "
        f"full objective and constraints; {platform.processor() or platform.machine()}, {os.cpu_count()} cores"
    )
    start = time.perf_counter()
    simd = BatchEvaluator(problem, threads=1)
    scalar = BatchEvaluator(problem, threads=1, simd=False)
    print(f"  build + compile (or load from cache): {time.perf_counter() - start:.1f} s; SIMD code: {simd.backend}")
    reference = simd.evaluate(population)
    metrics, margins = numpy_metrics(population, problem)
    both = np.isfinite(reference.metrics)
    deviation = np.abs(metrics - reference.metrics)[both] / np.maximum(1.0, np.abs(reference.metrics[both]))
    print(f"  numpy model vs compiled: metrics equal to {deviation.max():.1e} (relative, floor 1)")
    evaluators = {
        "plain numpy (same mathematics), serial": NumpyEvaluator(problem),
        "CasADi virtual machine, serial": BatchEvaluator(problem, compiled=False, threads=1),
        "scalar library (before), serial": scalar,
        "SIMD library (now), serial": simd,
        "scalar library (before), 2 threads": BatchEvaluator(problem, threads=2, simd=False),
        "SIMD library (now), 2 threads": BatchEvaluator(problem, threads=2),
    }
    if args.fast:
        evaluators["SIMD fast mode, 2 threads"] = BatchEvaluator(problem, threads=2, exact=False)
    repeats = {label: 2 if "virtual" in label or "numpy" in label else args.repeats for label in evaluators}
    rates = best_rates(evaluators, population, repeats, args.rounds)
    for label, rate in rates.items():
        print(f"  {label:38s} {rate:>12,.0f} designs/s")
    before, now = rates["scalar library (before), 2 threads"], rates["SIMD library (now), 2 threads"]
    numpy_rate = rates["plain numpy (same mathematics), serial"]
    print(f"  SIMD / scalar library, 2 threads: {now / before:.1f}x")
    print(f"  SIMD on 2 threads / plain numpy:  {now / numpy_rate:.0f}x")
    independent = independent_rate(problem, population, args.repeats, args.rounds)
    print(f"  {'SIMD library, 2 threads on their own populations':38s} {independent:>12,.0f} designs/s")
    print_ceiling(problem, rates, independent)
    for evaluator in evaluators.values():
        evaluator.close()


if __name__ == "__main__":
    main()
