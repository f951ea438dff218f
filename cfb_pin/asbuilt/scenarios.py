"""As-built scenarios: seeded unit deviations and their map to as-built parameters and free-length offset."""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from ..model.design import N_PARAMETERS, PARAMETER_NAMES
from ..model.geometry import installation
from .tolerances import TOLERANCE_NAMES, ToleranceSpec

__all__ = ["STREAMS", "unit_draws", "as_built_function", "as_built", "nominal_free_length"]

#: Random streams: the Monte-Carlo sample (also the common random numbers of allocation and robust
#: design) and the two pick-freeze matrices of the Sobol' analysis.
STREAMS = {"monte_carlo": 0, "sobol_a": 1, "sobol_b": 2, "robust": 3}
_K = PARAMETER_NAMES.index("k")


def unit_draws(distribution: str, size: int, seed: int, chunk: int = 0, stream: str = "monte_carlo") -> np.ndarray:
    """Deviations in units of the half-width, shape (size, 12), columns :data:`TOLERANCE_NAMES`.

    ``normal``: N(0, 1/3^2) (so half-width x draw has sigma = half-width / 3); ``uniform``: U(-1, 1).
    Chunk ``c`` of stream ``s`` always draws from ``SeedSequence(seed, spawn_key=(s, c))``, so a chunk's
    numbers do not depend on where or in which order it runs.
    """
    rng = np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(STREAMS[stream], int(chunk))))
    shape = (int(size), len(TOLERANCE_NAMES))
    if distribution == "normal":
        return rng.standard_normal(shape) / 3.0
    return rng.uniform(-1.0, 1.0, shape)


@functools.cache
def as_built_function() -> ca.Function:
    """CasADi (x_nominal[11], half_widths[12], unit[12]) -> (x[11] as built, free-length offset delta, mm).

    Deviation d = half_width * unit; lengths, angles and sizes add d; k is relative: k (1 + d_k).
    The bought spring's free length is the nominal installed length l0(x_nominal) + d_free; the
    as-built geometry installs it at l0(x), so delta = l0(x_nominal) + d_free - l0(x) (MODEL.md s. 14).
    """
    nominal = ca.SX.sym("x_nominal", N_PARAMETERS)
    half = ca.SX.sym("half_widths", len(TOLERANCE_NAMES))
    unit = ca.SX.sym("unit", len(TOLERANCE_NAMES))
    d = half * unit
    parts = [nominal[i] * (1 + d[i]) if i == _K else nominal[i] + d[i] for i in range(N_PARAMETERS)]
    x = ca.vertcat(*parts)
    delta = installation(nominal).spring_length + d[N_PARAMETERS] - installation(x).spring_length
    return ca.Function(
        "cfb_as_built",
        [nominal, half, unit],
        [x, delta],
        ["x_nominal", "half_widths", "unit"],
        ["x", "free_length_offset"],
    )


def as_built(x_nominal, spec: ToleranceSpec, unit) -> tuple[np.ndarray, np.ndarray]:
    """As-built parameters (n, 11) and free-length offsets (n,) of unit deviations (n, 12)."""
    unit = np.atleast_2d(np.asarray(unit, dtype=float))
    n = unit.shape[0]
    if n == 0:
        return np.zeros((0, N_PARAMETERS)), np.zeros(0)
    x, delta = as_built_function().map(n)(np.asarray(x_nominal, dtype=float), np.array(spec.half_widths), unit.T)
    return np.asarray(x).T.copy(), np.asarray(delta).ravel()


def nominal_free_length(x_nominal) -> float:
    """The nominal spring's free length l0(x_nominal), mm (the spring is bought free at installation)."""
    return float(installation(ca.DM(np.asarray(x_nominal, dtype=float))).spring_length)
