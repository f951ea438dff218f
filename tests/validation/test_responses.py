"""The actuator's multibody responses to the input conditions, against the closed-form quasi-static reference,
symmetry, the paper's final angles and step halving."""

import numpy as np
import pytest

from cfb_pin.model.conditions import Condition, default_conditions
from cfb_pin.model.design import TABLE_II
from cfb_pin.model.histories import Constant
from cfb_pin.multibody.integrate import SimulationSettings
from cfb_pin.validation.models import actuator_model
from cfb_pin.validation.responses import simulate_condition, step_halving


@pytest.fixture(scope="module")
def actuator():
    return actuator_model(TABLE_II)


def short_conditions():
    return default_conditions(ramp_time=0.3, hold_time=0.05)


def test_short_conditions_keep_loops_closed_and_follow_the_carriers(actuator):
    settings = SimulationSettings(time_step=1e-3, record_interval=5e-3)
    for condition in short_conditions():
        report = simulate_condition(actuator, condition, settings)
        assert report.loop_gap.max() < 1e-9 and report.loop_angle_gap.max() < 1e-9
        assert np.allclose(report.u1, condition.u1(report.time), atol=1e-14)
        assert np.allclose(report.u2, condition.u2(report.time), atol=1e-14)
        assert np.allclose(report.d1, report.u1 - report.q, atol=1e-12)
        assert np.allclose(report.d2, report.q - report.u2, atol=1e-12)
        assert report.rmse <= report.max_error
        if condition.name == "opposite":
            assert np.abs(report.q).max() < 1e-12  # symmetry
            assert np.allclose(report.output_torque, 0.0, atol=1e-9)
        else:
            # A dynamic lag (large for such a fast ramp), not a different equilibrium.
            assert 0 < report.max_error < 0.2 * np.abs(report.q_reference).max()


def test_fast_ramp_lags_more_than_slow_ramp(actuator):
    settings = SimulationSettings(time_step=1e-3, record_interval=5e-3)
    errors = [
        simulate_condition(actuator, default_conditions(ramp_time=T, hold_time=0.0)[0], settings).max_error
        for T in (0.2, 0.4)
    ]
    # The lag is dynamic: for the damping-dominated lag it scales ~ 1/T (inertia adds ~ 1/T^2).
    assert errors[0] > 1.8 * errors[1]


def test_a_loaded_actuator_at_its_analytic_equilibrium_stays_there(actuator):
    # Started at the closed-form equilibrium of a constant load with the carriers held, the multibody
    # output must not move: the load sign and the statics of both models agree.
    condition = Condition("loaded", Constant(0.5), Constant(-0.5), 0.2, load=Constant(6.0))
    report = simulate_condition(actuator, condition, SimulationSettings(time_step=1e-3, record_interval=5e-3))
    assert report.q_reference[0] > 0.05
    assert np.abs(report.q - report.q_reference).max() < 1e-9
    # Quasi-statically the branches carry the load: output torque = -load.
    assert np.allclose(report.output_torque, -6.0, atol=1e-6)


def test_short_step_halving_converges(actuator):
    condition = short_conditions()[2]
    report = step_halving(actuator, condition, SimulationSettings(time_step=1e-3, record_interval=5e-3))
    assert report.max_difference < 1e-8


@pytest.fixture(scope="module")
def table2_reports(actuator):
    """The three default conditions (1 s ramps, 0.5 s hold) at the default step: ~6 s."""
    return {c.name: simulate_condition(actuator, c) for c in default_conditions()}


def test_table2_conditions_reach_the_paper_final_angles(table2_reports):
    for _name, report in table2_reports.items():
        assert report.loop_gap.max() < 1e-9 and report.loop_angle_gap.max() < 1e-9
        # The reference ends exactly at the paper's final q; the multibody output is still ringing slightly.
        assert report.q_reference[-1] == pytest.approx(report.paper["final_q"], abs=1e-12)
        assert report.final_q == pytest.approx(report.paper["final_q"], abs=1e-3)
    assert np.abs(table2_reports["opposite"].q).max() < 1e-12  # symmetry, to numerical precision


def test_table2_errors_are_dynamic_lag(table2_reports, actuator):
    # Behind the reference while the carriers accelerate forwards (u1 and the output move +).
    for name in ("single", "same"):
        report = table2_reports[name]
        early = (report.time > 0.05) & (report.time < 0.45)
        assert np.all(report.error[early] < 0)
        assert 0 < report.rmse < report.max_error < 0.05
    # Without output damping the lag is smaller (what remains is inertia).
    undamped = actuator_model(TABLE_II, damping=0.0)
    same = default_conditions()[2]
    assert simulate_condition(undamped, same).max_error < 0.8 * table2_reports["same"].max_error


@pytest.mark.slow
def test_table2_step_halving_full():
    actuator = actuator_model(TABLE_II)
    for condition in default_conditions():
        assert step_halving(actuator, condition).max_difference < 1e-8
