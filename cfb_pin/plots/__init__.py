"""Publication-quality figures of cfb_pin results (matplotlib, no display needed)."""

from .common import save_figure
from .mechanism import animate_flexion, branch_points, draw_actuator, draw_branch
from .model import plot_torque_model

__all__ = [
    "save_figure",
    "branch_points",
    "draw_branch",
    "draw_actuator",
    "animate_flexion",
    "plot_torque_model",
]
