"""Torque fidelity and structural cost of the compromise design (paper Fig. inertia) and the torque fit."""

from __future__ import annotations

import numpy as np

from .common import new_figure

__all__ = ["STRUCTURAL_COSTS", "plot_torque_fit", "plot_torque_fidelity"]

#: (metric, label) of the structural-cost bars.
STRUCTURAL_COSTS = (("I_mean", "mean inertia"), ("M", "mass"), ("d_G", "COM offset"))


def plot_torque_fit(evaluation, others=None, title: str | None = None):
    """Branch torque against the target (top) and the error (bottom) over the workspace.

    Args:
        evaluation: Full evaluation of the design (:func:`cfb_pin.model.evaluator.evaluate`).
        others: Optional ``{label: Evaluation}`` of designs drawn for comparison (dashed).
        title: Optional title.
    """
    figure, (top, bottom) = new_figure(2, 1, figsize=(5.0, 5.0), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    flexion = evaluation.flexion
    top.plot(flexion, evaluation.target_torque, color="black", linestyle=":", label=r"target $\tau_{ref}$")
    top.plot(flexion, evaluation.torque, color="C0", label=f"optimized ($E_T$ = {evaluation.E_T:.3g} N mm)")
    bottom.plot(flexion, evaluation.torque - evaluation.target_torque, color="C0")
    for i, (label, other) in enumerate((others or {}).items()):
        colour = f"C{i + 1}"
        top.plot(
            other.flexion, other.torque, color=colour, linestyle="--", label=f"{label} ($E_T$ = {other.E_T:.3g} N mm)"
        )
        bottom.plot(other.flexion, other.torque - other.target_torque, color=colour, linestyle="--")
    top.set_ylabel(r"torque $\tau_B$ (N mm)")
    bottom.set_ylabel(r"$\tau_B - \tau_{ref}$ (N mm)")
    bottom.set_xlabel(r"relative flexion $\Delta\theta$ (rad)")
    top.legend(loc="best")
    if title:
        top.set_title(title)
    return figure


def plot_torque_fidelity(compromise, torque_only, sweep_flexion, sweep_torque, compromise_offsets, torque_only_offsets):
    """Three panels: (a) target, analytic and multibody torque of the compromise; (b) its structural cost
    relative to the torque-only design; (c) I_eq and COM offset over the flexion, both designs, each over
    the torque-only design's mean (I_mean, d_G).

    Args:
        compromise: Evaluation of the compromise design.
        torque_only: Evaluation of the independent torque-only design (same problem).
        sweep_flexion: Flexions of the multibody quasi-static sweep, rad.
        sweep_torque: Multibody holding torque at those flexions, N mm.
        compromise_offsets: |r_G(dtheta_j) - r_G(0)| of the compromise at its samples, mm.
        torque_only_offsets: The same for the torque-only design, mm.

    Returns:
        The matplotlib Figure.
    """
    figure, (a, b, c) = new_figure(1, 3, figsize=(10.0, 3.1))
    sweep_flexion, sweep_torque = np.asarray(sweep_flexion), np.asarray(sweep_torque)
    reference = np.interp(sweep_flexion, compromise.flexion, compromise.target_torque)
    multibody_rmse = float(np.sqrt(np.mean((sweep_torque - reference) ** 2)))
    a.plot(compromise.flexion, compromise.target_torque, "k:", label="target")
    a.plot(compromise.flexion, compromise.torque, color="C0", label=f"analytic (RMSE {compromise.E_T:.3g} N mm)")
    every = max(1, len(sweep_flexion) // 25)
    a.plot(
        sweep_flexion,
        sweep_torque,
        "o",
        ms=3,
        color="C1",
        mfc="none",
        markevery=every,
        label=f"multibody (RMSE {multibody_rmse:.3g} N mm)",
    )
    a.set_xlabel(r"relative flexion $\Delta\theta$ (rad)")
    a.set_ylabel("torque (N mm)")
    a.set_title("(a) torque fidelity")
    a.legend(loc="lower right")
    ratios = [getattr(compromise, key) / getattr(torque_only, key) for key, _ in STRUCTURAL_COSTS]
    bars = b.bar([label for _, label in STRUCTURAL_COSTS], ratios, color=["C0", "C2", "C3"])
    b.axhline(1.0, color="0.3", ls="--", lw=0.8)
    for bar, ratio in zip(bars, ratios):
        b.annotate(
            f"{ratio:.2f}", (bar.get_x() + bar.get_width() / 2, bar.get_height()), ha="center", va="bottom", fontsize=8
        )
    b.set_ylabel("compromise / torque-only")
    b.set_title("(b) structural cost")
    # Both designs' curves over the torque-only design's mean values: the compromise's cost along the flexion.
    inertia_scale = torque_only.I_mean
    offset_scale = max(torque_only.d_G, 1e-12)
    c.plot(
        compromise.flexion,
        compromise.samples["equivalent_inertia"] / inertia_scale,
        color="C0",
        label=r"$I_{eq}$ compromise",
    )
    c.plot(
        torque_only.flexion,
        torque_only.samples["equivalent_inertia"] / inertia_scale,
        color="C0",
        ls="--",
        label=r"$I_{eq}$ torque-only",
    )
    c.plot(compromise.flexion, np.asarray(compromise_offsets) / offset_scale, color="C3", label="COM offset compromise")
    c.plot(
        torque_only.flexion,
        np.asarray(torque_only_offsets) / offset_scale,
        color="C3",
        ls="--",
        label="COM offset torque-only",
    )
    c.set_xlabel(r"relative flexion $\Delta\theta$ (rad)")
    c.set_ylabel("over the torque-only mean")
    c.set_title("(c) inertia and COM offset")
    c.legend(loc="best", fontsize=6.5)
    figure.tight_layout()
    return figure
