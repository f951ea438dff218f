"""Figures of the analytic model: torque vs target, stiffness, moment arm and design sensitivities."""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..model.design import PARAMETER_NAMES, Design
from ..model.evaluator import Evaluation
from ..model.torque import torque_sensitivity
from .common import new_figure

__all__ = ["plot_torque_model", "torque_sensitivities"]


def torque_sensitivities(design: Design, flexions) -> np.ndarray:
    """Relative sensitivities (x_i / max|tau|) d tau_B / d x_i at ``flexions``, shape (N, 11)."""
    s, x = ca.SX.sym("s"), ca.SX.sym("x", 11)
    function = ca.Function("sensitivity", [s, x], [torque_sensitivity(s, x)])
    values = np.array([np.asarray(function(f, design.to_array())).ravel() for f in flexions])
    return values * design.to_array()


def plot_torque_model(evaluation: Evaluation):
    """Four panels: tau_B vs tau_ref, K_B vs K_ref, spring length, scaled design sensitivities.

    Returns:
        The matplotlib Figure.
    """
    e = evaluation
    figure, axes = new_figure(2, 2, figsize=(7.0, 5.0))
    (a, b), (c, d) = axes
    a.plot(e.flexion, e.target_torque, "k--", label="target τ_ref")
    a.plot(e.flexion, e.torque, color="tab:blue", label=f"analytic τ_B (RMSE {e.E_T:.3f} N mm)")
    a.set_xlabel("flexion dθ [rad]")
    a.set_ylabel("torque [N mm]")
    a.legend()
    slope = np.gradient(e.target_torque, e.flexion)
    b.plot(e.flexion, slope, "k--", label="K_ref")
    b.plot(e.flexion, e.samples["stiffness"], color="tab:orange", label="K_B (AD)")
    b.set_xlabel("flexion dθ [rad]")
    b.set_ylabel("stiffness [N mm/rad]")
    b.legend()
    c.plot(e.flexion, e.samples["spring_length"], color="tab:red")
    c.axhline(e.l0, color="0.5", lw=0.8, ls=":")
    c.set_xlabel("flexion dθ [rad]")
    c.set_ylabel("spring length l_s [mm]")
    sensitivities = torque_sensitivities(e.design, e.flexion[::10])
    for i in range(6):
        d.plot(e.flexion[::10], sensitivities[:, i], label=PARAMETER_NAMES[i])
    d.set_xlabel("flexion dθ [rad]")
    d.set_ylabel("x_i ∂τ_B/∂x_i [N mm]")
    d.legend(ncol=2)
    figure.tight_layout()
    return figure
