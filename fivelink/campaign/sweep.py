"""A sweep: climb settings given as lists, one climb per point of their product.

The keys are the fields of :class:`~fivelink.climb.ClimbConfig` (so a field added there
is a sweep key with no change here), a few aliases named as ``fivelink climb``'s flags
(``seeds``, ``preview``, ``staircase``), and the random staircase of ``fivelink climb
--random N --rise-max M --seed S``. Values are coerced to the field's declared type and
every point is checked by ``ClimbConfig.check``, so bad input fails before any climb.
"""

from __future__ import annotations

import itertools
import json
import math
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from ..climb.config import ClimbConfig
from ..errors import ConfigError

__all__ = [
    "Sweep",
    "SweepPoint",
    "ALIASES",
    "STAIRCASE_KEYS",
    "valid_keys",
    "random_rises",
    "read_sweep_file",
    "normalize_keys",
    "parse_assignments",
]

ALIASES = {"seeds": "seed", "preview": "preview_s", "staircase": "rises"}
"""sweep keys named as ``fivelink climb``'s flags -> the ClimbConfig field"""
STAIRCASE_KEYS = {"random": int, "rise_max": float}
"""keys of a random staircase: N steps [-], rises uniform in [-rise_max, rise_max] [m]"""
_FIELD_TYPES = typing.get_type_hints(ClimbConfig)
_FIELDS = tuple(f.name for f in fields(ClimbConfig))


def valid_keys() -> list[str]:
    """Every sweep key: the ClimbConfig fields, the staircase keys, the aliases."""
    return [*_FIELDS, *STAIRCASE_KEYS, *ALIASES]


def random_rises(steps: int, rise_max: float, seed: int) -> tuple[float, ...]:
    """The staircase of ``fivelink climb --random steps --rise-max rise_max --seed seed``
    [m]: rises drawn uniformly from [-rise_max, rise_max]."""
    rng = np.random.default_rng(seed)
    return tuple(float(r) for r in rng.uniform(-rise_max, rise_max, steps))


def _normal_key(key: str) -> str:
    name = str(key).strip().replace("-", "_")
    name = ALIASES.get(name, name)
    if name not in _FIELDS and name not in STAIRCASE_KEYS:
        raise ConfigError(f"unknown sweep key {key!r}; valid keys: {', '.join(valid_keys())}")
    return name


def _key_type(key: str):
    return STAIRCASE_KEYS.get(key) or _FIELD_TYPES[key]


def _is_none(value) -> bool:
    return value is None or (isinstance(value, str) and value.strip().lower() in ("none", "null"))


def _coerce(key: str, tp, value):
    """value as the type tp of sweep key `key`; ConfigError naming both."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        if _is_none(value) and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        return _coerce(key, inner[0], value) if len(inner) == 1 else value
    if origin is typing.Literal:
        if value not in args:
            raise ConfigError(f"sweep key {key}: {value!r}; valid are {list(args)}")
        return value
    if origin is tuple:
        items = value.split() if isinstance(value, str) else value
        if not isinstance(items, (list, tuple)):
            raise ConfigError(f"sweep key {key}: {value!r} is not a list of numbers")
        return tuple(_coerce(key, args[0], v) for v in items)
    if tp is bool:
        return _to_bool(key, value)
    if tp is int:
        return _to_int(key, value)
    if tp is float:
        return _to_float(key, value)
    if tp is str and not isinstance(value, str):
        raise ConfigError(f"sweep key {key}: {value!r} is not a string")
    return value


def _to_bool(key: str, value) -> bool:
    text = str(value).strip().lower()
    if isinstance(value, bool) or text in ("true", "false", "yes", "no"):
        return value if isinstance(value, bool) else text in ("true", "yes")
    raise ConfigError(f"sweep key {key}: {value!r}; valid are true, false")


def _to_int(key: str, value) -> int:
    if isinstance(value, int) and not isinstance(value, bool):
        return value
    try:
        return int(str(value).strip())
    except ValueError:
        raise ConfigError(f"sweep key {key}: {value!r} is not an integer") from None


def _to_float(key: str, value) -> float:
    try:
        number = float(value) if not isinstance(value, bool) else math.nan
    except (TypeError, ValueError):
        number = math.nan
    if not math.isfinite(number):
        raise ConfigError(f"sweep key {key}: {value!r} is not a finite number")
    return number


def _values(key: str, raw) -> tuple:
    """The values of one axis: a list, a scalar (one value), "A:B" for an integer key
    (the half-open range), "v1,v2" from the command line."""
    tp = _key_type(key)
    if isinstance(raw, str) and tp is int and ":" in raw:
        start, _, stop = raw.partition(":")
        raw = list(range(_to_int(key, start), _to_int(key, stop)))
    elif isinstance(raw, str):
        raw = [v for v in raw.split(",") if v.strip()] if "," in raw or not raw.strip() else [raw]
    elif typing.get_origin(tp) is tuple and isinstance(raw, (list, tuple)):
        if not raw or not isinstance(raw[0], (list, tuple, str)):
            raw = [raw]  # one staircase, not a list of them
    elif not isinstance(raw, (list, tuple)):
        raw = [raw]
    values = tuple(_coerce(key, tp, v) for v in raw)
    if not values:
        raise ConfigError(f"empty sweep: {key} has no values")
    return tuple(dict.fromkeys(values))  # repeated values run once


@dataclass(frozen=True)
class SweepPoint:
    """One point of a sweep: its values and the climb they make."""

    values: dict
    """sweep key -> value at this point (the keys of the sweep, in its order)"""
    config: ClimbConfig


@dataclass(frozen=True)
class Sweep:
    """Axes of climb settings; :meth:`points` is their product."""

    axes: dict[str, tuple]
    """normalized key -> its values, in the order given"""

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> Sweep:
        """A sweep from keys and values (a sweep file's table, the command line's
        options); ConfigError for an unknown key, a bad or missing value."""
        if not mapping:
            raise ConfigError(f"empty sweep: no keys given; valid keys: {', '.join(valid_keys())}")
        axes: dict[str, tuple] = {}
        for key, raw in mapping.items():
            name = _normal_key(key)
            if name in axes:
                raise ConfigError(f"sweep key {key!r} given twice (as {name})")
            axes[name] = _values(name, raw)
        if "random" in axes and "rises" in axes:
            raise ConfigError("sweep keys random and rises (staircase) exclude each other")
        if "rise_max" in axes and "random" not in axes:
            raise ConfigError("sweep key rise_max needs random (the number of random steps)")
        if "random" in axes and "rise_max" not in axes:
            raise ConfigError("sweep key random needs rise_max [m], the largest random rise")
        sweep = cls(axes)
        sweep.points()  # every point checked now
        return sweep

    @classmethod
    def load(cls, path: str | Path, overrides: Mapping[str, Any] | None = None) -> Sweep:
        """A sweep file (TOML or JSON, one table of keys), with `overrides` replacing
        the file's keys of the same name."""
        return cls.from_mapping({**read_sweep_file(path), **normalize_keys(overrides or {})})

    def points(self) -> list[SweepPoint]:
        """Every point of the product, the first axis slowest; each config checked."""
        out = []
        for combo in itertools.product(*self.axes.values()):
            values = dict(zip(self.axes, combo))
            out.append(SweepPoint(values, _config(values)))
        return out

    def spec(self) -> dict:
        """The axes as JSON (tuples as lists)."""
        return json.loads(json.dumps({k: list(v) for k, v in self.axes.items()}))

    def describe(self) -> str:
        """One line: each axis and its number of values."""
        parts = [f"{k}[{len(v)}]" if len(v) > 1 else f"{k}={v[0]!r}" for k, v in self.axes.items()]
        return " x ".join(parts)


def normalize_keys(mapping: Mapping[str, Any]) -> dict:
    """Keys normalized, so that an override meets the file's key of the same field."""
    return {_normal_key(k): v for k, v in mapping.items()}


def read_sweep_file(path: str | Path) -> dict:
    """The keys of a sweep file: TOML (``.toml``) or JSON (any other suffix), keys
    normalized; ConfigError for a missing or unreadable file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"sweep file '{path}': {exc.strerror or exc}") from None
    try:
        if path.suffix.lower() == ".toml":
            import tomllib

            data = tomllib.loads(text)
        else:
            data = json.loads(text)
    except ValueError as exc:  # tomllib.TOMLDecodeError and JSONDecodeError both are
        first = str(exc).splitlines()[0]
        raise ConfigError(f"sweep file '{path}' is not valid {_format(path)}: {first}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"sweep file '{path}' must hold one table of keys, got {type(data)}")
    return normalize_keys(data)


def _format(path: Path) -> str:
    return "TOML" if path.suffix.lower() == ".toml" else "JSON"


def _config(values: Mapping[str, Any]) -> ClimbConfig:
    """The climb of one sweep point, checked; ConfigError naming the point."""
    settings = {k: v for k, v in values.items() if k in _FIELDS}
    if "random" in values:
        if values["random"] < 1 or not values["rise_max"] > 0:
            raise ConfigError(
                f"random staircase: random={values['random']} must be >= 1 and "
                f"rise_max={values['rise_max']} > 0 [m]"
            )
        seed = values.get("seed", ClimbConfig.seed)
        settings["rises"] = random_rises(values["random"], values["rise_max"], seed)
        settings.setdefault("rise_bound", values["rise_max"])  # the stairs' known bound
    try:
        config = ClimbConfig(**settings)
        config.check()
    except (ConfigError, TypeError) as exc:
        point = ", ".join(f"{k}={v!r}" for k, v in values.items())
        raise ConfigError(f"sweep point {point}: {exc}") from None
    return config


def parse_assignments(items: Sequence[str]) -> dict:
    """``KEY=V1,V2`` strings (``--set``) as {KEY: "V1,V2"}; ConfigError for one
    without '='."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--set {item!r}: expected KEY=VALUES, e.g. replan=true,false")
        out[key.strip()] = value
    return out
