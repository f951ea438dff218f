"""One engine's trajectory of one input condition (Drake, PyBullet), in the shape the cross-engine table reads."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["EngineResponse"]


@dataclass(frozen=True)
class EngineResponse:
    """Recorded trajectory of the actuator under one condition in one engine (SI).

    Attributes:
        engine: Engine name (``drake``, ``pybullet``).
        name: Condition name.
        time: Recorded times, s.
        u1, u2: Carrier angles, rad.
        q: Output angle, rad.
        loop_gap: Largest loop-closure point gap at each recorded time, m.
        loop_angle_gap: Largest weld rotation residual at each recorded time, rad (zeros where welds are joints).
        time_step: Engine step, s.
        wall_time: Wall-clock time of the stepping loop, s.
        settings: Engine settings (JSON-ready).
    """

    engine: str
    name: str
    time: np.ndarray
    u1: np.ndarray
    u2: np.ndarray
    q: np.ndarray
    loop_gap: np.ndarray
    loop_angle_gap: np.ndarray
    time_step: float
    wall_time: float
    settings: dict = field(default_factory=dict)

    @property
    def simulated_per_wall_second(self) -> float:
        """Simulated seconds per wall-clock second."""
        return float(self.time[-1] - self.time[0]) / self.wall_time if self.wall_time > 0 else math.inf

    def summary(self) -> dict:
        """Scalar results (JSON-ready)."""
        return {
            "engine": self.engine,
            "name": self.name,
            "final_q": float(self.q[-1]),
            "max_loop_gap_m": float(np.max(self.loop_gap)),
            "initial_loop_gap_m": float(self.loop_gap[0]),
            "max_loop_angle_gap_rad": float(np.max(self.loop_angle_gap)),
            "time_step_s": self.time_step,
            "wall_time_s": self.wall_time,
            "simulated_seconds_per_wall_second": self.simulated_per_wall_second,
            "settings": dict(self.settings),
        }
