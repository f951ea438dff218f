"""Command line: ``python -m cfb_pin.optimize`` optimizes a CFB-CTE branch (GA, then IPOPT) and writes a results folder.

With no arguments it optimizes the paper's problem at the paper's selected weights (0.9, 0, 0.1)
with the paper's GA settings; ``--scan`` runs all 36 weight combinations, selects the compromise and
compares it with the torque-only designs.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from ..errors import CfbPinError, ConfigError
from ..io.folder import OutputFolder
from .executor_options import add_executor_options, executor_from_args

__all__ = ["build_parser", "main"]

#: GA checkpoint of a single run inside --out (every 100 generations; removed when the GA ends). Plain data
#: (numpy arrays and JSON): nothing from a results folder is ever unpickled.
CHECKPOINT_FILE = "ga_checkpoint.npz"
DEFAULT_OUT = {
    "single": Path("results") / "optimize",
    "scan": Path("results") / "scan",
    "pareto": Path("results") / "pareto",
    "robust": Path("results") / "robust",
}


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (every option documented with its unit)."""
    parser = argparse.ArgumentParser(
        prog="python -m cfb_pin.optimize",
        description="Optimize the elastic branch of a CFB-CTE antagonistic VSA: a GA over the 11 design parameters "
        "(population 260, at most 3500 generations, stall 600 generations at ftol 1e-8), then IPOPT "
        "with exact derivatives under the same constraints. Without options: the paper's problem at the "
        "paper's weights (0.9, 0, 0.1). Writes results.json, table.md/.csv/.tex (Table II layout), "
        "torque.png and urdf/ into --out.",
    )
    parser.add_argument(
        "--scan",
        action="store_true",
        help="run the weight scan (w_I, w_M in 0, 0.1, ..., 0.5; w_T = 1 - w_I - w_M: 36 combinations) "
        "and the independent torque-only design in parallel processes, select the compromise "
        "(E_T < 2 N mm, lowest mean of min-max normalised E_T, I_mean, M, d_G) and compare it "
        "with the torque-only designs (a few minutes on two cores)",
    )
    parser.add_argument(
        "--pareto",
        action="store_true",
        help="the Pareto front of (E_T, I_mean, M): NSGA-II over the box, then IPOPT epsilon-constraint points along "
        "the E_T-M and E_T-I_mean fronts, merged into pareto.json with figures ([pareto] in the TOML sets the "
        "budget; a few minutes on two cores)",
    )
    parser.add_argument(
        "--compare-scan",
        type=Path,
        metavar="DIR",
        help="with --pareto: a weight scan's results folder whose designs are located against the front and whose "
        "hypervolume is compared with the front's [default: results/scan beside --out, if there]",
    )
    parser.add_argument(
        "--weights",
        metavar="W_T,W_I,W_M",
        help="objective weights (dimensionless, >= 0, summing to 1) for a single run "
        "[default: 0.9,0,0.1 or the config's]",
    )
    target = parser.add_mutually_exclusive_group()
    target.add_argument(
        "--target",
        metavar="A1,A2[,A3,...]",
        help="polynomial target torque tau_ref = a1 dtheta + a2 dtheta^2 + a3 dtheta^3 + ..., a_i in N mm/rad^i "
        "[default: 73.6,-35.5]",
    )
    target.add_argument(
        "--target-file",
        metavar="FILE.csv",
        type=Path,
        help="sampled target: a CSV with one header line, then flexion (rad) and torque (N mm) per line (>= 3 "
        "points, flexion strictly increasing), joined by a shape-preserving cubic (PCHIP); the workspace "
        "defaults to the file's flexion range",
    )
    target.add_argument(
        "--stiffness-profile",
        metavar="K0,K1[,...]",
        help="target stiffness K_ref = k0 + k1 dtheta + k2 dtheta^2 + ... (k_i in N mm/rad^(i+1)), integrated "
        "to a torque with tau_ref(0) = 0",
    )
    target.add_argument(
        "--stiffness-file",
        metavar="FILE.csv",
        type=Path,
        help="sampled target stiffness: a CSV of flexion (rad) and stiffness (N mm/rad), PCHIP, integrated to a "
        "torque from tau_ref(0) = 0 (the file must cover dtheta = 0)",
    )
    target.add_argument(
        "--stiffness-range",
        metavar="K_MIN,K_MAX,E_MIN,E_MAX",
        help="target from a desired antagonistic stiffness range: K_min and K_max in N mm/rad at "
        "preloads e_min and e_max in rad (a2 = (K_max - K_min) / (4 (e_max - e_min)), "
        "a1 = K_max / 2 - 2 a2 e_max)",
    )
    parser.add_argument(
        "--extrapolate",
        action="store_true",
        help="let a sampled target (--target-file, --stiffness-file) extend beyond its points",
    )
    parser.add_argument(
        "--workspace",
        metavar="START,STOP[,N]",
        help="flexion workspace: first and last sample in rad and the number of samples [default: 0,1,200, or a "
        "target file's flexion range at 200 samples]",
    )
    parser.add_argument(
        "--fit",
        choices=("rmse", "minimax"),
        help="torque error norm of J_T: rmse (E_T, the paper) or minimax (the largest error, a Chebyshev fit) "
        "[default: rmse]",
    )
    parser.add_argument(
        "--torque-band",
        type=float,
        metavar="B",
        help="hard constraint |tau_B - tau_ref| <= B at every workspace sample, N mm",
    )
    parser.add_argument(
        "--actuator-spec",
        metavar="FILE.toml",
        type=Path,
        help="an actuator-level spec (output stiffness range in N m/rad or N mm/rad over +-deflection in rad, the "
        "largest output torque, optionally a mass budget in g; see examples/actuator_spec.toml): derives the branch "
        "target and workspace, optimizes, then checks the actuator with the analytic antagonistic model and "
        "Pinocchio statics of its URDF over a (preload, deflection) grid, printing and storing "
        "(actuator_check.json) a pass/fail line per requirement; exit status 1 if one fails",
    )
    parser.add_argument(
        "--config",
        metavar="FILE.toml",
        type=Path,
        help="a whole problem and run configuration (bounds, target, workspace, material, weights, "
        "GA, IPOPT, scan, selection, seed); see examples/paper.toml. Command-line options "
        "override it",
    )
    parser.add_argument(
        "--seed",
        type=int,
        metavar="INT",
        help="base seed (non-negative); each weight combination derives its own seed from it "
        "[default: 0 or the config's]",
    )
    parser.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help=f"results folder [default: {DEFAULT_OUT['single']}; with --scan {DEFAULT_OUT['scan']}; with --pareto "
        f"{DEFAULT_OUT['pareto']}]",
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="a small GA for a first look (population 60, at most 300 generations, stall 100; one IPOPT start)",
    )
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue an interrupted scan in --out (finished combinations are kept; the settings "
        "must match); for a single run, reuse a finished results.json with the same settings "
        "or continue the GA from its checkpoint (saved every 100 generations)",
    )
    parser.add_argument("--no-polish", action="store_true", help="skip IPOPT (GA only)")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    add_executor_options(parser)

    from .robust import add_arguments

    add_arguments(parser)
    return parser


def _configure(args):
    from ..optim.config import RunConfig, apply_problem_options, load_config, parse_weights
    from ..optim.ga import GASettings

    config = load_config(args.config) if args.config is not None else RunConfig()
    problem = config.problem
    if args.weights is not None:
        if args.scan or args.pareto:
            raise ConfigError(
                "--weights is for a single run; --scan and --pareto set the weights themselves",
                key="weights",
                value=args.weights,
            )
        problem = problem.replace(weights=parse_weights(args.weights))
    problem = apply_problem_options(
        problem,
        target=args.target,
        target_file=args.target_file,
        stiffness_profile=args.stiffness_profile,
        stiffness_file=args.stiffness_file,
        stiffness_range=args.stiffness_range,
        extrapolate=args.extrapolate,
        workspace=args.workspace,
        fit=args.fit,
        torque_band=args.torque_band,
    )
    config = config.replace(problem=problem)
    if args.seed is not None:
        config = config.replace(seed=args.seed)
    if args.quick:  # only the GA's size: the config's other [ga] keys (operators, ftol) stay
        quick = {k: getattr(GASettings.quick(), k) for k in ("population", "generations", "stall_generations")}
        overridden = [
            f"ga.{k} = {getattr(config.ga, k)}"
            for k in quick
            if getattr(config.ga, k) != getattr(GASettings(), k) and getattr(config.ga, k) != quick[k]
        ]
        if overridden:
            print(f"note: --quick overrides the configuration's {', '.join(overridden)}", file=sys.stderr)
        config = config.replace(
            ga=config.ga.replace(**quick), polish=config.polish.__class__(**{**config.polish.to_dict(), "starts": 1})
        )
    if args.no_polish:
        config = config.replace(polish=config.polish.__class__(**{**config.polish.to_dict(), "enabled": False}))
    if args.workers is not None:
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
        if args.workers > cores:
            print(f"warning: --workers {args.workers} exceeds the {cores} cores here: using {cores}", file=sys.stderr)
            args.workers = cores
        config = config.replace(pareto=config.pareto.replace(workers=args.workers))
    return config.replace(executor=executor_from_args(args, config.executor))


def _print_comparison(metrics: dict, reference: dict) -> None:
    print(f"  {'':24s} {'this run':>14s} {'Table II (same model)':>22s}")
    for key, unit, fmt in (
        ("E_T", "N mm", ".5f"),
        ("max_torque_error", "N mm", ".5f"),
        ("I_mean", "g mm^2", ".1f"),
        ("M", "g", ".4f"),
        ("d_G", "mm", ".4f"),
        ("J", "-", ".6f"),
    ):
        this, other = (format(m[key], fmt) if m.get(key) is not None else "-" for m in (metrics, reference))
        print(f"  {key + ' (' + unit + ')':24s} {this:>14s} {other:>22s}")
    print(f"  {'feasible':24s} {str(bool(metrics['feasible'])):>14s} {str(bool(reference['feasible'])):>22s}")


def _apply_spec(args, config):
    """The configuration with the spec's branch target and workspace; refuses options that would contradict it."""
    from ..model.actuator_spec import load_actuator_spec

    given = [
        f"--{name.replace('_', '-')}"
        for name in (
            "target",
            "target_file",
            "stiffness_profile",
            "stiffness_file",
            "stiffness_range",
            "workspace",
            "scan",
        )
        if getattr(args, name) not in (None, False)
    ]
    if given:
        raise ConfigError(
            f"--actuator-spec sets the target and workspace itself and runs once; drop {given[0]}",
            key="actuator-spec",
            value=given,
        )
    spec = load_actuator_spec(args.actuator_spec)
    return config.replace(problem=spec.problem(config.problem)), spec


def _check_spec(spec, design, problem, out: Path) -> dict:
    """Check the actuator of ``design`` against ``spec``, print one line per requirement, write actuator_check.json."""
    from ..io.atomic import write_json_atomic
    from ..validation.actuator_check import check_actuator

    check = check_actuator(design, spec, problem)
    print(
        f"actuator check against {spec.source} ({spec.preloads} x {spec.deflections} (preload, deflection) grid, "
        "analytic model and Pinocchio statics of the actuator URDF):"
    )
    for line in check.lines():
        print(f"  {line}")
    document = check.to_dict()
    write_json_atomic(out / "actuator_check.json", document)
    return {"passed": document["passed"], "requirements": document["requirements"], "file": "actuator_check.json"}


def _single(config, folder, resume: bool, progress: bool, spec=None) -> int:
    from ..io.atomic import json_ready, read_json
    from ..io.results import design_rescue, write_results
    from ..model.design import TABLE_II
    from ..model.evaluator import BatchEvaluator, evaluate
    from ..optim.protocol import fit_quality, run_protocol, weights_seed

    problem, weights = config.problem, config.problem.weights
    settings = config.to_dict() if spec is None else {**config.to_dict(), "actuator_spec": spec.to_dict()}
    seed = weights_seed(config.seed, weights)
    print(
        f"cfb_pin.cli.optimize: weights (w_T, w_I, w_M) = {weights.as_tuple()}, target {problem.target.describe()} "
        f"on [{problem.workspace.start:g}, {problem.workspace.stop:g}] rad ({problem.workspace.samples} samples), "
        f"fit {problem.fit.norm}"
        f"{'' if problem.fit.torque_band is None else f', band {problem.fit.torque_band:g} N mm'}, "
        f"GA {config.ga.population} x <= {config.ga.generations} "
        f"generations (stall {config.ga.stall_generations}, ftol {config.ga.ftol:g}), base seed {config.seed}"
    )
    out = folder.path
    existing = out / "results.json"
    if resume and existing.exists():
        document = read_json(existing, expect=dict, what="results file")
        if (
            document.get("settings") == json_ready(settings)
            and document.get("kind") == "single"
            and isinstance(document.get("metrics"), dict)
            and isinstance(document.get("reference"), dict)
        ):
            print(f"{existing} already holds this run (--resume): nothing to do")
            _print_comparison(document["metrics"], document["reference"]["metrics"])
            return 0
        print(f"{existing} holds another run; optimizing again")
    checkpoint = out / CHECKPOINT_FILE
    if checkpoint.exists() and not resume:
        checkpoint.unlink()
    elif checkpoint.exists():
        print(f"resuming the GA from {checkpoint} if it matches this run")
    start = time.perf_counter()
    with BatchEvaluator(problem, threads=os.cpu_count() or 1) as evaluator:
        run = run_protocol(
            problem,
            ga_settings=config.ga,
            polish_settings=config.polish,
            seed=seed,
            evaluator=evaluator,
            progress=progress,
            checkpoint=checkpoint,
        )
    elapsed = time.perf_counter() - start
    ga, polished = run.ga, run.polish
    print(
        f"GA: {ga.generations} generations ({ga.stopped_by}), {ga.evaluations} evaluations, best J = {ga.J:.6g}, "
        f"{'feasible' if ga.feasible else 'infeasible'} ({ga.seconds:.1f} s)"
    )
    if config.polish.enabled:
        print(
            f"IPOPT: {polished.status}, J {polished.reference_J:.6g} -> {run.metrics['J']:.6g}, largest smooth "
            f"constraint {polished.max_constraint:.2e}, {'kept' if polished.accepted else 'GA design kept'}"
        )
    fit = fit_quality(run.metrics, problem)
    extra = {"timing": {"total_seconds": elapsed}, "fit": fit.to_dict()}

    def write(staging):
        if spec is not None:
            extra["actuator_check"] = _check_spec(spec, run.design, problem, staging)
        return write_results(staging, problem, run.to_dict(), kind="single", settings=settings, extra=extra)

    paths = folder.publish(write, rescue=design_rescue(run.design))
    reference = evaluate(TABLE_II, problem).metrics()
    _print_comparison(run.metrics, reference)
    print(
        f"wall time {elapsed:.1f} s; wrote {len(paths)} files to {out}/ (results.json, table.md/.csv/.tex, "
        f"torque.png, urdf/{', actuator_check.json' if spec is not None else ''})"
    )
    if fit.poor:
        print(f"warning: {fit.message()} (exit status 1; results.json 'fit' says so)", file=sys.stderr)
    passed = spec is None or extra["actuator_check"]["passed"]
    return 0 if run.feasible and passed and not fit.poor else 1


def _scan(config, folder, resume: bool, progress: bool) -> int:
    from ..io.results import design_rescue, write_results, write_scan_outputs
    from ..model.design import TABLE_II
    from ..model.evaluator import evaluate
    from ..optim.protocol import fit_quality
    from ..optim.scan import combination_name, run_scan, summarize_scan, weight_grid

    grid = weight_grid(config.scan)
    s = config.scan
    print(
        f"cfb_pin.cli.optimize --scan: {len(grid)} weight combinations (step {s.step:g}, w_I <= {s.max_inertia:g}, "
        f"w_M <= {s.max_mass:g}){' + the torque-only design' if s.torque_only else ''}, GA "
        f"{config.ga.population} x <= {config.ga.generations} generations, base seed {config.seed}, on a "
        f"{config.executor.describe()}"
    )
    start = time.perf_counter()
    out = folder.path
    result = run_scan(
        config.problem,
        out,
        ga_settings=config.ga,
        polish_settings=config.polish,
        scan_settings=s,
        seed=config.seed,
        resume=resume,
        progress=progress,
        executor=config.executor,
    )
    summary = summarize_scan(result, config.problem, config.selection)
    compromise = summary.compromise
    fit = fit_quality(compromise.metrics, config.problem)
    compare = {"torque-only": result.torque_only.design} if result.torque_only is not None else None
    extra = {
        "scan": {
            **summary.to_dict(),
            "combinations": [e.name for e in result.entries],
            "entries": [
                {
                    "name": e.name,
                    "weights": list(e.weights.as_tuple()),
                    "metrics": e.metrics,
                    "design": e.design.to_dict(),
                }
                for e in result.entries
            ],
            "torque_only": None
            if result.torque_only is None
            else {"design": result.torque_only.design.to_dict(), "metrics": result.torque_only.metrics},
            "fingerprint": result.fingerprint,
        },
        "timing": {"total_seconds": time.perf_counter() - start, "computed_combinations": result.computed},
        "fit": fit.to_dict(),
    }
    weight_range = f"[0, {max(s.max_inertia, s.max_mass):g}], step {s.step:g}"

    def write(staging):
        write_results(
            staging,
            config.problem,
            compromise.record,
            kind="scan",
            settings=config.to_dict(),
            extra=extra,
            compare=compare,
            weight_range=weight_range,
        )
        write_scan_outputs(staging, result.entries, summary.selection)

    paths = folder.publish(write, rescue=design_rescue(compromise.design))
    elapsed = time.perf_counter() - start
    print(
        f"scan: {len(result.entries)} combinations{' + torque-only' if result.torque_only else ''} "
        f"({result.computed} computed now, the others loaded from {out / 'scan'}), "
        f"{int(summary.selection.kept.sum())} kept with E_T < {config.selection.max_torque_rmse:g} N mm"
    )
    print(f"selected compromise: {combination_name(compromise.weights)} (weights {compromise.weights.as_tuple()})")
    problem = config.problem.replace(weights=compromise.weights)
    _print_comparison(compromise.metrics, evaluate(TABLE_II, problem).metrics())
    for comparison in summary.comparisons:
        label = {
            "torque_only": "independent torque-only design (p only, structure at midpoints)",
            "scan_torque_only": "scan's torque-only candidate (w_I = w_M = 0)",
        }[comparison.name]
        print(
            f"{label}: E_T {comparison.E_T[0]:.4g} N mm; I_mean x{comparison.inertia_ratio:.3g}, "
            f"M x{comparison.mass_ratio:.3g}, d_G x{comparison.com_offset_ratio:.3g} "
            f"({comparison.d_G[0]:.3g} +- {comparison.d_G_sd[0]:.2g} mm vs {comparison.d_G[1]:.3g} +- "
            f"{comparison.d_G_sd[1]:.2g} mm) relative to the compromise"
        )
    print(
        f"wall time {elapsed:.1f} s; wrote {len(paths)} files to {out}/ and {len(result.entries)} combination files "
        f"to {out / 'scan'}/"
    )
    if fit.poor:
        print(f"warning: the compromise: {fit.message()} (exit status 1)", file=sys.stderr)
    return 1 if fit.poor else 0


def main(argv=None) -> int:
    """Run the command line; returns the exit status (0 ok, 1 infeasible or poorly fitting result, 2 bad input,
    130 interrupted)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    progress = not args.quiet and sys.stderr.isatty()
    try:
        from ._pareto import check_pareto_options

        check_pareto_options(args)
        config, spec = _configure(args), None
        if args.actuator_spec is not None:
            config, spec = _apply_spec(args, config)
        if args.robust:
            from .robust import run

            return run(config, args, args.out if args.out is not None else DEFAULT_OUT["robust"], progress)
        kind = "pareto" if args.pareto else "scan" if args.scan else "single"
        out = args.out if args.out is not None else DEFAULT_OUT[kind]
        if args.pareto:
            from ._pareto import run_pareto_command

            with OutputFolder(out, "python -m cfb_pin.optimize --pareto") as folder:  # locked, files staged
                return run_pareto_command(config, folder, args.resume, args.compare_scan, args.quick, progress)
        with OutputFolder(out, "python -m cfb_pin.optimize" + (" --scan" if args.scan else "")) as folder:
            from ..io.results import check_folder_kind

            check_folder_kind(folder.path, kind)
            if args.scan:
                return _scan(config, folder, args.resume, progress)
            return _single(config, folder, args.resume, progress, spec)
    except KeyboardInterrupt as exc:
        message = str(exc) or "interrupted"
        print(f"\n{message}", file=sys.stderr)
        return 130
    except CfbPinError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
