"""Config sweeps for the bench: ``--sweep planner.gamma_m=0.2,0.3,0.4``.

A sweep names one config key by its dotted path (``section.key``, or deeper for nested
sections such as ``world.wind.direction``) and the values it takes. Each value is read
as a TOML value (``0.2``, ``3``, ``true``, ``"text"``), and a bare word that is not one
is taken as a string (``world.model=builtin,filament``); arrays and tables cannot be
swept. Several sweeps make their
cartesian product, in the order given; a sweep point is a tuple of ``(key, value)``
pairs, hashable, so it can be part of a bench trial.

Every point is applied to the config and validated before any mission flies: an unknown
key or a value the config rejects is a ConfigError naming the key.
"""

from __future__ import annotations

import itertools
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from pydantic import ValidationError

from companion.config import Config
from companion.errors import ConfigError

SweepPoint = tuple[tuple[str, Any], ...]  # ((dotted key, value), ...); () when no sweep


@dataclass(frozen=True)
class Sweep:
    """One swept key and its values, in the order given."""

    key: str
    values: tuple[Any, ...]


def _value(text: str) -> Any:
    """A TOML value (number, bool, quoted string, array), or the bare text as a string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_sweep(spec: str) -> Sweep:
    """``"planner.gamma_m=0.2,0.3"`` -> Sweep("planner.gamma_m", (0.2, 0.3))."""
    key, sep, values_text = spec.partition("=")
    key = key.strip()
    if not sep or not key or "." not in key:
        raise ConfigError(
            f"--sweep {spec!r}: expected section.key=v1,v2,... (e.g. planner.gamma_m=0.2,0.3)"
        )
    texts = [v.strip() for v in values_text.split(",")]
    if not all(texts):
        raise ConfigError(f"--sweep {spec!r}: expected a comma-separated list of values")
    values = tuple(_value(t) for t in texts)
    if any(isinstance(v, list | dict) for v in values):
        raise ConfigError(f"--sweep {spec!r}: only single values (numbers, words) can be swept")
    if len(set(map(repr, values))) != len(values):
        raise ConfigError(f"--sweep {spec!r}: a value is given twice")
    return Sweep(key, values)


def sweep_points(sweeps: Sequence[Sweep]) -> list[SweepPoint]:
    """The cartesian product of the sweeps, the first sweep varying slowest; ``[()]``
    without any."""
    keys = [s.key for s in sweeps]
    if len(set(keys)) != len(keys):
        raise ConfigError("--sweep: a key is swept twice")
    return [
        tuple(zip(keys, combo, strict=True))
        for combo in itertools.product(*(s.values for s in sweeps))
    ]


def apply_point(cfg: Config, point: SweepPoint) -> Config:
    """The config with the point's values set, validated again (ConfigError naming the
    key when it is unknown or its value is rejected)."""
    if not point:
        return cfg
    data = cfg.model_dump()
    for key, value in point:
        *sections, leaf = key.split(".")
        node: Any = data
        for name in sections:
            if not isinstance(node, dict) or not isinstance(node.get(name), dict):
                raise ConfigError(f"--sweep {key}: no config section {name!r}")
            node = node[name]
        if leaf not in node:
            raise ConfigError(f"--sweep {key}: unknown key {leaf!r}")
        node[leaf] = value
    try:
        return Config.model_validate(data)
    except ValidationError as exc:
        problems = "; ".join(
            f"{'.'.join(str(p) for p in err['loc']) or 'config'}: {err['msg']}"
            for err in exc.errors()
        )
        shown = ", ".join(f"{k}={v!r}" for k, v in point)
        raise ConfigError(f"--sweep {shown}: {problems}") from exc


def point_record(point: SweepPoint) -> dict[str, Any]:
    """The point as a JSON object: ``{"planner.gamma_m": 0.2}``."""
    return dict(point)


def point_label(point: SweepPoint) -> str:
    """``"planner.gamma_m=0.2 estimator.x=1"`` (empty without a sweep)."""
    return " ".join(f"{k}={v}" for k, v in point)
