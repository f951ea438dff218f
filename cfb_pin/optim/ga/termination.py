"""Stall termination (best feasible J unchanged to ftol over a window) and the generation cap."""

from __future__ import annotations

import math

import numpy as np
from pymoo.core.termination import TerminateIfAny, Termination
from pymoo.termination.max_gen import MaximumGenerationTermination

from ..settings import GASettings

__all__ = ["StallTermination", "make_termination"]


class StallTermination(Termination):
    """Stop when the best feasible J changed by less than ``ftol`` over the last ``period`` generations.

    At generation g (counting the initial population as 1) the search stops when g > period and
    best(g - period) - best(g) < ftol, best(g) being the lowest feasible J of ``algorithm.opt``. It does
    not stop before a feasible design exists. Works with any pymoo algorithm that sets ``opt``.

    Args:
        ftol: Absolute tolerance on J.
        period: Stall window, generations.
    """

    def __init__(self, ftol: float = 1e-8, period: int = 600):
        super().__init__()
        self.ftol = float(ftol)
        self.period = int(period)
        self.history: list[float] = []
        self.stalled_for = 0
        self._anchor = (0, math.inf)

    def _update(self, algorithm) -> float:
        best = getattr(algorithm, "best_feasible", None)
        if best is None:  # any pymoo algorithm: its optimum
            opt = algorithm.opt
            feasible = np.asarray(opt.get("feas"), dtype=bool).ravel()
            values = np.asarray(opt.get("F"), dtype=float)[:, 0][feasible]
            best = float(values.min()) if values.size else math.inf
        self.history.append(best)
        index = len(self.history) - 1
        if not math.isfinite(best):
            self.stalled_for = 0
            return 0.0
        # For display: generations since the best last improved by at least ftol.
        if not self._anchor[1] - best < self.ftol:
            self._anchor = (index, best)
        self.stalled_for = index - self._anchor[0]
        if index >= self.period and self.history[index - self.period] - best < self.ftol:
            return 1.0
        return min(self.stalled_for / self.period, 0.999)


def make_termination(settings: GASettings) -> Termination:
    """Stop at ``settings.generations`` or after ``settings.stall_generations`` stalled generations."""
    return TerminateIfAny(
        MaximumGenerationTermination(settings.generations), StallTermination(settings.ftol, settings.stall_generations)
    )
