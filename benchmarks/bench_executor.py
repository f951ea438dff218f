"""The batch executor: overhead per task, the catalogue on 1 and 2 Dask workers, the scan on the pool vs a LocalCluster.

Run: python benchmarks/bench_executor.py [--rows N] [--skip-scan] [--skip-catalogue]

1. Overhead per task: 400 tasks that return at once, on a pool of 2 processes and on a LocalCluster of 2 worker
   processes (already started; its start-up time is printed separately): ms per task.
2. The catalogue: the first N rows (default all 12) of examples/catalogue.csv with the quick GA (60 x <= 300
   generations, one IPOPT start) on a LocalCluster of 1 and of 2 workers (start-up included) and on the pool:
   wall time, speed-up, and the overhead per row = wall time - (sum of the rows' own seconds) / workers, per row.
3. The scan: the paper's 36 combinations + the torque-only design with the quick GA, on the pool of 2 and on
   a LocalCluster of 2 (start-up included): wall time, and whether every combination's design is identical.

On a machine shared with other jobs the numbers are noisy: the load average is printed with them.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

from cfb_pin.executor import ExecutorSettings, executor_session, run_tasks
from cfb_pin.model.problem import Problem
from cfb_pin.optim.catalogue import run_catalogue
from cfb_pin.optim.catalogue_spec import read_spec
from cfb_pin.optim.ga import GASettings
from cfb_pin.optim.polish import PolishSettings
from cfb_pin.optim.scan import run_scan

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "catalogue.csv"
QUICK_GA, ONE_START = GASettings.quick(), PolishSettings(starts=1)


def echo(task):
    """A task that does nothing: what is left is the executor's own cost."""
    return task


def _load() -> str:
    return "load average " + " ".join(f"{x:.1f}" for x in os.getloadavg())


def overhead(n: int = 400) -> None:
    print(f"\n1. Overhead per task ({n} tasks returning at once) [{_load()}]")
    tasks = [{"seed": i} for i in range(n)]
    start = time.perf_counter()
    run_tasks(echo, tasks, ExecutorSettings(workers=2))
    pool = time.perf_counter() - start
    print(f"  pool of 2 processes (start included): {pool:.2f} s, {1e3 * pool / n:.2f} ms per task")
    settings = ExecutorSettings(cluster="local:2")
    start = time.perf_counter()
    with executor_session(settings):
        print(f"  LocalCluster of 2 workers: start-up {time.perf_counter() - start:.2f} s")
        start = time.perf_counter()
        run_tasks(echo, tasks, settings)
        dask = time.perf_counter() - start
    print(f"  LocalCluster of 2 workers (started): {dask:.2f} s, {1e3 * dask / n:.2f} ms per task")


def catalogue(rows: int) -> None:
    spec = read_spec(EXAMPLE)[:rows]
    print(f"\n2. Catalogue: {len(spec)} rows of {EXAMPLE.name}, quick GA + one IPOPT start [{_load()}]")
    print(f"  {'back-end':28s} {'wall (s)':>9s} {'rows (s)':>9s} {'speed-up':>9s} {'overhead/row (s)':>17s}")
    base = None
    for label, settings, workers in (
        ("LocalCluster, 1 worker", ExecutorSettings(cluster="local:1"), 1),
        ("LocalCluster, 2 workers", ExecutorSettings(cluster="local:2"), 2),
        ("pool, 1 process", ExecutorSettings(workers=1), 1),
        ("pool, 2 processes", ExecutorSettings(workers=2), 2),
    ):
        with tempfile.TemporaryDirectory() as folder:
            start = time.perf_counter()
            result = run_catalogue(spec, folder, ga_settings=QUICK_GA, polish_settings=ONE_START, executor=settings)
            wall = time.perf_counter() - start
        own = sum(e.record["seconds"] for e in result.entries if e.ok)
        base = wall if base is None else base
        print(f"  {label:28s} {wall:9.1f} {own:9.1f} {base / wall:9.2f} {(wall - own / workers) / len(spec):17.2f}")
        print(f"  {'':28s} feasible {sum(e.feasible for e in result.entries)}/{len(spec)}, failed {len(result.failed)}")


def scan() -> None:
    print(f"\n3. Scan: 36 combinations + torque-only, quick GA + one IPOPT start [{_load()}]")
    designs = {}
    for label, settings in (
        ("pool, 2 processes", ExecutorSettings(workers=2)),
        ("LocalCluster, 2 workers", ExecutorSettings(cluster="local:2")),
    ):
        with tempfile.TemporaryDirectory() as folder:
            start = time.perf_counter()
            result = run_scan(Problem(), folder, ga_settings=QUICK_GA, polish_settings=ONE_START, executor=settings)
            wall = time.perf_counter() - start
        designs[label] = [e.design for e in result.entries] + [result.torque_only.design]
        print(f"  {label:28s} {wall:8.1f} s")
    first, second = designs.values()
    print(f"  identical designs on both back-ends: {first == second}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=12, help="catalogue rows to run (of 12)")
    parser.add_argument("--skip-scan", action="store_true")
    parser.add_argument("--skip-catalogue", action="store_true")
    args = parser.parse_args()
    print(f"cfb_pin executor benchmark: {platform.processor() or platform.machine()}, {os.cpu_count()} cores")
    overhead()
    if not args.skip_catalogue:
        catalogue(args.rows)
    if not args.skip_scan:
        scan()


if __name__ == "__main__":
    main()
