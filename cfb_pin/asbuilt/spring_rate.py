"""The yield bound that no geometry can beat: a spring-rate error scales the whole torque curve (MODEL.md s. 14)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from statistics import NormalDist

import numpy as np

from ..model.problem import Problem
from .tolerances import ToleranceSpec

__all__ = ["SpringRateBound", "spring_rate_yield_bound", "spring_rate_half_width", "spring_rate_bound"]

_PHI = NormalDist().cdf


def _probability(low: float, high: float, half_width: float, distribution: str) -> float:
    """P(low <= eps <= high) for the relative rate error eps of the spec's distribution."""
    if half_width == 0:
        return 1.0 if low <= 0 <= high else 0.0
    if distribution == "normal":
        sigma = half_width / 3.0
        return max(0.0, _PHI(high / sigma) - _PHI(low / sigma))
    return max(0.0, min(high, half_width) - max(low, -half_width)) / (2 * half_width)


def spring_rate_yield_bound(relative_limit: float, half_width: float, distribution: str = "normal") -> float:
    """max over c > 0 of P(|(1 + eps) c - 1| <= e): the best yield of any design when only k varies.

    As built, tau_B = (1 + eps) g with g independent of eps (k multiplies the potential); writing
    g = c tau_ref + g_perp, E_T^2 >= ((1 + eps) c - 1)^2 R^2 with R = RMS(tau_ref), so for every
    geometry (and any other deviations) P(E_T <= E) <= P(|(1 + eps) c - 1| <= E / R) <= this bound.

    Args:
        relative_limit: e = E / R, the torque-RMSE limit over the RMS of the target.
        half_width: Relative half-width of k (0.10 = +-10 %).
        distribution: ``normal`` (sigma = half-width / 3) or ``uniform``.
    """
    e = float(relative_limit)

    def probability(a):  # a = 1 / c: eps in [(1 - e) a - 1, (1 + e) a - 1]
        return _probability((1 - e) * a - 1, (1 + e) * a - 1, half_width, distribution)

    low, high = 0.5, 2.0
    ratio = (math.sqrt(5) - 1) / 2
    for _ in range(200):  # golden section: the probability is unimodal in a
        a, b = high - ratio * (high - low), low + ratio * (high - low)
        if probability(a) < probability(b):
            low = a
        else:
            high = b
    return max(probability(0.5 * (low + high)), probability(1.0))


def spring_rate_half_width(relative_limit: float, target_yield: float, distribution: str = "normal") -> float:
    """Largest relative k half-width whose :func:`spring_rate_yield_bound` still reaches ``target_yield``."""
    low, high = 0.0, 0.999
    if spring_rate_yield_bound(relative_limit, high, distribution) >= target_yield:
        return high
    for _ in range(100):
        middle = 0.5 * (low + high)
        if spring_rate_yield_bound(relative_limit, middle, distribution) >= target_yield:
            low = middle
        else:
            high = middle
    return low


@dataclass(frozen=True)
class SpringRateBound:
    """What the spring-rate tolerance alone allows.

    Attributes:
        target_rms: R = RMS of tau_ref over the workspace, N mm.
        max_torque_rmse: The yield limit E, N mm.
        k_half_width: The spec's relative half-width of k.
        yield_bound: No design reaches a higher yield with this k tolerance.
        target_yield: The yield asked for.
        k_half_width_for_target: The largest k half-width that lets some design reach it.
    """

    target_rms: float
    max_torque_rmse: float
    k_half_width: float
    yield_bound: float
    target_yield: float
    k_half_width_for_target: float

    def to_dict(self) -> dict:
        """JSON-ready record."""
        return dict(vars(self))


def spring_rate_bound(
    spec: ToleranceSpec, problem: Problem | None = None, *, max_torque_rmse: float = 1.0, target_yield: float = 0.95
) -> SpringRateBound:
    """The spring-rate yield bound of ``spec`` on ``problem``'s target and workspace."""
    problem = Problem() if problem is None else problem
    rms = float(np.sqrt(np.mean(problem.reference() ** 2)))
    e = max_torque_rmse / rms
    h = spec.half_width("k")
    return SpringRateBound(
        target_rms=rms,
        max_torque_rmse=float(max_torque_rmse),
        k_half_width=h,
        yield_bound=spring_rate_yield_bound(e, h, spec.distribution),
        target_yield=target_yield,
        k_half_width_for_target=spring_rate_half_width(e, target_yield, spec.distribution),
    )
