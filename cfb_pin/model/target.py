"""Target torque curves of a branch and the flexion workspace they are fitted over (MODEL.md s. 5 and 13).

A target is known to the compiled model only through its values tau_ref(dtheta_j) at the workspace
samples (:meth:`Target.values`), a parameter vector of the evaluator: a new target on the same
workspace needs no recompilation. Kinds: :class:`PolynomialTarget` (sum_i a_i dtheta^i, i >= 1),
:class:`SampledTarget` (points joined by a shape-preserving cubic, PCHIP) and :class:`StiffnessTarget`
(a stiffness profile K_ref, polynomial or sampled, integrated from tau_ref(0) = 0).
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import numpy as np

from .._checks import check_flag, check_integer, check_table
from ..errors import ConfigError
from .target_file import MIN_POINTS, read_curve_csv

__all__ = [
    "MAX_WORKSPACE_SAMPLES",
    "Workspace",
    "Target",
    "PolynomialTarget",
    "SampledTarget",
    "StiffnessTarget",
    "TARGET_KEYS",
    "PAPER_TARGET",
    "PAPER_WORKSPACE",
    "get_target_preset",
    "target_from_table",
]

#: Largest |tau_ref| on the workspace below which a target counts as zero everywhere, N mm.
ZERO_TARGET = 1e-12


#: Most workspace samples: the compiled model inlines every sample, and on a 2-core machine 1000 samples gave
#: 5.4 MB of C that took ~5 min and 2.6 GB to compile (500: 2.4 MB, 80 s; 5000 did not compile in 300 s).
MAX_WORKSPACE_SAMPLES = 1000
_SAMPLES_REASON = (
    "the compiled model inlines every sample: 1000 already take ~5 min and 2.6 GB of memory to compile, "
    "more do not compile in reasonable time"
)


@dataclass(frozen=True)
class Workspace:
    """Flexion samples over which torque, inertia and feasibility are evaluated.

    Attributes:
        start: First flexion sample, rad.
        stop: Last flexion sample, rad (inclusive).
        samples: Number of evenly spaced samples N, in [2, :data:`MAX_WORKSPACE_SAMPLES`].
    """

    start: float = 0.0
    stop: float = 1.0
    samples: int = 200

    def __post_init__(self):
        for key in ("start", "stop"):
            value = getattr(self, key)
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float, np.floating, np.integer))
                or not math.isfinite(value)
            ):
                raise ConfigError(
                    f"workspace.{key} must be a finite number of rad, got {value!r}",
                    key=f"workspace.{key}",
                    value=value,
                )
        check_integer(self.samples, "workspace.samples", 2, MAX_WORKSPACE_SAMPLES, why=_SAMPLES_REASON)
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


def _numbers(key: str, values, *, minimum: int = 1) -> tuple[float, ...]:
    """``values`` as a tuple of finite floats (at least ``minimum``), else ConfigError naming ``key``."""
    if isinstance(values, (str, bytes)) or not hasattr(values, "__len__"):
        raise ConfigError(f"{key} must be a list of numbers, got {values!r}", key=key, value=values)
    out = []
    for i, value in enumerate(values):
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float, np.floating, np.integer))
            or not math.isfinite(value)
        ):
            raise ConfigError(f"{key}[{i}] must be a finite number, got {value!r}", key=key, value=value)
        out.append(float(value))
    if len(out) < minimum:
        raise ConfigError(f"{key} needs at least {minimum} number(s), got {len(out)}", key=key, value=values)
    return tuple(out)


class Target:
    """A target torque curve tau_ref(dtheta), N mm; subclasses say how it is given.

    Subclasses implement :meth:`torque`, :meth:`stiffness`, :meth:`to_dict` and :meth:`describe`, and
    may restrict :attr:`domain` (the flexions it is defined on without extrapolation).
    """

    kind: ClassVar[str] = ""

    def torque(self, flexion) -> np.ndarray:
        """tau_ref(dtheta), N mm."""
        raise NotImplementedError

    def stiffness(self, flexion) -> np.ndarray:
        """K_ref(dtheta) = d tau_ref / d dtheta, N mm/rad."""
        raise NotImplementedError

    def to_dict(self) -> dict:
        """A ``[target]`` table that :func:`target_from_table` reads back to an equal target."""
        raise NotImplementedError

    def describe(self) -> str:
        """One line for a reader (kind, coefficients or source)."""
        raise NotImplementedError

    @property
    def domain(self) -> tuple[float, float] | None:
        """(first, last) flexion where the target is defined without extrapolation, rad; None: everywhere."""
        return None

    @property
    def flexion_range(self) -> tuple[float, float] | None:
        """(first, last) flexion of sampled points, rad (the default workspace); None for a formula."""
        flexion = getattr(self, "flexion", ())
        return (flexion[0], flexion[-1]) if flexion else None

    def values(self, workspace: Workspace) -> np.ndarray:
        """tau_ref at the workspace samples, N mm, shape (N,): the evaluator's reference vector."""
        return np.asarray(self.torque(workspace.flexions()), dtype=float).reshape(-1)

    def max_abs_torque(self, workspace: Workspace) -> float:
        """max_j |tau_ref(dtheta_j)| over the workspace samples, N mm (the J_T normaliser)."""
        return float(np.max(np.abs(self.values(workspace))))

    def check(self, workspace: Workspace) -> None:
        """Raise :class:`ConfigError` if the workspace leaves the domain or the target vanishes on it."""
        domain = self.domain
        if domain is not None and (workspace.start < domain[0] or workspace.stop > domain[1]):
            raise ConfigError(
                f"The workspace [{workspace.start:g}, {workspace.stop:g}] rad leaves the flexion range "
                f"[{domain[0]:g}, {domain[1]:g}] rad of the target ({self.describe()}); shorten the workspace "
                "or ask for extrapolation (extrapolate = true, --extrapolate)",
                key="workspace",
                value=(workspace.start, workspace.stop),
            )
        values = self.values(workspace)
        if not np.all(np.isfinite(values)):
            raise ConfigError(f"The target ({self.describe()}) is not finite on the workspace", key="target")
        if not float(np.max(np.abs(values))) > ZERO_TARGET:
            raise ConfigError(
                f"The target ({self.describe()}) is zero at every sample of the workspace "
                f"[{workspace.start:g}, {workspace.stop:g}] rad, so J_T = E_T / max|tau_ref| is undefined",
                key="target",
                value=self.to_dict(),
            )

    def check_nonzero(self, workspace: Workspace) -> None:
        """Alias of :meth:`check` (kept for callers of the quadratic-only API)."""
        self.check(workspace)


def _power_text(coefficient: float, power: int, first: bool) -> str:
    sign = "-" if coefficient < 0 else ("" if first else "+")
    magnitude = f"{abs(coefficient):g}"
    term = "dθ" if power == 1 else f"dθ^{power}"
    term = magnitude if power == 0 else f"{magnitude} {term}"
    return f"{sign} {term}".strip() if first else f"{sign} {term}"


@dataclass(frozen=True)
class PolynomialTarget(Target):
    """tau_ref = sum_i a_i dtheta^i, i = 1..n (no constant term: tau_ref(0) = 0).

    Attributes:
        coefficients: (a1, a2, ..., an), a_i in N mm/rad^i; two numbers are the paper's quadratic.
    """

    coefficients: tuple = (73.6, -35.5)
    kind: ClassVar[str] = "polynomial"

    def __post_init__(self):
        object.__setattr__(self, "coefficients", _numbers("target.coefficients", self.coefficients))

    @classmethod
    def from_stiffness_range(
        cls, k_min: float, k_max: float, preload_min: float, preload_max: float
    ) -> PolynomialTarget:
        """Quadratic target whose antagonistic stiffness K_q = 2 (a1 + 2 a2 e) spans [k_min, k_max].

        Args:
            k_min: Antagonistic stiffness at ``preload_min``, N mm/rad.
            k_max: Antagonistic stiffness at ``preload_max``, N mm/rad.
            preload_min: Smallest preload e, rad.
            preload_max: Largest preload e, rad.
        """
        values = dict(k_min=k_min, k_max=k_max, preload_min=preload_min, preload_max=preload_max)
        for key, value in values.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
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
        return cls((a1, a2))

    @property
    def degree(self) -> int:
        """Highest power n."""
        return len(self.coefficients)

    def torque(self, flexion):
        """tau_ref(dtheta), N mm (numpy or CasADi input), by Horner's rule."""
        total = 0.0
        for a in reversed(self.coefficients):
            total = (total + a) * flexion
        return total

    def stiffness(self, flexion):
        """K_ref = sum_i i a_i dtheta^(i-1), N mm/rad."""
        total = 0.0 * flexion
        for i, a in reversed(list(enumerate(self.coefficients, start=1))):
            total = total * flexion + i * a
        return total

    def to_dict(self) -> dict:
        return {"kind": self.kind, "coefficients": list(self.coefficients)}

    def describe(self) -> str:
        terms = [_power_text(a, i, i == 1) for i, a in enumerate(self.coefficients, start=1) if a != 0 or i == 1]
        return "tau_ref = " + " ".join(terms) + " N mm"


def _check_samples(key: str, flexion, values, name: str) -> tuple[tuple, tuple]:
    flexion = _numbers(f"{key}.flexion", flexion, minimum=MIN_POINTS)
    values = _numbers(f"{key}.{name}", values, minimum=MIN_POINTS)
    if len(flexion) != len(values):
        raise ConfigError(
            f"{key}: {len(flexion)} flexions but {len(values)} {name} values", key=f"{key}.{name}", value=len(values)
        )
    steps = np.diff(flexion)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0)) + 1
        raise ConfigError(
            f"{key}.flexion[{i}] = {flexion[i]:g} rad is not greater than flexion[{i - 1}] = "
            f"{flexion[i - 1]:g} rad; flexions must be strictly increasing",
            key=f"{key}.flexion",
            value=flexion[i],
        )
    return flexion, values


@functools.lru_cache(maxsize=64)
def _pchip(flexion: tuple, values: tuple, extrapolate: bool):
    from scipy.interpolate import PchipInterpolator

    return PchipInterpolator(np.asarray(flexion), np.asarray(values), extrapolate=extrapolate)


def _source_text(source: str, lines) -> str:
    if not source:
        return ""
    return f" from {source}" + (f" (lines {lines[0]}-{lines[1]})" if lines else "")


@dataclass(frozen=True)
class SampledTarget(Target):
    """tau_ref through given points, joined by a shape-preserving piecewise cubic (PCHIP: no overshoot).

    Attributes:
        flexion: Flexions, rad, strictly increasing (>= 3 points).
        torque_values: tau_ref at those flexions, N mm.
        source: Where the points came from (a file name, for messages; not compared).
        extrapolate: Allow a workspace beyond the points (the end cubics continue).
        lines: First and last line of the points in ``source`` (for messages; not compared).
    """

    flexion: tuple = ()
    torque_values: tuple = ()
    source: str = field(default="", compare=False)
    extrapolate: bool = False
    lines: tuple | None = field(default=None, compare=False)
    kind: ClassVar[str] = "samples"

    def __post_init__(self):
        flexion, values = _check_samples("target", self.flexion, self.torque_values, "torque")
        object.__setattr__(self, "flexion", flexion)
        object.__setattr__(self, "torque_values", values)
        object.__setattr__(self, "extrapolate", check_flag(self.extrapolate, "target.extrapolate"))

    @classmethod
    def from_csv(cls, path: str | os.PathLike, *, extrapolate: bool = False) -> SampledTarget:
        """Points from a CSV file (header line, then flexion in rad and torque in N mm per line)."""
        curve = read_curve_csv(path, "torque", "N mm")
        return cls(tuple(curve.flexion), tuple(curve.values), curve.source, extrapolate, curve.lines)

    @property
    def domain(self):
        return None if self.extrapolate else (self.flexion[0], self.flexion[-1])

    def torque(self, flexion) -> np.ndarray:
        return _pchip(self.flexion, self.torque_values, self.extrapolate)(np.asarray(flexion, dtype=float))

    def stiffness(self, flexion) -> np.ndarray:
        return _pchip(self.flexion, self.torque_values, self.extrapolate).derivative()(np.asarray(flexion, dtype=float))

    def to_dict(self) -> dict:
        return {
            "kind": self.kind,
            "flexion": list(self.flexion),
            "torque": list(self.torque_values),
            "extrapolate": self.extrapolate,
            "source": self.source,
        }

    def describe(self) -> str:
        return f"{len(self.flexion)} torque samples{_source_text(self.source, self.lines)}, PCHIP"


@dataclass(frozen=True)
class StiffnessTarget(Target):
    """tau_ref(dtheta) = integral from 0 to dtheta of a stiffness profile K_ref (so tau_ref(0) = 0).

    Give either ``coefficients`` (K_ref = sum_i c_i dtheta^i, i >= 0, c_i in N mm/rad^(i+1)) or sampled
    points (``flexion``, ``stiffness_values``), joined by PCHIP and integrated exactly; a sampled profile
    must cover dtheta = 0 and the workspace unless ``extrapolate``.

    Attributes:
        coefficients: (c0, c1, ...) of a polynomial profile, or () for a sampled one.
        flexion: Flexions of a sampled profile, rad.
        stiffness_values: K_ref at those flexions, N mm/rad.
        source: Where the points came from (for messages; not compared).
        extrapolate: Allow flexions beyond the points.
        lines: First and last line of the points in ``source`` (for messages; not compared).
    """

    coefficients: tuple = ()
    flexion: tuple = ()
    stiffness_values: tuple = ()
    source: str = field(default="", compare=False)
    extrapolate: bool = False
    lines: tuple | None = field(default=None, compare=False)
    kind: ClassVar[str] = "stiffness"

    def __post_init__(self):
        if bool(self.coefficients) == bool(self.flexion or self.stiffness_values):
            raise ConfigError(
                "A stiffness target takes either coefficients or sampled points (flexion, stiffness)",
                key="target",
                value=self.to_dict(),
            )
        if self.coefficients:
            object.__setattr__(self, "coefficients", _numbers("target.coefficients", self.coefficients))
        else:
            flexion, values = _check_samples("target", self.flexion, self.stiffness_values, "stiffness")
            object.__setattr__(self, "flexion", flexion)
            object.__setattr__(self, "stiffness_values", values)
        object.__setattr__(self, "extrapolate", check_flag(self.extrapolate, "target.extrapolate"))

    @classmethod
    def from_csv(cls, path: str | os.PathLike, *, extrapolate: bool = False) -> StiffnessTarget:
        """Points from a CSV file (header line, then flexion in rad and stiffness in N mm/rad per line)."""
        curve = read_curve_csv(path, "stiffness", "N mm/rad")
        return cls(
            flexion=tuple(curve.flexion),
            stiffness_values=tuple(curve.values),
            source=curve.source,
            extrapolate=extrapolate,
            lines=curve.lines,
        )

    def as_polynomial(self) -> PolynomialTarget | None:
        """The equal :class:`PolynomialTarget` (a_{i+1} = c_i / (i + 1)) of a polynomial profile, else None."""
        if not self.coefficients:
            return None
        return PolynomialTarget(tuple(c / (i + 1) for i, c in enumerate(self.coefficients)))

    @property
    def domain(self):
        if self.coefficients or self.extrapolate:
            return None
        return (self.flexion[0], self.flexion[-1])

    def check(self, workspace: Workspace) -> None:
        domain = self.domain
        if domain is not None and not domain[0] <= 0.0 <= domain[1]:
            raise ConfigError(
                f"The stiffness profile ({self.describe()}) covers [{domain[0]:g}, {domain[1]:g}] rad, which does "
                "not contain dtheta = 0 where tau_ref(0) = 0 starts the integration; add a point at 0 or ask for "
                "extrapolation",
                key="target.flexion",
                value=domain,
            )
        super().check(workspace)

    def torque(self, flexion):
        polynomial = self.as_polynomial()
        if polynomial is not None:
            return polynomial.torque(flexion)
        integral = _pchip(self.flexion, self.stiffness_values, self.extrapolate).antiderivative()
        return integral(np.asarray(flexion, dtype=float)) - integral(0.0)

    def stiffness(self, flexion):
        polynomial = self.as_polynomial()
        if polynomial is not None:
            return polynomial.stiffness(flexion)
        return _pchip(self.flexion, self.stiffness_values, self.extrapolate)(np.asarray(flexion, dtype=float))

    def to_dict(self) -> dict:
        if self.coefficients:
            return {"kind": self.kind, "coefficients": list(self.coefficients)}
        return {
            "kind": self.kind,
            "flexion": list(self.flexion),
            "stiffness": list(self.stiffness_values),
            "extrapolate": self.extrapolate,
            "source": self.source,
        }

    def describe(self) -> str:
        if self.coefficients:
            terms = [_power_text(c, i, i == 0) for i, c in enumerate(self.coefficients) if c != 0 or i == 0]
            return "K_ref = " + " ".join(terms) + " N mm/rad, integrated from tau_ref(0) = 0"
        return (
            f"{len(self.flexion)} stiffness samples{_source_text(self.source, self.lines)}, PCHIP, "
            "integrated from tau_ref(0) = 0"
        )


PAPER_TARGET = PolynomialTarget((73.6, -35.5))
PAPER_WORKSPACE = Workspace(0.0, 1.0, 200)

#: Keys a ``[target]`` table accepts.
TARGET_KEYS = (
    "kind",
    "preset",
    "a1",
    "a2",
    "coefficients",
    "file",
    "flexion",
    "torque",
    "stiffness",
    "extrapolate",
    "source",
)
_KIND_KEYS = {
    "polynomial": {"kind", "preset", "a1", "a2", "coefficients"},
    "samples": {"kind", "file", "flexion", "torque", "extrapolate", "source"},
    "stiffness": {"kind", "coefficients", "file", "flexion", "stiffness", "extrapolate", "source"},
}


def get_target_preset(name: str) -> Target:
    """A named target (``paper``)."""
    if not isinstance(name, str) or name.lower() != "paper":
        raise ConfigError(f"Unknown target preset {name!r}; known: paper", key="target.preset", value=name)
    return PAPER_TARGET


def _polynomial_from_table(table: Mapping) -> PolynomialTarget:
    if "coefficients" in table and ({"a1", "a2"} & set(table)):
        raise ConfigError(
            "[target] takes either coefficients = [a1, a2, ...] or a1/a2, not both",
            key="target.coefficients",
            value=table["coefficients"],
        )
    if "coefficients" in table:
        return PolynomialTarget(_numbers("target.coefficients", table["coefficients"]))
    base = get_target_preset(table["preset"]) if "preset" in table else PAPER_TARGET
    a = list(base.coefficients) + [0.0] * max(0, 2 - len(base.coefficients))
    for i, key in enumerate(("a1", "a2")):
        if key in table:
            a[i] = _numbers(f"target.{key}", [table[key]])[0]
    return PolynomialTarget(tuple(a))


def target_from_table(table: Mapping, root: str | os.PathLike | None = None) -> Target:
    """A target from a ``[target]`` table (TOML or :meth:`Target.to_dict`).

    ``kind`` is ``polynomial`` (default; ``coefficients = [a1, a2, ...]`` or ``a1``/``a2`` or
    ``preset``), ``samples`` (``file`` or inline ``flexion``/``torque``) or ``stiffness``
    (``coefficients = [c0, c1, ...]``, or ``file`` / inline ``flexion``/``stiffness``); ``extrapolate``
    allows a workspace beyond sampled points. A relative ``file`` is read from ``root``.

    Raises:
        ConfigError: Unknown kind or key, a missing or conflicting key; DataFileError for a bad file.
    """
    table = check_table(table, "target", TARGET_KEYS)
    kind = table.get("kind", "polynomial")
    if kind not in _KIND_KEYS:
        raise ConfigError(
            f"target.kind must be one of {', '.join(_KIND_KEYS)}, got {kind!r}", key="target.kind", value=kind
        )
    stray = sorted(set(table) - _KIND_KEYS[kind])
    if stray:
        raise ConfigError(
            f"target.{stray[0]} does not apply to kind = {kind!r}", key=f"target.{stray[0]}", value=table[stray[0]]
        )
    if kind == "polynomial":
        return _polynomial_from_table(table)
    extrapolate = table.get("extrapolate", False)
    values_key = "torque" if kind == "samples" else "stiffness"
    cls = SampledTarget if kind == "samples" else StiffnessTarget
    given = [k for k in ("coefficients", "file", "flexion") if k in table]
    if len(given) != 1:
        options = "coefficients, file or flexion + stiffness" if kind == "stiffness" else "file or flexion + torque"
        raise ConfigError(f"A {kind!r} target takes exactly one of {options}", key="target", value=dict(table))
    if "coefficients" in table:
        return StiffnessTarget(coefficients=_numbers("target.coefficients", table["coefficients"]))
    if "file" in table:
        path = Path(table["file"])
        if root is not None and not path.is_absolute():
            path = Path(root) / path
        return cls.from_csv(path, extrapolate=extrapolate)
    if values_key not in table:
        raise ConfigError(f"target.{values_key} is missing (the values at target.flexion)", key=f"target.{values_key}")
    points = dict(flexion=table["flexion"], source=str(table.get("source", "")), extrapolate=extrapolate)
    if kind == "samples":
        return SampledTarget(torque_values=table["torque"], **points)
    return StiffnessTarget(stiffness_values=table["stiffness"], **points)
