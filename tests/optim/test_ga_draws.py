"""The GA kernel's own draws and survival against numpy: same numbers, generator states, children, survivors, runs."""

import numpy as np
import pytest

from cfb_pin.optim.ga import GASettings, kernel, run_ga
from cfb_pin.optim.ga.algorithm import ArrayGA
from cfb_pin.optim.ga.kernel import _CHECKED_BOUNDS, same_state
from cfb_pin.optim.ga.operators import first_occurrences, offspring
from cfb_pin.optim.ga.problem import total_violation

LOWER = np.array([20, 70, 60, 40, 0.1, 0.01, 5, 2, 3, 1.2, 0.3])
UPPER = np.array([60, 120, 110, 90, 3.0, 0.03, 5, 6, 8, 2.0, 0.7])  # b fixed (lower == upper)
try:  # numpy's power is SVML's on AVX-512 machines: the kernel's libm pow may then differ in the last bit
    SVML = bool(np._core._multiarray_umath.__cpu_features__.get("AVX512_SKX"))
except AttributeError:  # pragma: no cover - numpy layout
    SVML = True
BIT_GENERATORS = [np.random.PCG64, np.random.PCG64DXSM, np.random.MT19937, np.random.Philox, np.random.SFC64]


@pytest.fixture(scope="module")
def compiled():
    return kernel.load_kernel() or pytest.skip("no C compiler: the numpy operators run (test_ga_kernel)")


def pair(kind, seed):
    """Two generators of one class in the same state."""
    return np.random.Generator(kind(seed)), np.random.Generator(kind(seed))


@pytest.mark.parametrize("kind", BIT_GENERATORS)
def test_integers_and_doubles_drawn_in_c_are_numpys(compiled, kind):
    numpy_rng, c_rng = pair(kind, 7)
    address = compiled.bit_generator_address(c_rng.bit_generator)
    assert address is not None
    for n in (*_CHECKED_BOUNDS, 5, 261, 2**20 + 3, 3 * 2**30):
        for count in (1, 4, 37):  # odd counts leave PCG64's half word buffered for the next draw
            got = np.empty(count, dtype=np.int64)
            compiled._cfb_ga_integers(address, n, count, got.ctypes.data)
            np.testing.assert_array_equal(got, numpy_rng.integers(0, n, count))
            doubles = np.empty(count)
            compiled._cfb_ga_doubles(address, count, doubles.ctypes.data)
            np.testing.assert_array_equal(doubles, numpy_rng.random(count))
            # a draw by numpy in between: both sides keep one state
            assert numpy_rng.integers(0, 1000) == c_rng.integers(0, 1000)
            assert same_state(numpy_rng.bit_generator.state, c_rng.bit_generator.state)


def population(seed, n=260, converged=False):
    rng = np.random.default_rng(seed)
    X = LOWER + (UPPER - LOWER) * rng.random((n, LOWER.size))
    if converged:  # parents a hair apart: SBX's alpha is 2.0 exactly, computed without pow
        X = X[:1] + (UPPER - LOWER) * 10.0 ** rng.uniform(-9, -2, (n, 1)) * rng.standard_normal((n, LOWER.size))
        X = np.clip(X, LOWER, UPPER)
    X[rng.integers(0, n, n // 8)] = X[rng.integers(0, n, n // 8)]  # duplicate rows: identical parents
    X[:5, 0], X[5:10, 1] = LOWER[0], UPPER[1]  # rows on the bounds
    return X


def generation(compiled, seed, population_size):
    settings = (15.0, 0.9, 20.0, 1 / 10) if seed % 2 else (3.0, 0.6, 5.0, 0.5)
    names = ("crossover_eta", "crossover_probability", "mutation_eta", "mutation_probability")
    return compiled.generation(LOWER, UPPER, population=population_size, **dict(zip(names, settings))), settings


@pytest.mark.parametrize("seed", range(16))
def test_offspring_drawn_in_c_equal_numpy_draws_and_operators(compiled, seed):
    kind = BIT_GENERATORS[seed % len(BIT_GENERATORS)]
    population_size = (260, 261, 7, 1)[seed % 4]
    X = population(seed, converged=seed % 3 == 0)
    ours, settings = generation(compiled, seed, population_size)
    theirs, _ = generation(compiled, seed, population_size)
    rngs = pair(kind, seed) + pair(kind, seed)[:1]
    names = ("crossover_eta", "crossover_probability", "mutation_eta", "mutation_probability")
    for _ in range(3):  # the scratch arrays are reused between generations
        children = ours.offspring(X, rngs[0]).copy()
        np.testing.assert_array_equal(theirs.offspring_numpy_draws(X, rngs[1]), children)
        expected = offspring(X, LOWER, UPPER, rngs[2], population=population_size, **dict(zip(names, settings)))
        np.testing.assert_allclose(children, expected, rtol=1e-13 if SVML else 0, atol=0)  # bitwise: power is pow
        assert same_state(rngs[0].bit_generator.state, rngs[1].bit_generator.state)
        assert same_state(rngs[0].bit_generator.state, rngs[2].bit_generator.state)
        X = np.vstack([children, X])[: len(X)]


def test_alpha_is_two_without_pow_exactly_where_the_kernel_skips_pow():
    # the kernel takes alpha = 2 for beta >= 2^(54 / (eta + 1)): pow's alpha rounds to 2.0 there, for any eta
    for eta in np.concatenate([[1e-9, 0.5, 1.0, 15.0, 20.0, 999.0, 1000.0], np.geomspace(1e-3, 1000, 200)]):
        big = 2.0 ** (54.0 / (eta + 1.0))
        betas = np.concatenate([big * (1 + np.arange(6) * 1e-16), big * np.geomspace(1, 1e30, 50), [np.inf]])
        assert np.all(2.0 - np.power(betas[betas >= big], -(eta + 1.0)) == 2.0)


def test_a_bit_generator_the_kernel_cannot_draw_from_gets_numpy_draws(compiled, monkeypatch):
    class Unseeded(np.random.PCG64):
        def __init__(self):
            super().__init__(11)

    assert compiled.bit_generator_address(Unseeded()) is None  # cannot be built with a seed: not checked, not used
    monkeypatch.setattr(compiled, "_draws_match", {np.random.PCG64: False})
    ours, _ = generation(compiled, 1, 260)
    theirs, _ = generation(compiled, 1, 260)
    rngs = pair(np.random.PCG64, 3)
    X = population(1)
    np.testing.assert_array_equal(ours.offspring(X, rngs[0]), theirs.offspring_numpy_draws(X, rngs[1]))
    assert same_state(rngs[0].bit_generator.state, rngs[1].bit_generator.state)


@pytest.mark.parametrize("n_margins", [*range(0, 20), 127, 128, 129, 130, 255, 300])
def test_violations_equal_total_violation(compiled, n_margins):
    rng = np.random.default_rng(n_margins)
    G = rng.standard_normal((40, n_margins)) * 10.0 ** rng.integers(-12, 12, (40, n_margins))
    G.flat[rng.integers(0, G.size, G.size // 10 + 1) if G.size else []] = np.nan
    G[:3] = -0.0
    np.testing.assert_array_equal(compiled.violations(G), total_violation(G))


def reference_survivors(compiled, parents, X, F, G):
    """The survivors of the concatenation as ArrayGA ranked them before: kernel.survivors, then numpy's indexing."""
    X, F, G = (np.concatenate(pair) for pair in zip(parents[:3], (X, F, G)))
    order, CV = compiled.survivors(X, F, G, len(parents[0]))
    return X[order], F[order], G[order], CV[order]


def ranked(compiled, seed, n):
    rng = np.random.default_rng(seed)
    X, F, G = population(seed, n), np.round(rng.random(n), 2), rng.random((n, 10)) - 0.9
    F[3] = np.nan
    return compiled.survive(n, X, F, G, CV=total_violation(G))


@pytest.mark.parametrize("seed", range(12))
def test_survivors_of_parents_and_children_equal_the_concatenations(compiled, seed):
    rng = np.random.default_rng(seed)
    parents = ranked(compiled, seed, 260)
    X = np.vstack([population(seed + 50, 200), parents[0][:40], parents[0][:20]])  # children equal to parents
    X[0, 2], X[1] = -0.0, X[0]
    X[1, 2] = 0.0  # -0.0 and 0.0 are the same number to numpy.unique
    F, G = np.round(rng.random(len(X)), 2), rng.random((len(X), 10)) - 0.9
    G[: len(X) // 3], F[5] = -1.0, np.nan  # feasible rows tie on CV 0
    if seed % 2:  # parents out of order (a checkpoint of someone else's): ranked all the same
        parents = tuple(a[::-1].copy() for a in parents)
    expected = reference_survivors(compiled, parents, X, F, G)
    for actual in (compiled.survive(260, X, F, G, parents=parents), survive_generation(compiled, parents, X, F, G)):
        for a, b in zip(actual, expected):
            np.testing.assert_array_equal(a, b)
    assert (~first_occurrences(np.vstack([parents[0], X]))).sum() >= 60  # duplicates across the two blocks


def survive_generation(compiled, parents, X, F, G):
    """KernelGeneration.survive: the children are its own array."""
    step, _ = generation(compiled, 1, len(X))
    step.children[:] = X
    return step.survive(parents, np.stack([F, F], axis=1)[:, 0], np.asfortranarray(G))  # strided F, Fortran G


def test_initial_population_survival_uses_the_given_violations(compiled):
    rng = np.random.default_rng(0)
    X, F, G = population(0, 300), rng.random(300), rng.random((300, 10)) - 0.9
    order, CV = compiled.survivors(X, F, G, 260)
    actual = compiled.survive(260, X, F, G, CV=total_violation(G))
    for a, b in zip(actual, (X[order], F[order], G[order], CV[order])):
        np.testing.assert_array_equal(a, b)


def test_runs_with_the_kernels_draws_equal_runs_with_numpys(small_problem, small_evaluator, compiled, monkeypatch):
    settings = GASettings(population=60, generations=80, stall_generations=80)
    runs = [run_ga(small_problem, settings=settings, seed=9, evaluator=small_evaluator)]
    monkeypatch.setattr(kernel.GAKernel, "bit_generator_address", lambda self, bit_generator: None)
    runs.append(run_ga(small_problem, settings=settings, seed=9, evaluator=small_evaluator))
    np.testing.assert_array_equal(runs[0].population, runs[1].population)
    np.testing.assert_array_equal(runs[0].best_history, runs[1].best_history)
    assert runs[0].evaluations == runs[1].evaluations


def test_survivors_are_new_arrays_every_generation(small_problem, small_evaluator, compiled, monkeypatch):
    # an odd population (the last mating's second child dropped), the kernel's run against the numpy operators';
    # arrays kept from earlier generations are never written again
    kept, original = [], ArrayGA._post_advance

    def keep(algorithm):
        kept.append((algorithm.X, algorithm.X.copy(), algorithm.CV, algorithm.CV.copy()))
        original(algorithm)

    monkeypatch.setattr(ArrayGA, "_post_advance", keep)
    settings = GASettings(population=61, generations=30, stall_generations=30)
    runs = []
    for switch in ("on", "off"):
        monkeypatch.setenv("CFB_PIN_GA_KERNEL", switch)
        runs.append(run_ga(small_problem, settings=settings, seed=4, evaluator=small_evaluator))
    np.testing.assert_array_equal(runs[0].population, runs[1].population)
    np.testing.assert_array_equal(runs[0].best_history, runs[1].best_history)
    assert len(kept) == 60
    for X, X_then, CV, CV_then in kept:
        np.testing.assert_array_equal(X, X_then)
        np.testing.assert_array_equal(CV, CV_then)
