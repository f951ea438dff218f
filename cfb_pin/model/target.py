"""The target torque curve of a branch and the flexion workspace it is fitted over (MODEL.md s. 5)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError

__all__ = ["Workspace", "Target", "PAPER_TARGET", "PAPER_WORKSPACE", "get_target_preset"]


@dataclass(frozen=True)
class Workspace:
    """Flexion samples over which torque, inertia and feasibility are evaluated.

    Attributes:
        start: First flexion sample, rad.
        stop: Last flexion sample, rad (inclusive).
        samples: Number of evenly spaced samples N (>= 2).
    """

    start: float = 0.0
    stop: float = 1.0
    samples: int = 200

    def __post_init__(self):
        for key in ("start", "stop"):
            value = getattr(self, key)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ConfigError(
                    f"workspace.{key} must be a finite number of rad, got {value!r}",
                    key=f"workspace.{key}",
                    value=value,
                )
        if (
            not (isinstance(self.samples, (int, np.integer)) and not isinstance(self.samples, bool))
            or self.samples < 2
            or self.samples > 100_000
        ):
            raise ConfigError(
                f"workspace.samples must be an integer in [2, 100000], got {self.samples!r}",
                key="workspace.samples",
                value=self.samples,
            )
        if not self.stop > self.start:
            raise ConfigError(
                f"workspace.stop ({self.stop}) must be greater than workspace.start ({self.start})",
                key="workspace.stop",
                value=self.stop,
            )
        if abs(self.start) > math.pi or abs(self.stop) > math.pi:
            raise ConfigError(
                "workspace flexion limits must lie in [-pi, pi] rad", key="workspace", value=(self.start, self.stop)
            )
        object.__setattr__(self, "start", float(self.start))
        object.__setattr__(self, "stop", float(self.stop))
        object.__setattr__(self, "samples", int(self.samples))

    def flexions(self) -> np.ndarray:
        """The flexion samples dtheta_j, rad, shape (N,)."""
        return np.linspace(self.start, self.stop, self.samples)


@dataclass(frozen=True)
class Target:
    """Quadratic target torque tau_ref = a1 dtheta + a2 dtheta^2.

    Attributes:
        a1: Linear coefficient, N mm/rad.
        a2: Quadratic coefficient, N mm/rad^2.
    """

    a1: float = 73.6
    a2: float = -35.5

    def __post_init__(self):
        for key in ("a1", "a2"):
            value = getattr(self, key)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ConfigError(
                    f"target.{key} must be a finite number, got {value!r}", key=f"target.{key}", value=value
                )
            object.__setattr__(self, key, float(value))

    @classmethod
    def from_stiffness_range(cls, k_min: float, k_max: float, preload_min: float, preload_max: float) -> Target:
        """Target whose antagonistic stiffness K_q = 2 (a1 + 2 a2 e) spans [k_min, k_max] over preloads.

        Args:
            k_min: Antagonistic stiffness at ``preload_min``, N mm/rad.
            k_max: Antagonistic stiffness at ``preload_max``, N mm/rad.
            preload_min: Smallest preload e, rad.
            preload_max: Largest preload e, rad.
        """
        values = dict(k_min=k_min, k_max=k_max, preload_min=preload_min, preload_max=preload_max)
        for key, value in values.items():
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ConfigError(
                    f"stiffness_range.{key} must be a finite number, got {value!r}",
                    key=f"stiffness_range.{key}",
                    value=value,
                )
        if not preload_max > preload_min:
            raise ConfigError(
                f"stiffness_range: preload_max ({preload_max}) must exceed preload_min ({preload_min})",
                key="stiffness_range.preload_max",
                value=preload_max,
            )
        a2 = (k_max - k_min) / (4.0 * (preload_max - preload_min))
        a1 = k_max / 2.0 - 2.0 * a2 * preload_max
        return cls(a1=a1, a2=a2)

    def torque(self, flexion):
        """tau_ref(dtheta), N mm (numpy or CasADi input)."""
        return self.a1 * flexion + self.a2 * flexion**2

    def stiffness(self, flexion):
        """K_ref(dtheta) = a1 + 2 a2 dtheta, N mm/rad."""
        return self.a1 + 2.0 * self.a2 * flexion

    def max_abs_torque(self, workspace: Workspace) -> float:
        """max_j |tau_ref(dtheta_j)| over the workspace samples, N mm (the J_T normaliser)."""
        return float(np.max(np.abs(self.torque(workspace.flexions()))))

    def check_nonzero(self, workspace: Workspace) -> None:
        """Raise :class:`ConfigError` if the target vanishes on the workspace (J_T would be undefined)."""
        if not self.max_abs_torque(workspace) > 1e-12:
            raise ConfigError(
                f"The target tau_ref = {self.a1:g} dtheta + {self.a2:g} dtheta^2 is zero at every sample of the "
                f"workspace [{workspace.start:g}, {workspace.stop:g}] rad, so J_T = E_T / max|tau_ref| is undefined",
                key="target",
                value=(self.a1, self.a2),
            )


PAPER_TARGET = Target(a1=73.6, a2=-35.5)
PAPER_WORKSPACE = Workspace(0.0, 1.0, 200)


def get_target_preset(name: str) -> Target:
    """A named target (``paper``)."""
    if name.lower() != "paper":
        raise ConfigError(f"Unknown target preset '{name}'; known: paper", key="target", value=name)
    return PAPER_TARGET
