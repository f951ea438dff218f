"""pymoo's SBX crossover and polynomial mutation, and first-occurrence duplicate marking, without the overhead.

Each function draws the same random numbers in the same order and performs the same floating-point
operations as the pymoo function it replaces (``pymoo.operators.crossover.sbx.cross_sbx``,
``pymoo.operators.mutation.pm.mut_pm``; ``numpy.unique(X, axis=0, return_index=True)``), so a seed
gives the same search bit for bit (tests/optim/test_operators.py compares them), in a fraction of the
time: pymoo's versions spend most of theirs repeating bound arrays and indexing masks.
"""

from __future__ import annotations

import numpy as np

from .problem import total_violation

__all__ = ["sbx", "polynomial_mutation", "first_occurrences", "offspring", "survivors"]


def _betaq(beta, rand, eta):
    """pymoo's calc_betaq: the spread factor of SBX for the uniform numbers ``rand``."""
    alpha = 2.0 - np.power(beta, -(eta + 1.0))
    bound = 1.0 / alpha
    below, above = rand <= bound, rand > bound  # both False where alpha is NaN: betaq 0, as in pymoo
    betaq = np.zeros(rand.shape)
    betaq[below] = np.power(rand[below] * alpha[below], 1.0 / (eta + 1.0))
    betaq[above] = np.power(1.0 / (2.0 - rand[above] * alpha[above]), 1.0 / (eta + 1.0))
    return betaq


def _clip(X, xl, xu):
    """X clamped to [xl, xu] in place (pymoo's repair_clamp / set_to_bounds_if_outside)."""
    return np.minimum(np.maximum(X, xl, out=X), xu, out=X)


def sbx(X, xl, xu, eta: float, rng, prob_var: float = 0.5, prob_bin: float = 0.5, eps: float = 1.0e-14):
    """Simulated binary crossover of parent pairs ``X`` (2, matings, n_var) within [xl, xu].

    ``eta`` (distribution index), ``prob_var`` (per-variable crossover probability) and ``prob_bin``
    (probability of exchanging the two children's values) are scalars, as ArrayGA uses them.
    Returns the children (2, matings, n_var).
    """
    _, matings, n_var = X.shape
    cross = rng.random((matings, n_var)) < prob_var
    cross &= np.abs(X[0] - X[1]) > eps
    cross[:, xl == xu] = False
    flat = np.flatnonzero(cross)  # row-major, the order of pymoo's boolean indexing
    cols = flat % n_var
    p1, p2 = X[0].reshape(-1)[flat], X[1].reshape(-1)[flat]
    smaller = p1 < p2
    y1, y2 = np.where(smaller, p1, p2), np.where(smaller, p2, p1)
    rand = rng.random(flat.size)
    delta = y2 - y1
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        # The spread factors towards both bounds in one pass: [beta of c1, beta of c2].
        beta = 1.0 + np.concatenate([2.0 * (y1 - xl[cols]), 2.0 * (xu[cols] - y2)]) / np.concatenate([delta, delta])
        betaq = _betaq(beta, np.concatenate([rand, rand]), eta)
        c1 = 0.5 * ((y1 + y2) - betaq[: flat.size] * delta)
        c2 = 0.5 * ((y1 + y2) + betaq[flat.size :] * delta)
    # Child of parent 1 is c1 where parent 1 is the smaller value; exchanged with probability prob_bin.
    exchange = (rng.random(flat.size) < prob_bin) ^ (p1 > p2)
    first = smaller != exchange
    Q = X.copy()
    Q[0].reshape(-1)[flat] = np.where(first, c1, c2)
    Q[1].reshape(-1)[flat] = np.where(first, c2, c1)
    return _clip(Q, xl, xu)


def polynomial_mutation(X, xl, xu, eta: float, prob: float, rng):
    """Polynomial mutation of the rows of ``X`` (n, n_var) within [xl, xu], each variable with ``prob``.

    Variables with xl == xu are never mutated. Returns a new array.
    """
    mutate = rng.random(X.shape) < prob
    mutate[:, xl == xu] = False
    flat = np.flatnonzero(mutate)
    cols = flat % X.shape[1]
    x, lower, upper = X.reshape(-1)[flat], xl[cols], xu[cols]
    span = upper - lower
    power = 1.0 / (eta + 1.0)
    rand = rng.random(flat.size)
    low = rand <= 0.5
    high = ~low
    r, d1 = rand[low], (x[low] - lower[low]) / span[low]
    r2, d2 = rand[high], (upper[high] - x[high]) / span[high]
    deltaq = np.empty(flat.size)
    with np.errstate(invalid="ignore"):
        deltaq[low] = np.power(2.0 * r + (1.0 - 2.0 * r) * np.power(1.0 - d1, eta + 1.0), power) - 1.0
        deltaq[high] = 1.0 - np.power(2.0 * (1.0 - r2) + 2.0 * (r2 - 0.5) * np.power(1.0 - d2, eta + 1.0), power)
    out = X.copy()
    out.reshape(-1)[flat] = np.minimum(np.maximum(x + deltaq * span, lower), upper)
    return _clip(out, xl, xu)


def _row_keys(X: np.ndarray) -> np.ndarray:
    """A 64-bit hash of the bytes of each row (odd multipliers, wrapping arithmetic)."""
    multipliers = np.arange(1, 2 * X.shape[1], 2, dtype=np.uint64) * np.uint64(0x9E3779B97F4A7C15)
    return (X.view(np.uint64) * multipliers).sum(axis=1, dtype=np.uint64)


def first_occurrences(X) -> np.ndarray:
    """Boolean mask of the first occurrence of every distinct row of ``X`` (n, m), as numpy.unique marks them.

    Rows are grouped by a 64-bit hash of their bytes (with -0.0 read as 0.0, as numpy compares them);
    rows of one group are then compared in full, and a hash collision between different rows (never
    seen, but possible) falls back to numpy.unique.
    """
    X = np.ascontiguousarray(X + 0.0)
    n = X.shape[0]
    if n == 0:
        return np.zeros(0, dtype=bool)
    keys = _row_keys(X)
    order = np.argsort(keys, kind="stable")
    sorted_keys = keys[order]
    starts = np.ones(n, dtype=bool)
    starts[1:] = sorted_keys[1:] != sorted_keys[:-1]
    group_first = order[np.maximum.accumulate(np.where(starts, np.arange(n), 0))]
    repeated = ~starts  # rows whose key equals an earlier row's: they must equal that row
    if not np.array_equal(X[order[repeated]], X[group_first[repeated]]):
        _, first = np.unique(X, axis=0, return_index=True)
        unique = np.zeros(n, dtype=bool)
        unique[first] = True
        return unique
    unique = np.zeros(n, dtype=bool)
    unique[order[starts]] = True
    return unique


def offspring(X, lower, upper, rng, *, population, crossover_eta, crossover_probability, mutation_eta,
              mutation_probability, pymoo: bool = False) -> np.ndarray:  # fmt: skip
    """Children (population, n_var) of the ranked population ``X`` (n, n_var), best first, within [lower, upper].

    Binary tournaments (the smaller of two random ranks), SBX of each mating with ``crossover_probability``
    (else its children are its parents), polynomial mutation of each variable with ``mutation_probability``.
    With ``pymoo`` the crossover and mutation are pymoo's own ``cross_sbx``/``mut_pm`` (the reference the
    lean functions and the compiled kernel are tested against); otherwise :func:`sbx` and
    :func:`polynomial_mutation`, which draw the same numbers and give the same children.
    """
    n, n_var = X.shape
    matings = (population + 1) // 2
    parents = np.minimum(rng.integers(0, n, (2, matings)), rng.integers(0, n, (2, matings)))
    pairs = X[parents]  # (2, matings, n_var)
    if pymoo:
        from pymoo.operators.crossover.sbx import cross_sbx

        ones = np.ones((matings, 1))
        children = cross_sbx(pairs, lower, upper, crossover_eta * ones, 0.5 * ones, 0.5 * ones, random_state=rng)
    else:
        children = sbx(pairs, lower, upper, crossover_eta, rng)
    copied = rng.random(matings) >= crossover_probability
    children[:, copied] = pairs[:, copied]
    children = children.reshape(-1, n_var)[:population]
    if pymoo:
        from pymoo.operators.mutation.pm import mut_pm

        eta, prob = np.full(len(children), mutation_eta), np.full(len(children), mutation_probability)
        return mut_pm(children, lower, upper, eta, prob, False, random_state=rng)
    return polynomial_mutation(children, lower, upper, mutation_eta, mutation_probability, rng)


def survivors(X, F, G, keep: int, *, pymoo: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(order, CV): the first ``keep`` rows ranked unique first, then by violation CV, then by J (stable).

    With ``pymoo`` duplicates are found by ``numpy.unique`` (the reference), else by :func:`first_occurrences`.
    """
    if pymoo:
        _, first = np.unique(X, axis=0, return_index=True)
        unique = np.zeros(len(X), dtype=bool)
        unique[first] = True
    else:
        unique = first_occurrences(X)
    CV = total_violation(G)
    return np.lexsort((F, CV, ~unique))[:keep], CV
