"""NSGA-II stage: pymoo's algorithm on the batch evaluator, seeded, resumable bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from cfb_pin.optim.nsga import NSGAResult, make_algorithm, run_nsga

OBJECTIVES = ("E_T", "I_mean", "M")


def _run(problem, evaluator, objectives=OBJECTIVES, **kwargs):
    return run_nsga(problem, objectives, population=24, generations=12, seed=5, evaluator=evaluator, **kwargs)


def test_seeded_runs_repeat_and_report_the_metrics(small_problem, small_evaluator):
    a, b = _run(small_problem, small_evaluator), _run(small_problem, small_evaluator)
    np.testing.assert_array_equal(a.X, b.X)
    assert a.algorithm == "NSGA2" and a.generations == 12 and a.evaluations >= 24 * 11
    result = small_evaluator.evaluate(a.X)
    np.testing.assert_array_equal(a.values[:, 2], result["M"])
    np.testing.assert_array_equal(a.feasible, result["feasible"])
    back = NSGAResult.from_dict(a.to_dict())
    for key in ("X", "values", "margins", "feasible"):
        np.testing.assert_array_equal(getattr(back, key), getattr(a, key))
    assert (back.objectives, back.generations, back.evaluations) == (a.objectives, a.generations, a.evaluations)


@pytest.mark.parametrize("objectives", [OBJECTIVES, OBJECTIVES + ("d_G",)], ids=["nsga2", "nsga3"])
def test_an_interrupted_run_resumes_to_the_same_population(small_problem, small_evaluator, tmp_path, objectives):
    reference = _run(small_problem, small_evaluator, objectives)
    checkpoint = tmp_path / "nsga.npz"
    calls, real = [0], small_evaluator.evaluate

    class Stop(Exception):
        pass

    def failing(*args, **kwargs):
        calls[0] += 1
        if calls[0] == 9:
            raise Stop
        return real(*args, **kwargs)

    small_evaluator.evaluate = failing
    try:
        with pytest.raises(Stop):
            _run(small_problem, small_evaluator, objectives, checkpoint=checkpoint, checkpoint_every=3, fingerprint="f")
    finally:
        small_evaluator.evaluate = real
    assert checkpoint.exists()
    resumed = _run(
        small_problem, small_evaluator, objectives, checkpoint=checkpoint, checkpoint_every=3, fingerprint="f"
    )
    np.testing.assert_array_equal(resumed.X, reference.X)
    assert resumed.evaluations == reference.evaluations and not checkpoint.exists()
    assert resumed.algorithm == ("NSGA3" if len(objectives) == 4 else "NSGA2")


def test_a_checkpoint_of_another_run_is_ignored(small_problem, small_evaluator, tmp_path):
    checkpoint = tmp_path / "nsga.npz"
    checkpoint.write_bytes(b"not an npz file")
    run = _run(small_problem, small_evaluator, checkpoint=checkpoint, fingerprint="g")
    np.testing.assert_array_equal(run.X, _run(small_problem, small_evaluator).X)


def test_nsga3_gets_at_most_population_directions():
    algorithm = make_algorithm(100, 4)
    assert type(algorithm).__name__ == "NSGA3" and len(algorithm.ref_dirs) <= 100
