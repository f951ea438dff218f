"""One engine's trajectory of one input condition (MuJoCo, Drake, PyBullet), as the cross-engine table reads it."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

__all__ = ["WallClock", "EngineResponse", "rotation_angle"]


class WallClock:
    """Mixin of recorded runs with ``time`` (recorded times, s) and ``wall_time`` (s)."""

    @property
    def simulated_per_wall_second(self) -> float:
        """Simulated seconds per wall-clock second."""
        return float(self.time[-1] - self.time[0]) / self.wall_time if self.wall_time > 0 else math.inf


def rotation_angle(R1: np.ndarray, R2: np.ndarray) -> float:
    """Angle of the rotation R1^T R2 (how far a weld is open), rad."""
    cosine = (np.trace(np.asarray(R1).T @ np.asarray(R2)) - 1.0) / 2.0
    return float(math.acos(max(-1.0, min(1.0, cosine))))


@dataclass(frozen=True)
class EngineResponse(WallClock):
    """Recorded trajectory of the actuator under one condition in one engine (SI).

    Attributes:
        engine: Engine name (``mujoco``, ``drake``, ``pybullet``).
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

    @classmethod
    def from_records(
        cls, engine: str, name: str, records: Mapping, time_step: float, wall_time: float, settings: dict
    ) -> EngineResponse:
        """From lists of recorded samples under the keys ``time``, ``u1``, ``u2``, ``q``, ``gap`` and, where the
        engine measures weld rotations, ``angle`` (zeros otherwise)."""
        count = len(records["time"])
        return cls(
            engine=engine,
            name=name,
            time=np.array(records["time"]),
            u1=np.array(records["u1"]),
            u2=np.array(records["u2"]),
            q=np.array(records["q"]),
            loop_gap=np.array(records["gap"]),
            loop_angle_gap=np.array(records["angle"]) if "angle" in records else np.zeros(count),
            time_step=float(time_step),
            wall_time=float(wall_time),
            settings=dict(settings),
        )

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
