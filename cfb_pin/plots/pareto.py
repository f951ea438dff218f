"""Figures of the Pareto front: the E_T-M and E_T-I_mean fronts, the parameters along the front, torque curves."""

from __future__ import annotations

import numpy as np

from ..optim.front import nondominated
from .common import new_figure

__all__ = ["plot_pareto_fronts", "plot_front_parameters", "plot_front_torques"]

_STAGES = {  # stage: (label, marker, colour, size)
    "nsga": ("NSGA-II", "o", "0.6", 10),
    "anchor": ("anchor (IPOPT)", "D", "tab:green", 30),
    "epsilon": (r"$\varepsilon$-constraint (IPOPT)", "o", "tab:blue", 16),
    "weighted": ("J(0.9, 0, 0.1) optimum", "P", "tab:red", 60),
}
_LABELS = {"M": "total mass M (g)", "I_mean": r"mean inertia $\bar I_{eq}$ (g mm$^2$)", "d_G": r"COM offset $d_G$ (mm)"}
_NAMES = ("l1", "l2", "l3", "l4", "theta0", "k", "b", "t", "t_g", "alpha_o", "rho_h")


def _value(record, name):
    return record["metrics"][name]


def _draw_front(ax, points, metric) -> None:
    """The front points by stage and the nondominated line in (E_T, metric)."""
    for stage, (label, marker, colour, size) in _STAGES.items():
        chosen = [p for p in points if p["stage"] == stage]
        if chosen:
            ax.scatter(
                [_value(p, "E_T") for p in chosen],
                [_value(p, metric) for p in chosen],
                s=size,
                marker=marker,
                color=colour,
                label=label,
                zorder=3,
                edgecolors="none",
            )
    pairs = np.array([[_value(p, "E_T"), _value(p, metric)] for p in points]).reshape(-1, 2)
    line = pairs[nondominated(pairs)] if len(pairs) else pairs
    line = line[np.argsort(line[:, 0])]
    ax.plot(line[:, 0], line[:, 1], color="tab:blue", lw=0.8, zorder=2, label=f"front in E_T-{metric}")


def _draw_scan_and_references(ax, metric, scan, references) -> None:
    """The weight scan's feasible designs (crosses) and the named reference designs (black markers)."""
    if scan:
        feasible = [r for r in scan if r["metrics"]["feasible"]]
        ax.scatter(
            [_value(r, "E_T") for r in feasible],
            [_value(r, metric) for r in feasible],
            marker="x",
            color="tab:orange",
            s=28,
            label="weight scan",
            zorder=4,
        )
    for record, (marker, size) in zip(references or (), [("*", 120), ("D", 40), ("^", 50), ("v", 50)] * 4):
        ax.scatter(
            _value(record, "E_T"), _value(record, metric), marker=marker, s=size, color="k", zorder=5,
            label=record["name"],
        )  # fmt: skip


def _draw_marked(ax, points, metric, knees, selected) -> None:
    """The knee of the panel's front (ringed) and the selection rule's design (squared)."""
    marks = []
    if knees and metric in knees:
        marks.append((points[knees[metric]], {"s": 140, "edgecolors": "tab:purple", "linewidths": 1.4}, "knee"))
    if selected is not None:
        style = {"s": 110, "marker": "s", "edgecolors": "tab:red", "linewidths": 1.2}
        marks.append((points[selected], style, "selection rule"))
    for point, style, label in marks:
        ax.scatter(
            _value(point, "E_T"), _value(point, metric), facecolors="none", zorder=6, label=label, **style
        )  # fmt: skip


def plot_pareto_fronts(points, *, metrics=("M", "I_mean"), scan=None, references=None, knees=None, selected=None):
    """E_T (log) against each metric: front points by stage, the scan's designs and reference designs overlaid.

    Args:
        points: Front point records (``stage``, ``front``, ``metrics``), e.g. ``pareto.json["points"]``.
        metrics: The metric of each panel.
        scan: Records of the weight scan's designs (``metrics``), drawn as crosses.
        references: Records of named designs (e.g. Table II), drawn as stars with their name.
        knees: ``{metric: index into points}``: the knee of each panel's front, ringed.
        selected: Index of the design the paper's selection rule picks on the front, squared.

    Returns:
        The matplotlib Figure (one axis per metric).
    """
    figure, axes = new_figure(1, len(metrics), figsize=(4.4 * len(metrics), 3.6), squeeze=False)
    for ax, metric in zip(axes[0], metrics):
        _draw_front(ax, points, metric)
        _draw_scan_and_references(ax, metric, scan, references)
        _draw_marked(ax, points, metric, knees, selected)
        ax.set_xscale("log")
        ax.set_xlabel(r"torque RMSE $E_T$ (N mm)")
        ax.set_ylabel(_LABELS.get(metric, metric))
        if metric in ("I_mean",):
            ax.set_yscale("log")
    axes[0][0].legend(loc="best", fontsize=7)
    figure.tight_layout()
    return figure


def plot_front_parameters(points, bounds, *, metric="M"):
    """Each design parameter, as a fraction of its range, against E_T along the E_T-``metric`` front.

    Args:
        points: Front point records (``design``, ``metrics``, ``stage``, ``front``).
        bounds: ``{name: [lower, upper]}`` of the 11 parameters.
        metric: The lines join the points nondominated in (E_T, ``metric``); every point is dotted behind.

    Returns:
        The matplotlib Figure (small multiples, one per parameter).
    """
    figure, axes = new_figure(3, 4, figsize=(10.0, 6.4), sharex=True)
    pairs = np.array([[_value(p, "E_T"), _value(p, metric)] for p in points]).reshape(-1, 2)
    on_front = np.flatnonzero(nondominated(pairs)) if len(pairs) else []
    line = sorted((points[i] for i in on_front), key=lambda p: _value(p, "E_T"))
    for ax, name in zip(axes.ravel(), _NAMES):
        lower, upper = bounds[name]
        span = upper - lower if upper > lower else 1.0
        E = [_value(p, "E_T") for p in points]
        ax.scatter(E, [(p["design"][name] - lower) / span for p in points], s=5, color="0.7", zorder=2)
        if line:
            ax.plot(
                [_value(p, "E_T") for p in line],
                [(p["design"][name] - lower) / span for p in line],
                color="tab:blue",
                marker="o",
                ms=2.5,
                lw=1.0,
                zorder=3,
            )
        ax.set_xscale("log")
        ax.set_ylim(-0.05, 1.05)
        ax.set_title(f"{name}  [{lower:g}, {upper:g}]")
    axes.ravel()[-1].axis("off")
    for ax in axes[-1]:
        ax.set_xlabel(r"$E_T$ (N mm)")
    for ax in axes[:, 0]:
        ax.set_ylabel("fraction of range")
    figure.tight_layout()
    return figure


def plot_front_torques(curves, flexion, target):
    """Torque curves of a few front designs against the target.

    Args:
        curves: ``[(label, torque at the samples, N mm), ...]``.
        flexion: Workspace samples, rad.
        target: tau_ref at the samples, N mm.

    Returns:
        The matplotlib Figure (torque, and the error below).
    """
    figure, (top, bottom) = new_figure(2, 1, figsize=(5.2, 5.0), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    flexion, target = np.asarray(flexion), np.asarray(target)
    top.plot(flexion, target, color="k", lw=2.0, label=r"target $\tau_{ref}$")
    for label, torque in curves:
        top.plot(flexion, torque, lw=1.0, label=label)
        bottom.plot(flexion, np.asarray(torque) - target, lw=1.0)
    top.set_ylabel(r"branch torque $\tau_B$ (N mm)")
    bottom.set_ylabel(r"$\tau_B - \tau_{ref}$ (N mm)")
    bottom.set_xlabel(r"flexion $\Delta\theta$ (rad)")
    top.legend(loc="best", fontsize=7)
    figure.tight_layout()
    return figure
