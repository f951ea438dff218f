"""The antagonistic stiffness map K_q over preload and output angle."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.antagonistic import output_stiffness
from ..model.design import Design
from ..model.target import PAPER_TARGET, PAPER_WORKSPACE, Target, Workspace
from .common import new_figure

__all__ = ["StiffnessMap", "stiffness_map", "plot_stiffness_map"]


@dataclass(frozen=True)
class StiffnessMap:
    """K_q on a grid of preloads e and output deflections q (carriers u1 = e, u2 = -e).

    Attributes:
        preload: Preloads e, rad (n_e,).
        output: Output angles q, rad (n_q,).
        stiffness: K_q = K_B(e - q) + K_B(q + e), N mm/rad, shape (n_q, n_e); NaN where a branch deflection
            leaves the workspace (not a failure: the map is only drawn where the branches were designed).
    """

    preload: np.ndarray
    output: np.ndarray
    stiffness: np.ndarray


def stiffness_map(design: Design, preloads=None, outputs=None, workspace: Workspace = PAPER_WORKSPACE) -> StiffnessMap:
    """K_q over preloads (default 0..0.5 rad) and output angles (default -0.5..0.5 rad)."""
    preloads = np.linspace(0.0, 0.5, 51) if preloads is None else np.asarray(preloads, dtype=float)
    outputs = np.linspace(-0.5, 0.5, 81) if outputs is None else np.asarray(outputs, dtype=float)
    e, q = np.meshgrid(preloads, outputs)
    d1, d2 = e - q, q + e
    inside = (np.minimum(d1, d2) >= workspace.start) & (np.maximum(d1, d2) <= workspace.stop)
    values = np.full(e.shape, np.nan)
    values[inside] = output_stiffness(design, e[inside], -e[inside], q[inside])
    return StiffnessMap(preloads, outputs, values)


def plot_stiffness_map(design: Design, target: Target = PAPER_TARGET, workspace: Workspace = PAPER_WORKSPACE):
    """Two panels: the K_q map, and K_q at the unloaded equilibrium vs preload beside the target 2 K_ref(e).

    Returns:
        (Figure, StiffnessMap) so callers can check the plotted values.
    """
    grid = stiffness_map(design, workspace=workspace)
    figure, (left, right) = new_figure(1, 2, figsize=(7.0, 3.0))
    mesh = left.pcolormesh(grid.preload, grid.output, grid.stiffness, shading="auto", cmap="viridis")
    figure.colorbar(mesh, ax=left, label="K_q [N mm/rad]")
    left.set_xlabel("preload e [rad]")
    left.set_ylabel("output angle q [rad]")
    left.set_title("antagonistic stiffness (u1 = e, u2 = -e)")
    zero = int(np.argmin(np.abs(grid.output)))
    right.plot(grid.preload, grid.stiffness[zero], color="tab:blue", label="K_q = 2 K_B(e) (design)")
    right.plot(grid.preload, 2 * target.stiffness(grid.preload), "k--", label="2 K_ref(e) (target)")
    right.set_xlabel("preload e [rad]")
    right.set_ylabel("K_q at q = 0 [N mm/rad]")
    right.legend()
    figure.tight_layout()
    return figure, grid
