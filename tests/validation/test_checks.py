"""The actuator and branch of a design through the multibody validation runs, against the closed-form torque model
(the reference), symmetry and step halving."""

import numpy as np
import pinocchio as pin
import pytest

from cfb_pin.model.antagonistic import branch_curve, output_torque
from cfb_pin.model.conditions import Condition, Constant, default_conditions
from cfb_pin.model.design import TABLE_II, Design
from cfb_pin.multibody.integrate import SimulationSettings
from cfb_pin.units import nm_to_nmm
from cfb_pin.validation.checks import energy_check, quasi_static_sweep, simulate_condition, step_halving
from cfb_pin.validation.models import CARRIER_JOINTS, OUTPUT_JOINT, actuator_model, branch_model, output_dynamics


@pytest.fixture(scope="module")
def actuator():
    return actuator_model(TABLE_II)


def test_quasi_static_sweep_equals_the_analytic_branch_torque():
    report = quasi_static_sweep(TABLE_II)
    assert report.max_difference < 1e-6  # N mm, over the whole workspace
    assert np.allclose(report.null_space_torque, report.torque, atol=1e-9)
    assert report.loop_gap.max() < 1e-12
    assert report.rmse_to_target == pytest.approx(report.analytic_rmse_to_target, abs=1e-6)


def test_quasi_static_sweep_of_other_designs(feasible_designs):
    for x in feasible_designs[:3]:
        assert quasi_static_sweep(Design.from_array(x)).max_difference < 1e-6


def test_spring_rest_lengths_are_the_installed_distances(actuator):
    branch = branch_model(TABLE_II)
    for system in (branch.system, actuator.system):
        lengths = system.spring_lengths(pin.neutral(system.model))
        assert np.allclose(lengths, [s.rest_length for s in system.springs], atol=1e-15)
        assert system.spring_energy(pin.neutral(system.model)) < 1e-25


def test_holding_the_actuator_balances_the_analytic_branch_torques(actuator):
    system = actuator.system
    curve = branch_curve(TABLE_II)
    joints = CARRIER_JOINTS + (OUTPUT_JOINT,)
    for u1, u2, q_out in ((0.5, -0.5, 0.0), (0.697, 0.0, 0.2), (1.0, 0.6, 0.9)):
        q = actuator.closed_configuration(u1, u2, q_out)
        result = system.accelerations(q, np.zeros(system.model.nv), [0.0, 0.0, 0.0], joints)
        assert np.abs(result.a).max() < 1e-9
        d1, d2 = actuator.flexions(q)
        assert (d1, d2) == pytest.approx((u1 - q_out, q_out - u2), abs=1e-13)
        drive = nm_to_nmm(result.prescribed_force)
        t1, t2 = curve.torque(np.array([d1, d2]))
        # Carrier 1 holds +tau_B(d1), carrier 2 holds -tau_B(d2), the output holds -tau_q.
        assert drive == pytest.approx([t1, -t2, -float(output_torque(TABLE_II, u1, u2, q_out))], abs=1e-8)


def test_multibody_output_stiffness_equals_the_analytic_k_q(actuator):
    for u1, u2 in ((0.0, 0.0), (0.697, 0.0), (0.5, -0.5), (1.2, 0.3)):
        dynamics = output_dynamics(actuator, u1, u2)
        assert dynamics.stiffness == pytest.approx(dynamics.analytic_stiffness, rel=1e-7)
        assert (
            dynamics.inertia > actuator.system.model.inertias[actuator.system.model.getJointId("output")].inertia[2, 2]
        )
        assert 0 < dynamics.damping_ratio < 0.2  # light damping by default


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


def test_energy_check_short_run():
    report = energy_check(TABLE_II, duration=0.2, settings=SimulationSettings(time_step=5e-4, record_interval=5e-3))
    assert report.max_relative_drift < 1e-8
    assert report.max_loop_gap < 1e-9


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


@pytest.mark.slow
def test_energy_check_full_run():
    report = energy_check(TABLE_II)
    assert report.max_relative_drift < 1e-8
