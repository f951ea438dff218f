"""Publication-quality figures of cfb_pin results (matplotlib, no display needed)."""

from .common import save_figure
from .fidelity import plot_torque_fidelity, plot_torque_fit
from .mechanism import animate_flexion, branch_points, draw_actuator, draw_branch
from .model import plot_torque_model
from .pareto import plot_front_parameters, plot_front_torques, plot_pareto_fronts
from .scan import plot_pareto, plot_weight_heatmaps, weight_grid_values
from .stiffness import plot_stiffness_map, stiffness_map
from .validation import plot_diagnostics, plot_responses, plot_sweep

__all__ = [
    "save_figure",
    "branch_points",
    "draw_branch",
    "draw_actuator",
    "animate_flexion",
    "plot_torque_model",
    "plot_torque_fit",
    "plot_torque_fidelity",
    "plot_weight_heatmaps",
    "plot_pareto",
    "plot_pareto_fronts",
    "plot_front_parameters",
    "plot_front_torques",
    "weight_grid_values",
    "plot_stiffness_map",
    "stiffness_map",
    "plot_responses",
    "plot_diagnostics",
    "plot_sweep",
]
