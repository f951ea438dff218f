"""Figures of the weight scan: heatmaps over the (w_I, w_M) plane and a Pareto view of the candidates."""

from __future__ import annotations

import numpy as np

from .common import new_figure

__all__ = ["HEATMAP_PANELS", "weight_grid_values", "plot_weight_heatmaps", "plot_pareto"]

#: (metric key, panel title) of the four heatmaps (paper Fig. heatmap).
HEATMAP_PANELS = (
    ("E_T", "(a) torque RMSE (N mm)"),
    ("I_mean", r"(b) mean inertia (g mm$^2$)"),
    ("M", "(c) total mass (g)"),
    ("d_G", "(d) mean COM offset (mm)"),
)


def weight_grid_values(rows, key: str):
    """(w_I values, w_M values, grid[w_M, w_I] of ``key``) from scan rows (dicts with w_I, w_M, key)."""
    inertia = sorted({r["w_I"] for r in rows})
    mass = sorted({r["w_M"] for r in rows})
    grid = np.full((len(mass), len(inertia)), np.nan)
    for r in rows:
        grid[mass.index(r["w_M"]), inertia.index(r["w_I"])] = r[key]
    return np.array(inertia), np.array(mass), grid


def plot_weight_heatmaps(rows):
    """E_T, I_mean, M and d_G over the (w_I, w_M) grid; the selected combination is starred.

    Args:
        rows: One dict per combination with keys w_I, w_M, E_T, I_mean, M, d_G and selected (bool).

    Returns:
        The matplotlib Figure (its four images hold the grids of :func:`weight_grid_values`).
    """
    from matplotlib.colors import LogNorm

    figure, axes = new_figure(2, 2, figsize=(7.0, 6.0))
    for ax, (key, label) in zip(axes.ravel(), HEATMAP_PANELS):
        inertia, mass, grid = weight_grid_values(rows, key)
        half_i = (inertia[1] - inertia[0]) / 2 if len(inertia) > 1 else 0.05
        half_m = (mass[1] - mass[0]) / 2 if len(mass) > 1 else 0.05
        finite = grid[np.isfinite(grid)]
        # Log colours when the values span more than two decades (E_T and I_mean usually do).
        norm = (
            LogNorm(finite.min(), finite.max())
            if finite.size and finite.min() > 0 and finite.max() > 100 * finite.min()
            else None
        )
        image = ax.imshow(
            grid,
            origin="lower",
            aspect="auto",
            cmap="viridis",
            norm=norm,
            extent=(inertia[0] - half_i, inertia[-1] + half_i, mass[0] - half_m, mass[-1] + half_m),
        )
        figure.colorbar(image, ax=ax)
        for r in rows:
            if r.get("selected"):
                ax.plot(r["w_I"], r["w_M"], marker="*", color="red", markersize=12, markeredgecolor="white")
        ax.set_title(label)
        ax.set_xlabel(r"$w_I$")
        ax.set_ylabel(r"$w_M$")
        ax.grid(False)
    figure.tight_layout()
    return figure


def plot_pareto(rows, max_torque_rmse: float = 2.0):
    """Torque RMSE against mean inertia for every combination, coloured by mass; the selection rule's
    E_T threshold dashed and the selected design starred.

    Returns:
        The matplotlib Figure (its scatter offsets are (I_mean, E_T) of ``rows``).
    """
    figure, ax = new_figure(figsize=(4.6, 3.6))
    inertia = np.array([r["I_mean"] for r in rows])
    rmse = np.array([r["E_T"] for r in rows])
    mass = np.array([r["M"] for r in rows])
    points = ax.scatter(inertia, rmse, c=mass, cmap="viridis", s=28, edgecolors="k", linewidths=0.4)
    figure.colorbar(points, ax=ax, label="total mass M (g)")
    for r in rows:
        if r.get("selected"):
            ax.plot(
                r["I_mean"],
                r["E_T"],
                marker="*",
                color="red",
                markersize=14,
                markeredgecolor="white",
                linestyle="none",
                label=f"selected ({r['w_T']:.1f}, {r['w_I']:.1f}, {r['w_M']:.1f})",
            )
    ax.axhline(max_torque_rmse, color="0.3", ls="--", lw=0.8, label=f"E_T = {max_torque_rmse:g} N mm")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"mean equivalent inertia $\bar I_{eq}$ (g mm$^2$)")
    ax.set_ylabel(r"torque RMSE $E_T$ (N mm)")
    ax.set_title("36 weight combinations")
    ax.legend(loc="best")
    return figure
