"""YAML configuration: spacecraft, orbits and tasks, validated with errors that name the file,
the key and the allowed range.

A configuration is a tree of three sections, each given by name (``configs/<section>s/<name>
.yaml``), by path, or as a dict, then deep-merged with overrides:

    spacecraft: 3U              # configs/spacecraft/3U.yaml
    orbit: leo_500              # configs/orbits/leo_500.yaml
    task: {...}                 # defaults of the task (configs/tasks/<task>.yaml) + overrides

Sub-sections that configure a component (magnetorquers, reaction_wheels, sensors.*) become the
component's validated config dataclass; an unknown key or a bad value raises
:class:`ConfigError` (a ``ValueError``) reading ``<file>: <key.path>: <reason>``.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ._checks import interval_text, outside
from ._layout import config_dir
from .sensors import (
    CoarseSunConfig,
    FineSunConfig,
    GyroConfig,
    MagnetometerConfig,
    StarTrackerConfig,
)

#: the default configurations (``<section>s/<name>.yaml``, ``hyperparams/<algo>.yaml``): the
#: installed package data, or configs/ of the source checkout (:func:`_layout.config_dir`)
CONFIG_DIR = config_dir()

SENSOR_CONFIGS: dict[str, type] = {
    "magnetometer": MagnetometerConfig,
    "gyro": GyroConfig,
    "star_tracker": StarTrackerConfig,
    "fine_sun": FineSunConfig,
    "coarse_sun": CoarseSunConfig,
}


SECTION_DIRS = {"spacecraft": "spacecraft", "orbit": "orbits", "task": "tasks"}


class ConfigError(ValueError):
    """An invalid configuration value; the message names the source, the key and the rule."""


def _source(origin: Any) -> str:
    return str(origin) if origin is not None else "<kwargs>"


def load_section(kind: str, spec: Any) -> tuple[dict, str]:
    """A section as (dict, source name) from a name, a path or a dict (deep-copied)."""
    if isinstance(spec, dict):
        return copy.deepcopy(spec), "<kwargs>"
    if not isinstance(spec, (str, Path)):
        raise ConfigError(f"<kwargs>: {kind}: expected a name, a path or a dict, got "
                          f"{type(spec).__name__}")
    path = Path(spec)
    folder = CONFIG_DIR / SECTION_DIRS.get(kind, f"{kind}s")
    if path.suffix not in (".yaml", ".yml"):
        path = folder / f"{spec}.yaml"
    if not path.is_file():
        known = sorted(p.stem for p in folder.glob("*.yaml"))
        where = "" if known else f" (no default configurations in {folder})"
        raise ConfigError(f"{path}: {kind} configuration not found; known names: {known}{where}")
    with open(path) as f:
        try:
            data = yaml.safe_load(f) or {}
        except yaml.YAMLError as e:
            raise ConfigError(f"{path}: not valid YAML: {e}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: top level must be a mapping of keys")
    return data, str(path)


def deep_merge(base: dict, override: dict | None) -> dict:
    """A copy of base with override merged in (dicts recursively, everything else replaced).

    A mapping merged onto a list of mappings (several star-tracker heads) is merged into every
    element; a list replaces a list."""
    out = copy.deepcopy(base)
    for k, v in (override or {}).items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_merge(out[k], v)
        elif (isinstance(v, dict) and isinstance(out.get(k), list) and out[k]
              and all(isinstance(e, dict) for e in out[k])):
            out[k] = [deep_merge(e, v) for e in out[k]]
        else:
            out[k] = copy.deepcopy(v)
    return out


class Section:
    """Typed access to one mapping with errors naming source and key; tracks unused keys."""

    def __init__(self, data: dict, source: str, prefix: str):
        if not isinstance(data, dict):
            raise ConfigError(f"{source}: {prefix}: expected a mapping, got {data!r}")
        self.data, self.source, self.prefix = data, source, prefix
        self.used: set[str] = set()

    def key(self, name: str) -> str:
        return f"{self.prefix}.{name}" if self.prefix else name

    def error(self, name: str, msg: str) -> ConfigError:
        return ConfigError(f"{self.source}: {self.key(name)}: {msg}")

    def has(self, name: str) -> bool:
        return name in self.data

    def raw(self, name: str, default: Any = None) -> Any:
        self.used.add(name)
        return self.data.get(name, default)

    def number(self, name: str, default: float | None = None, lo: float = -math.inf,
               hi: float = math.inf, lo_open: bool = False, hi_open: bool = False,
               integer: bool = False) -> float:
        """A finite number in the stated range (None default: the key is required)."""
        if name not in self.data and default is None:
            raise self.error(name, "required key is missing")
        v = self.raw(name, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.error(name, f"expected a number, got {v!r}")
        try:
            v = float(v)
        except OverflowError:  # an integer beyond the float range
            v = math.inf if v > 0 else -math.inf
        if not math.isfinite(v) and not (math.isinf(v) and hi == math.inf and not hi_open
                                         and v > 0):
            raise self.error(name, f"must be finite, got {v}")
        if outside(v, lo, hi, lo_open, hi_open) or (integer and v != int(v)):
            rng = interval_text(lo, hi, lo_open, hi_open)
            kind = "an integer" if integer else "a number"
            raise self.error(name, f"= {v:g} is outside the allowed range: {kind} in {rng}")
        return int(v) if integer else v

    def vector(self, name: str, size: int, default: Any = None) -> np.ndarray:
        v = self.raw(name, default)
        try:
            a = np.asarray(v, dtype=np.float64)
        except (TypeError, ValueError, OverflowError):
            raise self.error(name, f"expected {size} numbers, got {v!r}") from None
        if a.shape != (size,) or not np.all(np.isfinite(a)):
            raise self.error(name, f"expected {size} finite numbers, got {v!r}")
        return a

    def choice(self, name: str, allowed: list[str] | dict, default: str) -> str:
        v = self.raw(name, default)
        if not isinstance(v, str) or v not in allowed:
            raise self.error(name, f"= {v!r} is not one of {sorted(allowed)}")
        return v

    def flag(self, name: str, default: bool) -> bool:
        v = self.raw(name, default)
        if not isinstance(v, bool):
            raise self.error(name, f"expected true or false, got {v!r}")
        return v

    def sub(self, name: str, default: dict | None = None) -> Section:
        self.used.add(name)
        return Section(self.data.get(name, {} if default is None else default), self.source,
                       self.key(name))

    def finish(self) -> None:
        """Raise on keys nobody read (typos)."""
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            raise ConfigError(f"{self.source}: {self.prefix or '<top>'}: unknown key(s) "
                              f"{unknown}; allowed: {sorted(self.used)}")


def component(section: Section, cls: type) -> Any:
    """Build a validated component dataclass from a section; errors name file and key."""
    allowed = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(section.data) - allowed)
    if unknown:
        raise ConfigError(f"{section.source}: {section.prefix}: unknown key(s) {unknown}; "
                          f"allowed: {sorted(allowed)}")
    try:
        return cls(**section.data)
    except (TypeError, ValueError, OverflowError) as e:
        raise ConfigError(f"{section.source}: {section.prefix}: {e}") from None


def inertia_matrix(section: Section, name: str) -> np.ndarray:
    """A physical inertia tensor: 3 principal values or a 3x3 symmetric matrix, positive
    definite, principal moments obeying the triangle inequality (I1 + I2 >= I3)."""
    raw = section.raw(name)
    try:
        v = np.asarray(raw, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise section.error(name, f"expected 3 principal moments or a 3x3 matrix [kg m^2], got "
                                  f"{raw!r}") from None
    if v.shape == (3,):
        v = np.diag(v)
    if v.shape != (3, 3) or not np.all(np.isfinite(v)):
        raise section.error(name, "expected 3 principal moments or a 3x3 matrix [kg m^2]")
    if not np.allclose(v, v.T, rtol=0, atol=1e-12 * np.abs(v).max()):
        raise section.error(name, "inertia matrix must be symmetric")
    p = np.linalg.eigvalsh(v)
    if p[0] <= 0:
        raise section.error(name, f"inertia must be positive definite, principal moments {p}")
    if p[0] + p[1] < p[2] * (1 - 1e-9):
        raise section.error(name, f"principal moments {p} violate the triangle inequality "
                                  "I1 + I2 >= I3 (no physical body has them)")
    return v
