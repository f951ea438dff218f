"""The benchmarks' one timer: the shortest wall time of repeated calls (the least disturbed by other load)."""

from __future__ import annotations

import time

__all__ = ["best_of"]


def best_of(function, repeats: int = 3) -> float:
    """Shortest wall time of ``repeats`` calls of ``function()``, s."""
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - start)
    return best
