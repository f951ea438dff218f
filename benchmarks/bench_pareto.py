"""Wall time, evaluations and hypervolume of ``python -m cfb_pin.optimize --pareto`` against the weight scan.

Run: python benchmarks/bench_pareto.py [--scan DIR] [--out DIR] [--config FILE.toml]

1. The Pareto run at the default settings ([pareto] in examples/paper.toml: NSGA-II 200 x 300, 24 epsilon
   points per front, one warm-start sweep) as a subprocess: wall time from launch to exit, NSGA-II
   evaluations, IPOPT NLPs and solves, the front's size and E_T coverage.
2. The hypervolume of the front and of the weight scan's 37 designs in the same normalised space
   (log10 E_T, I_mean, M, min-max over both sets, reference point 1.1), when a scan folder is given (or
   found as results/scan); without one the scan is run first (``optimize --scan``, ~3 min on two cores).
3. Where the scan's compromise and Table II sit: the mass and inertia they carry above the front at
   their own E_T.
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


def run(args: list[str]) -> tuple[float, str]:
    """Wall time (s) and stdout of one ``python -m cfb_pin.optimize`` run."""
    start = time.perf_counter()
    completed = subprocess.run(
        [sys.executable, "-m", "cfb_pin.cli.optimize", *args, "--quiet"], capture_output=True, text=True, check=True
    )
    return time.perf_counter() - start, completed.stdout


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scan", type=Path, help="a weight scan's results folder (default: results/scan, else run)")
    parser.add_argument("--out", type=Path, help="folder of the Pareto run (default: a temporary folder)")
    parser.add_argument("--config", type=Path, help="a TOML run configuration (default: the paper's)")
    args = parser.parse_args()
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}"
    )
    root = Path(tempfile.mkdtemp(prefix="bench_pareto_"))
    config = ["--config", str(args.config)] if args.config else []
    scan = args.scan if args.scan is not None else Path("results") / "scan"
    if not (scan / "results.json").is_file():
        scan = root / "scan"
        seconds, _ = run(["--scan", "--out", str(scan), *config])
        print(f"weight scan (36 combinations + torque-only): {seconds:.1f} s wall")
    out = args.out if args.out is not None else root / "pareto"
    seconds, stdout = run(["--pareto", "--out", str(out), "--compare-scan", str(scan), *config])
    document = json.loads((out / "pareto.json").read_text())
    nsga, refinement, summary = document["nsga"], document["refinement"], document["summary"]
    span = summary["coverage"]
    print(f"\n--pareto at the default settings: {seconds:.1f} s wall (NSGA-II {nsga['seconds']:.1f} s)")
    print(
        f"  NSGA-II: {nsga['algorithm']} {nsga['population']} x {nsga['generations']} generations, "
        f"{nsga['evaluations']} evaluations, {nsga['feasible']} feasible at the end"
    )
    print(
        f"  IPOPT: {refinement['nlps']} NLPs ({refinement['converged']} converged and feasible), "
        f"{refinement['ipopt_solves']} solves"
    )
    print(
        f"  front: {len(document['points'])} points, E_T {span['E_T_min']:.4g} to {span['E_T_max']:.4g} N mm "
        f"({span['decades']:.2f} decades), largest gap {span['largest_gap_decades']:.3f} decades"
    )
    hv = summary["hypervolume"]
    print(f"  hypervolume ({hv['space']}):")
    print(
        f"    front {hv['values']['front']:.4f}   scan ({hv['scan_designs']} feasible designs) "
        f"{hv['values']['scan']:.4f}   ratio {hv['ratio']:.3f}"
    )
    best = summary["best_J"]
    print(f"  lowest J(0.9, 0, 0.1) on the front: {best['J']:.6f}")
    for where in summary["references"] + summary.get("scan", []):
        m, i = where.get("excess_M"), where.get("excess_I_mean")
        if m is not None and i is not None:
            print(
                f"  {where['name']}: E_T {where['E_T']:.4g} N mm, M {where['M']:.2f} g ({m:+.3g} g against the "
                f"front), I_mean {where['I_mean']:.0f} g mm^2 ({i:+.4g}), dominated: {where['dominated']}"
            )
    dominated = sum(w["front"]["dominated"] for w in summary.get("scan", []))
    print(f"  scan designs dominated by the front: {dominated} of {len(summary.get('scan', []))}")
    print("\n" + stdout)


if __name__ == "__main__":
    main()
