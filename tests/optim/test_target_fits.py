"""Optimising general targets: a cubic, a sampled curve, the minimax fit and a torque band (GA + IPOPT)."""

from __future__ import annotations

import numpy as np
import pytest

from cfb_pin.model.evaluator import BatchEvaluator, evaluate
from cfb_pin.model.problem import Fit, Problem, Weights
from cfb_pin.model.target import PolynomialTarget, SampledTarget, Workspace
from cfb_pin.optim.ga import GASettings
from cfb_pin.optim.protocol import run_protocol

SMALL_GA = GASettings(population=40, generations=80, stall_generations=80)
SMALL_WORKSPACE = Workspace(0.0, 1.0, 40)


def optimise(problem: Problem, seed: int = 3):
    with BatchEvaluator(problem, threads=1) as evaluator:
        return run_protocol(problem, ga_settings=SMALL_GA, seed=seed, evaluator=evaluator)


@pytest.fixture(scope="module")
def torque_only() -> Problem:
    return Problem(workspace=SMALL_WORKSPACE, weights=Weights(1.0, 0.0, 0.0))


@pytest.fixture(scope="module")
def rmse_fit(torque_only):
    return evaluate(optimise(torque_only).design, torque_only)


@pytest.mark.parametrize(
    "target",
    [
        PolynomialTarget((80.0, -60.0, 15.0)),  # a cubic
        SampledTarget(tuple(np.linspace(0, 1, 11)), tuple(40 * np.tanh(2 * np.linspace(0, 1, 11)))),  # not a polynomial
    ],
    ids=["cubic", "sampled tanh"],
)
def test_general_targets_are_optimised_to_feasible_designs(target):
    problem = Problem(target=target, workspace=SMALL_WORKSPACE)
    run = optimise(problem)
    assert run.feasible and run.polish.accepted
    e = evaluate(run.design, problem)
    assert e.J == pytest.approx(run.metrics["J"], rel=1e-9)
    assert e.E_T < 0.1 * np.max(np.abs(e.target_torque))  # the curve is actually followed
    assert e.max_torque_error >= e.E_T


def test_minimax_fit_trades_rmse_for_a_smaller_largest_error(torque_only, rmse_fit):
    minimax = torque_only.replace(fit=Fit(norm="minimax"))
    run = optimise(minimax)
    assert run.feasible and run.polish.accepted and run.polish.status == "Solve_Succeeded"
    chebyshev = evaluate(run.design, torque_only)
    assert chebyshev.max_torque_error < rmse_fit.max_torque_error
    assert chebyshev.E_T > rmse_fit.E_T
    # the GA's minimax J_T is e_max / max|tau_ref|, and IPOPT's epigraph variable lands on it
    e = evaluate(run.design, minimax)
    assert e.J_T == pytest.approx(e.max_torque_error / np.max(np.abs(e.target_torque)), rel=1e-12)


def test_torque_band_is_active_and_respected_at_the_optimum(torque_only, rmse_fit):
    band = 0.8 * rmse_fit.max_torque_error
    problem = torque_only.replace(fit=Fit(torque_band=band))
    run = optimise(problem)
    assert run.feasible and run.polish.accepted
    e = evaluate(run.design, problem)
    assert e.max_torque_error <= band  # respected
    assert e.max_torque_error == pytest.approx(band, rel=1e-6)  # active
    assert e.margins["torque_band"] == pytest.approx(e.max_torque_error - band, abs=1e-12)
    assert e.E_T > rmse_fit.E_T  # the band costs RMSE
    # the GA sees the band as a margin too: the unconstrained optimum violates it
    assert not evaluate(rmse_fit.design, problem).feasible
