"""ArrayGA's generation compiled: SBX, polynomial mutation and survival in C, the numpy operators' numbers.

The C code (``_kernel.c`` beside this module) does the floating-point operations of
:mod:`cfb_pin.optim.ga.operators` in the same order, and the random numbers are still drawn by the
run's numpy ``Generator`` in the same order and amounts, so a seed gives the same search as the numpy
operators (and as pymoo's ``cross_sbx``/``mut_pm``) wherever numpy's ``power`` is the C library's
``pow``: every machine without AVX-512, where numpy may use SVML instead (then the two paths can differ
in the last bit of a child, and each is still reproducible on its machine). It is compiled once into
the library cache of :mod:`cfb_pin.model._codegen`; without a C compiler, or with
``CFB_PIN_GA_KERNEL=off``, ArrayGA uses the numpy operators.
"""

from __future__ import annotations

import ctypes
import functools
import os
from importlib import resources
from pathlib import Path

import numpy as np

from ...model._codegen import compile_source
from .problem import total_violation

__all__ = ["GAKernel", "KERNEL_FLAGS", "KernelGeneration", "load_kernel"]

#: Compiler flags: no fused multiply-adds (-ffp-contract=off), so every operation rounds as numpy's does.
KERNEL_FLAGS = ("-O2", "-fno-math-errno", "-ffp-contract=off", "-fPIC", "-shared")

#: SBX constants ArrayGA uses (pymoo's defaults): per-variable crossover and exchange probabilities, eps.
_PROB_VAR, _PROB_BIN, _EPS = 0.5, 0.5, 1.0e-14

_P, _I, _D = ctypes.c_void_p, ctypes.c_longlong, ctypes.c_double
_SIGNATURES = {
    "cfb_ga_sbx_mask": (_I, [_I, _I, _P, _P, _P, _P, _D, _D, _P]),
    "cfb_ga_sbx": (None, [_I, _I, _I, _P, _P, _P, _P, _P, _D, _D, _D, _P, _I, _P]),
    "cfb_ga_pm_mask": (_I, [_I, _I, _P, _P, _D, _P]),
    "cfb_ga_pm": (None, [_I, _I, _P, _P, _P, _P, _D, _P]),
    "cfb_ga_duplicates": (ctypes.c_int, [_I, _I, _P, _P]),
    "cfb_ga_survivors": (ctypes.c_int, [_I, _I, _P, _P, _P, _I, _P]),
}


def _address(array: np.ndarray) -> int:
    return array.__array_interface__["data"][0]


class GAKernel:
    """The compiled generation of one shared library.

    Args:
        library: Path of the compiled ``_kernel.c``.
    """

    def __init__(self, library: Path):
        handle = ctypes.CDLL(str(library))
        self.library = Path(library)
        for name, (restype, argtypes) in _SIGNATURES.items():
            function = getattr(handle, name)
            function.restype, function.argtypes = restype, argtypes
            setattr(self, f"_{name}", function)

    def generation(self, lower, upper, *, population: int, crossover_eta: float, crossover_probability: float,
                   mutation_eta: float, mutation_probability: float) -> KernelGeneration:  # fmt: skip
        """The offspring step of one run: bounds, settings and scratch arrays kept between generations."""
        return KernelGeneration(
            self, lower, upper, population, crossover_eta, crossover_probability, mutation_eta, mutation_probability
        )

    def duplicates(self, X) -> np.ndarray:
        """Boolean mask (n,): True where a row of ``X`` equals an earlier row (numpy.unique's non-first rows)."""
        X = np.ascontiguousarray(X, dtype=np.float64)
        duplicate = np.empty(len(X), dtype=np.uint8)
        if self._cfb_ga_duplicates(X.shape[0], X.shape[1], _address(X), _address(duplicate)) != 0:
            raise MemoryError("the GA kernel could not allocate its table of rows")
        return duplicate.astype(bool)

    def survivors(self, X, F, G, keep: int) -> tuple[np.ndarray, np.ndarray]:
        """(order, CV): the first ``keep`` rows ranked unique first, then by violation CV, then by J (stable).

        The order equals ``np.lexsort((F, CV, ~unique))[:keep]`` with ``unique`` numpy.unique's first occurrences.
        """
        X = np.ascontiguousarray(X, dtype=np.float64)
        F = np.ascontiguousarray(F, dtype=np.float64)
        CV = np.ascontiguousarray(total_violation(G), dtype=np.float64)
        order = np.empty(min(keep, len(X)), dtype=np.int64)
        status = self._cfb_ga_survivors(
            X.shape[0], X.shape[1], _address(X), _address(F), _address(CV), order.size, _address(order)
        )
        if status != 0:
            raise MemoryError("the GA kernel could not allocate its ranking")
        return order, CV


class KernelGeneration:
    """Tournaments, SBX and polynomial mutation of one run through the kernel, with preallocated scratch arrays.

    :meth:`offspring` draws from the run's generator exactly what ArrayGA draws with the numpy operators,
    in the same order. The children array it returns is reused by the next call.

    Args:
        kernel: The compiled kernel.
        lower: Lower bounds (n_var,), design units.
        upper: Upper bounds (n_var,); variables with lower == upper never change.
        population: Children per generation.
        crossover_eta: SBX distribution index.
        crossover_probability: Probability that a mating crosses (else its children are its parents).
        mutation_eta: Polynomial mutation distribution index.
        mutation_probability: Probability that a variable mutates.
    """

    def __init__(self, kernel, lower, upper, population, crossover_eta, crossover_probability, mutation_eta,
                 mutation_probability):  # fmt: skip
        self.kernel = kernel
        self.lower = np.array(lower, dtype=np.float64)
        self.upper = np.array(upper, dtype=np.float64)
        self.fixed = (self.lower == self.upper).astype(np.uint8)
        n_var = self.lower.size
        self.population, self.n_var, self.matings = int(population), n_var, (int(population) + 1) // 2
        self.settings = (float(crossover_eta), float(crossover_probability), float(mutation_eta))
        self.mutation_probability = float(mutation_probability)
        m = self.matings
        self.parents = np.empty((2, m), dtype=np.int64)
        self.cross = np.empty((m, n_var), dtype=np.uint8)
        self.mutate = np.empty((self.population, n_var), dtype=np.uint8)
        self.children = np.empty((self.population, n_var))
        # one stream of doubles: the crossover mask, SBX's spread and exchange numbers, the copied matings, the
        # mutation mask; then the mutation numbers
        self.draws = np.empty(m * n_var + 2 * m * n_var + m + self.population * n_var)
        self.mutation_draws = np.empty(self.population * n_var)
        self._addresses = {
            name: _address(getattr(self, name))
            for name in ("lower", "upper", "fixed", "parents", "cross", "mutate", "children", "draws", "mutation_draws")
        }

    def offspring(self, X: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Children (population, n_var) of the ranked population ``X`` (n, n_var), best first."""
        k, a = self.kernel, self._addresses
        n, n_var, m, population = X.shape[0], self.n_var, self.matings, self.population
        crossover_eta, crossover_probability, mutation_eta = self.settings
        X = np.ascontiguousarray(X, dtype=np.float64)
        np.minimum(rng.integers(0, n, (2, m)), rng.integers(0, n, (2, m)), out=self.parents)
        rng.random(out=self.draws[: m * n_var])
        crossed = k._cfb_ga_sbx_mask(
            m, n_var, _address(X), a["parents"], a["draws"], a["fixed"], _PROB_VAR, _EPS, a["cross"]
        )
        tail = self.draws[m * n_var : m * n_var + 2 * crossed + m + population * n_var]
        rng.random(out=tail)
        tail_address = a["draws"] + 8 * m * n_var
        k._cfb_ga_sbx(
            m, n_var, population, _address(X), a["parents"], a["cross"], a["lower"], a["upper"], crossover_eta,
            _PROB_BIN, crossover_probability, tail_address, crossed, a["children"],
        )  # fmt: skip
        mutated = k._cfb_ga_pm_mask(
            population, n_var, tail_address + 8 * (2 * crossed + m), a["fixed"], self.mutation_probability, a["mutate"]
        )
        rng.random(out=self.mutation_draws[:mutated])
        k._cfb_ga_pm(
            population, n_var, a["children"], a["mutate"], a["lower"], a["upper"], mutation_eta, a["mutation_draws"]
        )
        return self.children


@functools.cache
def _load(enabled: bool) -> GAKernel | None:
    if not enabled:
        return None
    source = resources.files(__package__).joinpath("_kernel.c").read_text()
    library = compile_source("cfb_pin_ga_kernel", source, KERNEL_FLAGS)
    return None if library is None else GAKernel(library)


def load_kernel() -> GAKernel | None:
    """The compiled kernel (built into the cache on first use), or None: no compiler, or ``CFB_PIN_GA_KERNEL=off``."""
    return _load(os.environ.get("CFB_PIN_GA_KERNEL", "on").lower() not in ("off", "0", "no", "false"))
