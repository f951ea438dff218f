"""The branch's quasi-static sweep through the multibody model against the closed-form torque, and the energy check."""

import numpy as np
import pytest

from cfb_pin.model.design import TABLE_II, Design
from cfb_pin.multibody.integrate import SimulationSettings
from cfb_pin.validation.checks import energy_check, quasi_static_sweep


def test_quasi_static_sweep_equals_the_analytic_branch_torque():
    report = quasi_static_sweep(TABLE_II)
    assert report.max_difference < 1e-6  # N mm, over the whole workspace
    assert np.allclose(report.null_space_torque, report.torque, atol=1e-9)
    assert report.loop_gap.max() < 1e-12
    assert report.rmse_to_target == pytest.approx(report.analytic_rmse_to_target, abs=1e-6)


def test_quasi_static_sweep_of_other_designs(feasible_designs):
    for x in feasible_designs[:3]:
        assert quasi_static_sweep(Design.from_array(x)).max_difference < 1e-6


def test_energy_check_short_run():
    report = energy_check(TABLE_II, duration=0.2, settings=SimulationSettings(time_step=5e-4, record_interval=5e-3))
    assert report.max_relative_drift < 1e-8
    assert report.max_loop_gap < 1e-9


@pytest.mark.slow
def test_energy_check_full_run():
    report = energy_check(TABLE_II)
    assert report.max_relative_drift < 1e-8
