"""Pareto figures draw the numbers they are given."""

from __future__ import annotations

import numpy as np

from cfb_pin.model.design import TABLE_II
from cfb_pin.plots import plot_front_parameters, plot_front_torques, plot_pareto_fronts


def _point(stage, e, m, i, front=None):
    return {
        "stage": stage,
        "front": front,
        "design": TABLE_II.to_dict(),
        "metrics": {"E_T": e, "M": m, "I_mean": i, "feasible": True},
    }


POINTS = [
    _point("epsilon", 0.1, 60.0, 1.2e5, "M"),
    _point("weighted", 0.25, 40.0, 4.9e4),
    _point("epsilon", 2.0, 39.0, 4.7e4, "M"),
    _point("nsga", 20.0, 26.0, 3.8e4),
]


def test_front_figure_has_a_log_E_T_axis_per_metric_and_the_front_line():
    scan = [{"name": "s", "metrics": {"E_T": 0.3, "M": 45.0, "I_mean": 6e4, "feasible": True}}]
    figure = plot_pareto_fronts(
        POINTS, scan=scan, references=[{"name": "Table II", "metrics": scan[0]["metrics"]}], knees={"M": 1}, selected=1
    )
    assert len(figure.axes) == 2 and all(ax.get_xscale() == "log" for ax in figure.axes)
    line = [l for l in figure.axes[0].get_lines() if l.get_label() == "front in E_T-M"][0]
    np.testing.assert_array_equal(line.get_xdata(), [0.1, 0.25, 2.0, 20.0])
    np.testing.assert_array_equal(line.get_ydata(), [60.0, 40.0, 39.0, 26.0])


def test_parameter_and_torque_figures():
    figure = plot_front_parameters(POINTS, {n: [v * 0.5, v * 1.5] for n, v in TABLE_II.to_dict().items()})
    assert sum(ax.axison for ax in figure.axes) == 11
    flexion = np.linspace(0, 1, 5)
    figure = plot_front_torques([("a", flexion * 30), ("b", flexion * 20)], flexion, flexion * 25)
    assert len(figure.axes[0].get_lines()) == 3 and len(figure.axes[1].get_lines()) == 2
