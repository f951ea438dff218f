"""A whole optimization run from a TOML file: problem, GA, IPOPT, scan and selection settings, seed.

Every table and key is checked: an unknown key, a wrong type or a value out of range raises a
:class:`~cfb_pin.errors.ConfigError` naming the key (``ga.population``, ``bounds.l1``, ...) before
anything is optimized. Missing keys keep their defaults (the paper's problem and protocol).
``examples/paper.toml`` lists every key with its default and unit.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

from ..errors import ConfigError, DesignError
from ..model.design import PARAMETER_NAMES, Bounds
from ..model.mass_properties import Material
from ..model.problem import Constraints, Penalty, Problem, Scales, Weights
from ..model.target import Target, Workspace, get_target_preset
from .ga import GASettings
from .polish import PolishSettings
from .scan import ScanSettings
from .selection import SelectionSettings

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["RunConfig", "TABLES", "load_config", "config_from_dict", "parse_weights", "parse_numbers"]

#: Allowed keys of each table (``weights`` may also be an array [w_T, w_I, w_M]).
TABLES: dict[str, tuple[str, ...]] = {
    "weights": ("torque", "inertia", "mass"),
    "target": ("preset", "a1", "a2"),
    "stiffness_range": ("k_min", "k_max", "preload_min", "preload_max"),
    "workspace": ("start", "stop", "samples"),
    "material": ("density",),
    "scales": ("inertia", "com_offset", "com_offset_weight", "mass"),
    "constraints": ("spring_length", "spring_tolerance", "dead_point_angle"),
    "penalty": ("offset", "scale"),
    "bounds": PARAMETER_NAMES,
    "ga": tuple(GASettings.__dataclass_fields__),
    "polish": tuple(PolishSettings.__dataclass_fields__),
    "scan": tuple(ScanSettings.__dataclass_fields__),
    "selection": tuple(SelectionSettings.__dataclass_fields__),
}
_TOP_LEVEL = ("seed",)


@dataclass(frozen=True)
class RunConfig:
    """Everything an optimization run needs.

    Attributes:
        problem: The design problem (target, workspace, material, weights, scales, constraints, bounds).
        ga: GA settings.
        polish: IPOPT settings.
        scan: Weight-scan settings.
        selection: Selection-rule settings.
        seed: Base seed (non-negative integer).
    """

    problem: Problem = field(default_factory=Problem)
    ga: GASettings = field(default_factory=GASettings)
    polish: PolishSettings = field(default_factory=PolishSettings)
    scan: ScanSettings = field(default_factory=ScanSettings)
    selection: SelectionSettings = field(default_factory=SelectionSettings)
    seed: int = 0

    def __post_init__(self):
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(f"seed must be a non-negative integer, got {self.seed!r}", key="seed", value=self.seed)

    def replace(self, **changes) -> RunConfig:
        """A copy with some fields changed."""
        return replace(self, **changes)

    def to_dict(self) -> dict:
        """JSON-ready description."""
        return {
            "problem": self.problem.to_dict(),
            "ga": self.ga.to_dict(),
            "polish": self.polish.to_dict(),
            "scan": self.scan.to_dict(),
            "selection": self.selection.to_dict(),
            "seed": self.seed,
        }


def _number(key, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{key} must be a finite number, got {value!r}", key=key, value=value)
    return value


def _table(data: Mapping, name: str) -> dict:
    table = data.get(name, {})
    if not isinstance(table, Mapping):
        raise ConfigError(f"[{name}] must be a table, got {type(table).__name__}", key=name, value=table)
    unknown = sorted(set(table) - set(TABLES[name]))
    if unknown:
        raise ConfigError(
            f"Unknown key '{name}.{unknown[0]}' in the configuration; [{name}] accepts: {', '.join(TABLES[name])}",
            key=f"{name}.{unknown[0]}",
            value=table[unknown[0]],
        )
    return dict(table)


def _build(key: str, cls, values: dict):
    """``cls(**values)``, with errors other than ConfigError reported against ``key``."""
    try:
        return cls(**values)
    except ConfigError:
        raise
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"[{key}]: {exc}", key=key, value=values) from exc


def parse_numbers(text: str, count: int, key: str) -> tuple[float, ...]:
    """``count`` comma-separated numbers, e.g. ``"0.9,0,0.1"``; ConfigError naming ``key`` otherwise."""
    parts = [p.strip() for p in str(text).split(",")]
    if len(parts) != count:
        raise ConfigError(f"{key} takes {count} comma-separated numbers, got {text!r}", key=key, value=text)
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise ConfigError(f"{key} takes {count} comma-separated numbers, got {text!r}", key=key, value=text) from None
    for value in values:
        _number(key, value)
    return values


def parse_weights(value) -> Weights:
    """Weights from a table {torque, inertia, mass}, an array [w_T, w_I, w_M] or the text ``"w_T,w_I,w_M"``."""
    if isinstance(value, str):
        return Weights.from_sequence(parse_numbers(value, 3, "weights"))
    if isinstance(value, Mapping):
        table = _table({"weights": value}, "weights")
        for key, item in table.items():
            _number(f"weights.{key}", item)
        return Weights(**table)
    if isinstance(value, (list, tuple)):
        for item in value:
            _number("weights", item)
        return Weights.from_sequence(value)
    raise ConfigError(
        f"weights must be a table or an array of three numbers, got {value!r}", key="weights", value=value
    )


def _bounds(table: dict) -> Bounds:
    for name, pair in table.items():
        if not isinstance(pair, (list, tuple)) or len(pair) != 2:
            raise ConfigError(f"bounds.{name} must be [lower, upper], got {pair!r}", key=f"bounds.{name}", value=pair)
        for item in pair:
            _number(f"bounds.{name}", item)
    try:
        return Bounds.from_mapping(table)
    except DesignError as exc:
        raise ConfigError(f"bounds.{exc.parameter}: {exc}", key=f"bounds.{exc.parameter}", value=exc.value) from exc


def _target(data: Mapping) -> Target:
    target, stiffness = _table(data, "target"), _table(data, "stiffness_range")
    if target and stiffness:
        raise ConfigError("Give either [target] or [stiffness_range], not both", key="stiffness_range", value=stiffness)
    if stiffness:
        missing = [k for k in TABLES["stiffness_range"] if k not in stiffness]
        if missing:
            raise ConfigError(
                f"stiffness_range.{missing[0]} is missing; [stiffness_range] needs "
                f"{', '.join(TABLES['stiffness_range'])}",
                key=f"stiffness_range.{missing[0]}",
            )
        return Target.from_stiffness_range(**stiffness)
    preset = target.pop("preset", None)
    base = get_target_preset(preset) if preset is not None else Target()
    for key, value in target.items():
        _number(f"target.{key}", value)
    return Target(**{"a1": base.a1, "a2": base.a2, **target})


def config_from_dict(data: Mapping, base: RunConfig | None = None) -> RunConfig:
    """A :class:`RunConfig` from parsed TOML; keys not given keep ``base`` (default: the paper's run).

    Raises:
        ConfigError: Unknown table or key, wrong type, value out of range, or a target that vanishes on
            the workspace; the message names the key.
    """
    base = RunConfig() if base is None else base
    if not isinstance(data, Mapping):
        raise ConfigError(f"The configuration must be a table, got {type(data).__name__}", key="", value=data)
    unknown = sorted(set(data) - set(TABLES) - set(_TOP_LEVEL))
    if unknown:
        raise ConfigError(
            f"Unknown key '{unknown[0]}' in the configuration; known tables: {', '.join(TABLES)}; "
            f"known keys: {', '.join(_TOP_LEVEL)}",
            key=unknown[0],
            value=data[unknown[0]],
        )
    b = base.problem
    weights = parse_weights(data["weights"]) if "weights" in data else b.weights
    target = _target(data) if ("target" in data or "stiffness_range" in data) else b.target
    workspace = _build("workspace", Workspace, {**_as(b.workspace), **_table(data, "workspace")})
    material = _build("material", Material, {**_as(b.material), **_table(data, "material")})
    scales = _build("scales", Scales, {**_as(b.scales), **_table(data, "scales")})
    constraints = _build("constraints", Constraints, {**_as(b.constraints), **_table(data, "constraints")})
    penalty = _build("penalty", Penalty, {**_as(b.penalty), **_table(data, "penalty")})
    bounds = _bounds(_table(data, "bounds")) if "bounds" in data else b.bounds
    problem = Problem(
        target=target,
        workspace=workspace,
        material=material,
        weights=weights,
        scales=scales,
        constraints=constraints,
        penalty=penalty,
        bounds=bounds,
    )
    ga = _build("ga", GASettings, {**base.ga.to_dict(), **_table(data, "ga")})
    polish = _build("polish", PolishSettings, {**base.polish.to_dict(), **_table(data, "polish")})
    scan = _build("scan", ScanSettings, {**base.scan.to_dict(), **_table(data, "scan")})
    selection = _build("selection", SelectionSettings, {**base.selection.to_dict(), **_table(data, "selection")})
    return RunConfig(
        problem=problem, ga=ga, polish=polish, scan=scan, selection=selection, seed=data.get("seed", base.seed)
    )


def _as(obj) -> dict:
    return {name: getattr(obj, name) for name in obj.__dataclass_fields__}


def load_config(path: str | os.PathLike, base: RunConfig | None = None) -> RunConfig:
    """Read a TOML run configuration (see :func:`config_from_dict`).

    Raises:
        ConfigError: Missing/unreadable file, invalid TOML, or an invalid configuration.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(
            f"Cannot read the configuration file '{path}': {exc.strerror or exc}", key="config", value=str(path)
        ) from exc
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"'{path}' is not valid TOML: {exc}", key="config", value=str(path)) from exc
    try:
        return config_from_dict(data, base)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}", key=exc.key, value=exc.value) from exc
