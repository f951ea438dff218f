"""The results folder of an optimization: results.json, the Table II layout (Markdown, CSV, LaTeX), figures, URDF.

Layout of ``folder``::

    results.json        design (11 values by name), metrics, margins, GA history, IPOPT status, settings,
                        seed, package versions, the Table II design under the same problem
    table.md|csv|tex    the parameter table in the layout of the paper's Table II
    torque.png|pdf      branch torque against the target over the workspace, and the error
    urdf/               cfb_cte.urdf (one branch) and vsa.urdf (the actuator), from cfb_pin.description.urdf
    scan_table.md|csv   (scan only) every combination's metrics, whether kept, its score
    heatmap.png|pdf     (scan only) E_T, I_mean, M, d_G over the (w_I, w_M) grid, the compromise starred
"""

from __future__ import annotations

import csv
import io
import platform
from collections.abc import Mapping
from pathlib import Path

import casadi as ca
import numpy as np

from ..model.design import PARAMETER_NAMES, PARAMETER_UNITS, TABLE_II, Design
from ..model.evaluator import Evaluation, evaluate
from ..model.geometry import pose
from ..model.mass_properties import components
from ..model.problem import Problem, Weights
from ..optim.selection import com_offsets
from .atomic import json_ready, read_json, write_json_atomic, write_text_atomic

__all__ = [
    "RESULTS_SCHEMA",
    "TABLE_COLUMNS",
    "versions",
    "gear_inertia",
    "parameter_table",
    "table_markdown",
    "table_csv",
    "table_latex",
    "torque_figure",
    "scan_table_rows",
    "heatmap_figure",
    "write_results",
    "write_scan_outputs",
    "check_folder_kind",
    "design_rescue",
]

#: Version of the results.json layout.
RESULTS_SCHEMA = 1
#: Columns of the paper's Table II.
TABLE_COLUMNS = ("Parameter", "Symbol", "Unit", "Range/constraint", "Result")

_ROWS = {  # name: (label, LaTeX symbol, plain symbol, decimals)
    "l1": ("Link 1", r"$l_1$", "l1", 3),
    "l2": ("Link 2", r"$l_2$", "l2", 3),
    "l3": ("Link 3", r"$l_3$", "l3", 3),
    "l4": ("Link 4", r"$l_4$", "l4", 3),
    "theta0": ("Initial angle", r"$\theta_0$", "theta0", 4),
    "k": ("Spring stiffness", r"$k$", "k", 4),
    "b": ("Link width", r"$b$", "b", 3),
    "t": ("Link thickness", r"$t$", "t", 3),
    "t_g": ("Gear thickness", r"$t_g$", "t_g", 3),
    "alpha_o": ("Gear ratio factor", r"$\alpha_o$", "alpha_o", 4),
    "rho_h": ("Hole ratio", r"$\rho_h$", "rho_h", 4),
}
_UNITS_LATEX = {
    "mm": "mm",
    "rad": "rad",
    "N/mm": "N/mm",
    "-": "--",
    "g": "g",
    "g mm^2": r"$\mathrm{g\,mm^2}$",
    "N mm": r"$\mathrm{N\,mm}$",
}


def versions() -> dict:
    """Versions of Python, cfb_pin and the numerical dependencies."""
    import pymoo

    from .._version import __version__

    return {
        "python": platform.python_version(),
        "cfb_pin": __version__,
        "numpy": np.__version__,
        "casadi": ca.__version__,
        "pymoo": pymoo.__version__,
        "platform": platform.platform(),
    }


def gear_inertia(design: Design, density: float) -> float:
    """I_g = m_g (r_o^2 + r_h^2) / 2 of the gear annulus, g mm^2."""
    x = ca.DM(design.to_array())
    gear = components(pose(0.0, x), x, density)[-1]
    return float(gear.inertia)


def _range(problem: Problem, name: str) -> str:
    i = PARAMETER_NAMES.index(name)
    lo, hi = problem.bounds.lower[i], problem.bounds.upper[i]
    return f"[{lo:g}, {hi:g}]" if lo != hi else f"fixed at {lo:g}"


def parameter_table(
    design: Design, weights: Weights, evaluation: Evaluation, problem: Problem, weight_range: str = "given"
) -> list[dict]:
    """Rows of the paper's Table II for a design: weights, the 11 parameters, computed quantities.

    Each row: ``parameter``, ``symbol`` (LaTeX), ``name`` (plain), ``unit``, ``range``, ``value`` (float)
    and ``text`` (the value at the paper's precision).

    Args:
        design: The design.
        weights: The weights it was optimized for.
        evaluation: Its full evaluation on ``problem``.
        problem: The design problem (bounds).
        weight_range: Range text of w_I and w_M (e.g. ``[0, 0.5], step 0.1`` for a scan).
    """
    rows = _weight_rows(weights, weight_range)
    for name in PARAMETER_NAMES:
        label, symbol, plain, decimals = _ROWS[name]
        value = getattr(design, name)
        rows.append(
            _row(label, symbol, plain, PARAMETER_UNITS[name], _range(problem, name), value, f"{value:.{decimals}f}")
        )
    for label, symbol, plain, unit, value, text in _computed(design, evaluation, problem.material.density):
        text = text if text is not None else f"{value:.0f}"
        rows.append(_row(label, symbol, plain, unit, "Computed", float(value), text))
    return rows


def _row(parameter: str, symbol: str, name: str, unit: str, range_text: str, value, text: str) -> dict:
    return dict(parameter=parameter, symbol=symbol, name=name, unit=unit, range=range_text, value=value, text=text)


def _weight_rows(weights: Weights, weight_range: str) -> list[dict]:
    """w_T (1 - w_I - w_M), then w_I and w_M over ``weight_range``."""
    rows = []
    for label, name, value in (
        ("Torque", "T", weights.torque),
        ("Inertia", "I", weights.inertia),
        ("Mass", "M", weights.mass),
    ):
        range_text = r"w_T = 1 - w_I - w_M >= 0" if name == "T" else weight_range
        rows.append(_row(f"{label} weight", rf"$w_{name}$", f"w_{name}", "-", range_text, value, f"{value:.4f}"))
    return rows


def _computed(design: Design, evaluation: Evaluation, density: float) -> list[tuple]:
    """(label, LaTeX symbol, plain symbol, unit, value, text or None for 0 decimals) of the computed rows."""
    return [
        ("Total mass", r"$M_{tot}$", "M", "g", evaluation.M, f"{evaluation.M:.1f}"),
        ("Gear inertia", r"$I_g$", "I_g", "g mm^2", gear_inertia(design, density), None),
        ("Torque RMSE", r"$E_T$", "E_T", "N mm", evaluation.E_T, f"{evaluation.E_T:.4f}"),
        (
            "Max torque error",
            r"$e_{max}$",
            "max_torque_error",
            "N mm",
            evaluation.max_torque_error,
            f"{evaluation.max_torque_error:.4f}",
        ),
        (
            "Mean equivalent inertia",
            r"$\bar I_{eq}$",
            "I_mean",
            "g mm^2",
            evaluation.I_mean,
            f"{evaluation.I_mean:.0f}",
        ),
        ("Mean COM offset", r"$d_G$", "d_G", "mm", evaluation.d_G, f"{evaluation.d_G:.3f}"),
        ("Objective", r"$J$", "J", "-", evaluation.J, f"{evaluation.J:.6f}"),
    ]


def table_markdown(rows: list[dict]) -> str:
    """The table as GitHub Markdown."""
    lines = ["| " + " | ".join(TABLE_COLUMNS) + " |", "|" + "---|" * len(TABLE_COLUMNS)]
    for r in rows:
        unit = r["unit"].replace("^2", "²") if r["unit"] != "-" else "–"
        lines.append(f"| {r['parameter']} | {r['symbol']} | {unit} | {r['range']} | {r['text']} |")
    return "\n".join(lines) + "\n"


def table_csv(rows: list[dict]) -> str:
    """The table as CSV (plain symbols, full-precision values)."""
    stream = io.StringIO()
    writer = csv.writer(stream, lineterminator="\n")
    writer.writerow(["parameter", "symbol", "unit", "range", "value"])
    for r in rows:
        writer.writerow([r["parameter"], r["name"], r["unit"], r["range"], repr(float(r["value"]))])
    return stream.getvalue()


def _latex_range(text: str) -> str:
    if text == r"w_T = 1 - w_I - w_M >= 0":
        return r"$w_T=1-w_I-w_M,\; w_T\ge0$"
    return text.replace("[", "$[").replace("]", "]$").replace(", ", ",") if text.startswith("[") else text


def table_latex(
    rows: list[dict], caption: str = "Main design parameters and optimization results of the CFB-CTE"
) -> str:
    """The table as a LaTeX ``table`` with booktabs rules, as in the paper."""
    lines = [
        r"\begin{table}[!t]",
        rf"\caption{{{caption}}}",
        r"\centering",
        r"\begin{tabular}{lcclc}",
        r"\toprule",
        " & ".join(TABLE_COLUMNS) + r" \\",
        r"\midrule",
    ]
    for r in rows:
        lines.append(
            f"{r['parameter']} & {r['symbol']} & {_UNITS_LATEX.get(r['unit'], r['unit'])} & "
            f"{_latex_range(r['range'])} & {r['text']} " + r"\\"
        )
    lines += [r"\bottomrule", r"\end{tabular}", r"\end{table}"]
    return "\n".join(lines) + "\n"


def torque_figure(stem, evaluation: Evaluation, others: dict | None = None, title: str | None = None) -> list[Path]:
    """Write :func:`cfb_pin.plots.plot_torque_fit` as ``stem.png`` and ``stem.pdf``."""
    from ..plots import plot_torque_fit, save_figure

    return save_figure(plot_torque_fit(evaluation, others, title), stem)


def scan_table_rows(entries, selection) -> list[dict]:
    """One row per scan combination: weights, metrics, kept, score, selected.

    Args:
        entries: The scan entries (:class:`cfb_pin.optim.scan.ScanEntry`), or their stored records (the
            ``scan.entries`` of a results.json: ``weights`` and ``metrics`` keys).
        selection: The :class:`cfb_pin.optim.selection.Selection`, or its stored form (``scan.selection``).
    """

    def field(item, name):
        return item[name] if isinstance(item, Mapping) else getattr(item, name)

    index, kept, scores = (field(selection, name) for name in ("index", "kept", "scores"))
    rows = []
    for i, entry in enumerate(entries):
        m = field(entry, "metrics")
        weights = Weights.coerce(field(entry, "weights"))
        score = scores[i]
        rows.append(
            {
                "w_T": weights.torque,
                "w_I": weights.inertia,
                "w_M": weights.mass,
                "E_T": m["E_T"],
                "max_torque_error": m.get("max_torque_error"),
                "I_mean": m["I_mean"],
                "M": m["M"],
                "d_G": m["d_G"],
                "J": m["J"],
                "feasible": bool(m["feasible"]),
                "kept": bool(kept[i]),
                "score": float(score) if score is not None and np.isfinite(score) else None,
                "selected": i == index,
            }
        )
    return rows


def _scan_markdown(rows) -> str:
    head = (
        "| w_T | w_I | w_M | E_T (N mm) | e_max (N mm) | I_mean (g mm²) | M (g) | d_G (mm) | J | feasible | kept "
        "| score |"
    )
    lines = [head, "|" + "---|" * 12]
    for r in rows:
        score = "–" if r["score"] is None else f"{r['score']:.4f}"
        mark = " **(selected)**" if r["selected"] else ""
        e_max = "–" if r["max_torque_error"] is None else f"{r['max_torque_error']:.4f}"
        lines.append(
            f"| {r['w_T']:.1f} | {r['w_I']:.1f} | {r['w_M']:.1f} | {r['E_T']:.4f} | {e_max} | {r['I_mean']:.0f} | "
            f"{r['M']:.2f} | {r['d_G']:.3f} | {r['J']:.6f} | {'yes' if r['feasible'] else 'no'} | "
            f"{'yes' if r['kept'] else 'no'} | {score}{mark} |"
        )
    return "\n".join(lines) + "\n"


def _scan_csv(rows) -> str:
    stream = io.StringIO()
    writer = csv.DictWriter(stream, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: ("" if v is None else repr(v) if isinstance(v, float) else v) for k, v in r.items()})
    return stream.getvalue()


def heatmap_figure(stem, rows: list[dict]) -> list[Path]:
    """Write :func:`cfb_pin.plots.plot_weight_heatmaps` as ``stem.png`` and ``stem.pdf``."""
    from ..plots import plot_weight_heatmaps, save_figure

    return save_figure(plot_weight_heatmaps(rows), stem)


def write_results(
    folder,
    problem: Problem,
    record: dict,
    *,
    kind: str = "single",
    settings: dict | None = None,
    extra: dict | None = None,
    compare: dict | None = None,
    weight_range: str = "given",
) -> list[Path]:
    """Write the results folder of one optimized design.

    Args:
        folder: Output folder (created).
        problem: The design problem the design was optimized on (its weights are replaced by the record's).
        record: :meth:`OptimizationRun.to_dict` (or a stored scan record) of the design.
        kind: ``"single"`` or ``"scan"``.
        settings: Settings to store (GA, IPOPT, scan...).
        extra: More top-level keys for results.json (e.g. the scan summary).
        compare: ``{label: Design}`` drawn in the torque figure beside the design.
        weight_range: Range text of the weights' rows in the table.

    Returns:
        The files written.
    """
    from ..description.urdf import write_urdfs

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    weights = Weights.coerce(record["weights"])
    problem = problem.replace(weights=weights)
    design = Design.from_dict(record["design"])
    evaluation = evaluate(design, problem)
    reference = evaluate(TABLE_II, problem)
    density = problem.material.density
    rows = parameter_table(design, weights, evaluation, problem, weight_range)
    paths = [
        write_text_atomic(folder / "table.md", table_markdown(rows)),
        write_text_atomic(folder / "table.csv", table_csv(rows)),
        write_text_atomic(folder / "table.tex", table_latex(rows)),
    ]
    others = {"Table II": reference}
    for label, other in (compare or {}).items():
        others[label] = evaluate(other, problem)
    paths += torque_figure(
        folder / "torque",
        evaluation,
        others,
        title=f"weights ({weights.torque:g}, {weights.inertia:g}, {weights.mass:g})",
    )
    paths += write_urdfs(design, folder / "urdf", material=problem.material)
    offsets = com_offsets(evaluation, density)
    document = {
        "schema": RESULTS_SCHEMA,
        "kind": kind,
        **record,
        "units": {
            **PARAMETER_UNITS,
            "E_T": "N mm",
            "max_torque_error": "N mm",
            "I_mean": "g mm^2",
            "M": "g",
            "d_G": "mm",
            "l0": "mm",
            "gear_inertia": "g mm^2",
        },
        "derived": {
            "gear_inertia": gear_inertia(design, density),
            "d_G_sd": float(np.std(offsets)),
        },
        "reference": {
            "name": "Table II",
            "design": TABLE_II.to_dict(),
            "metrics": reference.metrics(),
            "gear_inertia": gear_inertia(TABLE_II, density),
        },
        "problem": problem.to_dict(),
        "settings": settings or {},
        "versions": versions(),
        **(extra or {}),
    }
    document["files"] = sorted(str(p.relative_to(folder)) for p in paths) + ["results.json"]
    paths.append(write_json_atomic(folder / "results.json", json_ready(document)))
    return paths


def write_scan_outputs(folder, entries, selection) -> list[Path]:
    """scan_table.md/.csv and the heatmap figure of a finished scan."""
    folder = Path(folder)
    rows = scan_table_rows(entries, selection)
    paths = [
        write_text_atomic(folder / "scan_table.md", _scan_markdown(rows)),
        write_text_atomic(folder / "scan_table.csv", _scan_csv(rows)),
    ]
    if len({r["w_I"] for r in rows}) > 1 and len({r["w_M"] for r in rows}) > 1:
        paths += heatmap_figure(folder / "heatmap", rows)
    return paths


def check_folder_kind(folder, kind: str) -> None:
    """Refuse to write a ``kind`` (``single`` or ``scan``) results folder over one of the other kind.

    Raises:
        ConfigError: ``folder`` holds a scan (its ``scan/scan.json`` or a scan results.json) and ``kind`` is
            ``single``, or a single run's results.json and ``kind`` is ``scan``.
    """
    from ..errors import ConfigError
    from ..optim.scan import SCAN_FOLDER

    folder = Path(folder)
    existing = None
    if (folder / "results.json").is_file():
        existing = read_json(folder / "results.json", expect=dict, what="results file").get("kind")
    if kind == "single" and (existing == "scan" or (folder / SCAN_FOLDER / "scan.json").is_file()):
        other = "a weight scan"
    elif kind == "scan" and existing == "single":
        other = "a single run"
    else:
        return
    raise ConfigError(
        f"{folder} holds the results of {other}; a {'single run' if kind == 'single' else 'scan'} would overwrite "
        f"them: choose another --out",
        key="--out",
        value=str(folder),
    )


def design_rescue(design: Design) -> str:
    """The design as one line of JSON, said when its results cannot be written (so a long run is not lost)."""
    import json

    return f"the design (mm, rad, N/mm) is {json.dumps(design.to_dict())}"
