"""The examples/ target problems load, keep their documented meaning and optimise to feasible designs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cfb_pin.model.evaluator import BatchEvaluator, evaluate
from cfb_pin.model.target import SampledTarget, StiffnessTarget, Workspace
from cfb_pin.optim.config import load_config
from cfb_pin.optim.ga import GASettings
from cfb_pin.optim.protocol import run_protocol

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.mark.parametrize("name, kind", [("sampled_target", SampledTarget), ("stiffness_profile", StiffnessTarget)])
def test_example_target_problems_run(name, kind):
    config = load_config(EXAMPLES / f"{name}.toml")
    problem = config.problem
    assert isinstance(problem.target, kind) and problem.workspace == Workspace(0.0, 1.0, 200)
    flexion, values = np.loadtxt(EXAMPLES / f"{name}.csv", delimiter=",", skiprows=1, unpack=True)
    curve = problem.target.torque if kind is SampledTarget else problem.target.stiffness
    np.testing.assert_allclose(curve(flexion), values, atol=1e-12)  # through the file's points
    small = problem.replace(workspace=Workspace(0.0, 1.0, 40))  # the optimisation itself on fewer samples
    with BatchEvaluator(small, threads=1) as evaluator:
        run = run_protocol(
            small,
            ga_settings=GASettings(population=40, generations=60, stall_generations=60),
            polish_settings=config.polish,
            seed=1,
            evaluator=evaluator,
        )
    assert run.feasible
    e = evaluate(run.design, problem)
    assert e.feasible and e.E_T < 0.05 * np.max(np.abs(e.target_torque))
