"""Linear propagation from the exact AD Jacobian against Monte-Carlo at 1/10 of the default spec."""

from __future__ import annotations

import numpy as np
import pytest

from cfb_pin import TABLE_II, BatchEvaluator
from cfb_pin.asbuilt.first_order import first_order
from cfb_pin.asbuilt.monte_carlo import MonteCarloSettings, run_monte_carlo
from cfb_pin.asbuilt.tolerances import DEFAULT_TOLERANCES, TOLERANCE_NAMES, ToleranceSpec

SMALL = DEFAULT_TOLERANCES.scaled(0.1)


@pytest.fixture(scope="module")
def off_optimum(small_problem):
    """A feasible design far from the E_T optimum (E_T of several N mm): there E_T is locally linear."""
    x = TABLE_II.replace(k=0.025, l2=TABLE_II.l2 + 3.0).to_array()
    with BatchEvaluator(small_problem, threads=1) as evaluator:
        result = evaluator.evaluate(x)
    assert bool(result["feasible"][0]) and result["E_T"][0] > 1.0
    return x


@pytest.mark.parametrize("distribution", ["normal", "uniform"])
def test_monte_carlo_sigmas_agree_with_the_linear_propagation(small_problem, off_optimum, distribution):
    spec = ToleranceSpec(SMALL.half_widths, distribution)
    mc = run_monte_carlo(off_optimum, spec, small_problem, MonteCarloSettings(samples=20000, chunk=5000))
    linear = first_order(off_optimum, spec, small_problem)
    assert mc.works.all()
    assert np.std(mc.E_T, ddof=1) == pytest.approx(linear.E_T_sigma, rel=0.05)
    np.testing.assert_allclose(np.std(mc.torque, axis=0, ddof=1)[1:], linear.torque_sigma[1:], rtol=0.05)
    assert np.std(mc.M, ddof=1) == pytest.approx(linear.mass_sigma, rel=0.05)
    np.testing.assert_allclose(linear.torque, mc.torque.mean(axis=0), atol=3 * linear.torque_sigma.max() / 100)


def test_at_the_optimum_the_torque_is_linear_but_e_t_is_not(small_problem):
    """Table II minimises E_T: its gradient nearly vanishes, so the gradient sigma understates the spread,
    while E_T of the linearised torque (same deviations) matches the Monte-Carlo."""
    mc = run_monte_carlo(TABLE_II, SMALL, small_problem, MonteCarloSettings(samples=20000, chunk=5000))
    linear = first_order(TABLE_II, SMALL, small_problem, unit=mc.unit)
    sigma = np.std(mc.E_T, ddof=1)
    assert linear.E_T_sigma < 0.6 * sigma
    assert linear.E_T_sigma_linear_torque == pytest.approx(sigma, rel=0.05)
    np.testing.assert_allclose(np.std(mc.torque, axis=0, ddof=1), linear.torque_sigma, rtol=0.05)


def test_jacobian_matches_finite_differences_of_the_monte_carlo_model(small_problem):
    from cfb_pin.asbuilt.monte_carlo import evaluate_scenarios

    linear = first_order(TABLE_II, DEFAULT_TOLERANCES, small_problem)
    spec = ToleranceSpec((0.5,) * len(TOLERANCE_NAMES))  # deviation = 0.5 unit (k relative)
    for name in ("l2", "theta0", "k", "free_length"):
        i = TOLERANCE_NAMES.index(name)
        h = 1e-6
        unit = np.zeros((2, len(TOLERANCE_NAMES)))
        unit[0, i], unit[1, i] = 2 * h, -2 * h
        batch = evaluate_scenarios(small_problem, TABLE_II.to_array(), spec, unit, curves=True)
        fd = (batch.torque[0] - batch.torque[1]) / (2 * h)
        np.testing.assert_allclose(linear.torque_jacobian[:, i], fd, rtol=1e-5, atol=1e-7)
        assert linear.E_T_gradient[i] == pytest.approx((batch.E_T[0] - batch.E_T[1]) / (2 * h), rel=1e-4, abs=1e-7)


def test_exact_spec_has_no_spread(small_problem):
    linear = first_order(TABLE_II, ToleranceSpec((0.0,) * len(TOLERANCE_NAMES)), small_problem)
    assert linear.E_T_sigma == 0.0 and linear.mass_sigma == 0.0 and np.all(linear.torque_sigma == 0.0)
    assert linear.E_T_sigma_linear_torque == pytest.approx(0.0, abs=1e-12)
