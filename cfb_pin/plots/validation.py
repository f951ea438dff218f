"""Figures of the multibody validation: joint-angle responses (MODEL.md s. 10), diagnostics and the torque sweep."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from .common import new_figure

__all__ = ["CONDITION_TITLES", "plot_responses", "plot_diagnostics", "plot_sweep"]

#: Panel titles of the paper's figure, by condition name.
CONDITION_TITLES = {"single": "Single-input", "opposite": "Opposite-input", "same": "Same-input"}


def _title(index: int, name: str) -> str:
    return f"({chr(ord('a') + index)}) {CONDITION_TITLES.get(name, name)}"


def plot_responses(reports: Sequence, second_engine: Mapping[str, tuple] | None = None, second_label: str = "MuJoCo"):
    """Reference vs multibody output angle, one panel per condition, with the error on a right axis.

    Args:
        reports: :class:`cfb_pin.validation.checks.ConditionReport` objects (one panel each).
        second_engine: Optional ``{condition name: (time s, q rad)}`` of another engine, drawn dotted.
        second_label: Legend label of the second engine.

    Returns:
        The matplotlib figure.
    """
    figure, axes = new_figure(1, len(reports), figsize=(3.3 * len(reports), 2.9), squeeze=False)
    for index, (ax, report) in enumerate(zip(axes[0], reports)):
        ax.plot(report.time, report.q_reference, "k--", label="Reference (analytic)")
        ax.plot(report.time, report.q, color="tab:blue", label="Pinocchio")
        if second_engine and report.name in second_engine:
            time, q = second_engine[report.name]
            ax.plot(time, q, ":", color="tab:orange", label=second_label)
        ax.set_title(_title(index, report.name))
        ax.set_xlabel("time (s)")
        if index == 0:
            ax.set_ylabel("joint angle q (rad)")
        error_ax = ax.twinx()
        error_ax.plot(report.time, report.error, color="tab:red", lw=0.8, alpha=0.7)
        error_ax.tick_params(axis="y", colors="tab:red", labelsize=7)
        error_ax.grid(False)
        error_ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 2))
        if index == len(reports) - 1:
            error_ax.set_ylabel("q - reference (rad)", color="tab:red")
        ax.text(
            0.03,
            0.97,
            f"RMSE {report.rmse:.3g} rad\nmax {report.max_error:.3g} rad",
            transform=ax.transAxes,
            va="top",
            fontsize=7,
            bbox={"facecolor": "white", "alpha": 0.8, "lw": 0},
        )
    axes[0][0].legend(loc="lower right", fontsize=7)
    figure.tight_layout()
    return figure


def plot_diagnostics(reports: Sequence):
    """Per condition: branch deflections, output torque and loop gap over time (one column each)."""
    figure, axes = new_figure(3, len(reports), figsize=(3.3 * len(reports), 6.4), squeeze=False, sharex="col")
    for column, report in enumerate(reports):
        top, middle, bottom = axes[:, column]
        top.plot(report.time, report.d1, label="d1 = u1 - q")
        top.plot(report.time, report.d2, "--", label="d2 = q - u2")
        top.set_title(_title(column, report.name))
        middle.plot(report.time, report.output_torque, label="multibody (Oldham welds)")
        middle.plot(report.time, report.spring_torque, "--", label="tau_B(d1) - tau_B(d2)")
        bottom.semilogy(report.time, np.maximum(report.loop_gap, 1e-18), color="tab:gray")
        bottom.set_xlabel("time (s)")
        if column == 0:
            top.set_ylabel("branch deflection (rad)")
            middle.set_ylabel("output torque (N mm)")
            bottom.set_ylabel("largest loop gap (m)")
            top.legend(fontsize=7)
            middle.legend(fontsize=7)
    figure.tight_layout()
    return figure


def plot_sweep(sweep):
    """Target, analytic and multibody ("post-processed") branch torque over the flexion, with their difference."""
    figure, (ax, diff_ax) = new_figure(2, 1, figsize=(4.2, 4.4), sharex=True, height_ratios=(3, 1))
    ax.plot(sweep.flexion, sweep.target_torque, "k--", label="target")
    ax.plot(sweep.flexion, sweep.analytic_torque, color="tab:blue", label="analytic tau_B")
    ax.plot(
        sweep.flexion[::8],
        sweep.torque[::8],
        "o",
        ms=3,
        mfc="none",
        color="tab:orange",
        label=f"multibody statics (RMSE {sweep.rmse_to_target:.3g} N mm)",
    )
    ax.set_ylabel("branch torque (N mm)")
    ax.legend(fontsize=7)
    diff_ax.plot(sweep.flexion, sweep.torque - sweep.analytic_torque, color="tab:red")
    diff_ax.set_ylabel("difference (N mm)")
    diff_ax.set_xlabel("relative flexion angle (rad)")
    diff_ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 2))
    figure.tight_layout()
    return figure
