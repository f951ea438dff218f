"""The Sobol' estimator against functions with known indices (Ishigami, a linear model) and against SALib."""

from __future__ import annotations

import numpy as np
import pytest

from cfb_pin.asbuilt.sobol import ISHIGAMI_INDICES, ishigami, pick_freeze_rows, sobol_indices


def _ishigami_sample(n, seed):
    rng = np.random.default_rng(seed)
    a, b = (rng.uniform(-np.pi, np.pi, (n, 3)) for _ in range(2))
    return a, b


def test_ishigami_indices_match_the_analytic_values():
    a, b = _ishigami_sample(2**15, seed=3)
    result = sobol_indices(ishigami(pick_freeze_rows(a, b)), ("x1", "x2", "x3"), bootstrap=100)
    for key, estimate, confidence in (
        ("first", result.first, result.first_confidence),
        ("total", result.total, result.total_confidence),
    ):
        exact = np.array(ISHIGAMI_INDICES[key])
        assert np.all(np.abs(estimate - exact) < np.maximum(2 * confidence, 0.01)), (key, estimate, exact)
        assert np.all(confidence < 0.05)
    assert ISHIGAMI_INDICES["first"] == pytest.approx((0.3139, 0.4424, 0.0), abs=1e-4)
    assert ISHIGAMI_INDICES["total"] == pytest.approx((0.5576, 0.4424, 0.2437), abs=1e-4)


def test_linear_model_indices_are_the_variance_shares():
    rng = np.random.default_rng(0)
    weights = np.array([3.0, 1.0, 0.0, 2.0])
    a, b = rng.standard_normal((2**14, 4)), rng.standard_normal((2**14, 4))
    result = sobol_indices(pick_freeze_rows(a, b) @ weights, "abcd", bootstrap=50)
    shares = weights**2 / np.sum(weights**2)
    assert np.all(np.abs(result.first - shares) <= np.maximum(3 * result.first_confidence, 1e-12))
    assert np.all(np.abs(result.total - shares) <= np.maximum(3 * result.total_confidence, 1e-12))
    assert result.total[2] == 0.0 and result.first[2] == 0.0  # an input that does nothing


def test_a_constant_output_has_zero_indices_and_bad_sizes_are_refused():
    a, b = _ishigami_sample(64, seed=0)
    result = sobol_indices(np.ones(64 * 5), ("x1", "x2", "x3"))
    assert np.all(result.first == 0) and np.all(result.total == 0) and result.variance == 0
    with pytest.raises(ValueError, match="N x 5"):
        sobol_indices(np.ones(7), ("x1", "x2", "x3"))


def test_the_estimators_agree_with_salib_on_the_same_sample():
    salib = pytest.importorskip("SALib.analyze.sobol")
    from SALib.sample import sobol as sampler

    problem = {"num_vars": 3, "names": ["x1", "x2", "x3"], "bounds": [[-np.pi, np.pi]] * 3}
    rows = sampler.sample(problem, 1024, calc_second_order=False, seed=1)
    y = ishigami(rows)
    reference = salib.analyze(problem, y, calc_second_order=False, seed=1)
    # SALib orders A, AB_1..AB_D, B per base row; ours is A, B, AB_1..AB_D.
    blocks = y.reshape(-1, 5)
    ours = sobol_indices(np.concatenate([blocks[:, 0], blocks[:, 4], blocks[:, 1:4].T.ravel()]), problem["names"])
    np.testing.assert_allclose(ours.total, reference["ST"], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(ours.first, reference["S1"], rtol=1e-6, atol=1e-9)
