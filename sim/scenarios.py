"""Scenarios as data: where the source is, where the UAV starts, the mean wind, the seed.

The paper's three experiments (section 6.2, arena frame x = paper's X, y = paper's Z):

| name | source (m) | wind (default kind, mean speed) |
| --- | --- | --- |
| exp1 | (1.8, 1.8) | gusty, 0.05 m/s |
| exp2 | (1.8, 0.2) | gusty, 0.05 m/s |
| exp3 | (0.5, 1.7) | variant, 0.08 m/s ("the winds effects were increased") |
| random | uniform in the arena, 5 % of its side from its edges (seeded) | gusty, 0.05 m/s |

The mean wind's direction comes from ``[world.wind] direction`` (or ``make_scenario``'s
``direction``):

- ``"towards-start"`` (the default): from the source towards the arena's middle, so the
  plume crosses the arena and the first leg meets it (the paper: "a simulated polluted
  environment with high advection"): the easy case. The name is the paper's set-up, whose
  start is the middle; the direction aims at the middle even when the config's start
  is elsewhere.
- ``"random"``: uniform in [0, 360) deg, drawn from the seed on a stream of its own, so
  the random scenario's source is the same in both modes: what a user meets.

``[world.wind] direction_deg``, when set, wins over both (the record's mode is then
``"fixed"``). The start is the config's (paper: (1.0, 1.0) m). ``[world.wind]`` kind and
speed_mps, when set, override the scenario's own.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from companion.config import Config
from companion.errors import ConfigError

SCENARIO_NAMES = ("exp1", "exp2", "exp3", "random")
WIND_KINDS = ("constant", "gusty", "variant")
DIRECTION_MODES = ("towards-start", "random")
# [world] model values (sim/world.py build_world) besides any "package.module:factory"
WORLD_NAMES = ("builtin", "filament")
_FACTORY = re.compile(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)*:[A-Za-z_]\w*(\.[A-Za-z_]\w*)*")

RANDOM_SOURCE_MARGIN_M = 0.1  # the Qball's 2 m arena: 5 % of its side
# The random source keeps this share of the arena's shorter side from its edges, so it
# scales with the arena: 0.1 m in the Qball's, 1.5 m in config/field.toml's 30 m field,
# where a fixed 0.1 m put sources outside the 1 m geofence margin the UAV may fly in.
RANDOM_SOURCE_MARGIN_FRACTION = 0.05


def random_source_margin_m(bounds: tuple[float, float, float, float]) -> float:
    """The random scenario's source margin for an arena (x_min, x_max, y_min, y_max)."""
    x_min, x_max, y_min, y_max = bounds
    return RANDOM_SOURCE_MARGIN_FRACTION * min(x_max - x_min, y_max - y_min)


# name -> (source x, source y, own wind kind, own mean wind speed m/s)
_NAMED = {
    "exp1": (1.8, 1.8, "gusty", 0.05),
    "exp2": (1.8, 0.2, "gusty", 0.05),
    "exp3": (0.5, 1.7, "variant", 0.08),
}
_RANDOM_WIND = ("gusty", 0.05)
_DIRECTION_STREAM = 0xD1F  # the random direction's SeedSequence key (the source's: 0x5CE)


@dataclass(frozen=True)
class Scenario:
    """One mission's world: truth the seeker does not see, plus the seed for everything."""

    name: str
    source_x_m: float
    source_y_m: float
    start_x_m: float
    start_y_m: float
    wind_kind: str
    wind_speed_mps: float
    wind_direction_deg: float  # direction the wind blows TOWARDS, from +x counter-clockwise
    seed: int
    # where the direction came from: "towards-start" / "random" (DIRECTION_MODES) or
    # "fixed" ([world.wind] direction_deg, or a Scenario built by hand)
    wind_direction_mode: str = "fixed"

    @property
    def source_xy(self) -> tuple[float, float]:
        return (self.source_x_m, self.source_y_m)

    @property
    def start_xy(self) -> tuple[float, float]:
        return (self.start_x_m, self.start_y_m)

    def to_record(self) -> dict[str, Any]:
        """The scenario as the flight log's ``config`` record carries it (JSON-able)."""
        return {
            "name": self.name,
            "source": {"x": self.source_x_m, "y": self.source_y_m},
            "start": {"x": self.start_x_m, "y": self.start_y_m},
            "wind_kind": self.wind_kind,
            "wind_speed_mps": self.wind_speed_mps,
            "wind_direction_deg": self.wind_direction_deg,
            "wind_direction_mode": self.wind_direction_mode,
            "seed": self.seed,
        }


def is_world_model(name: str) -> bool:
    """A ``[world] model`` value: one of WORLD_NAMES or ``"package.module:factory"``.

    Only the spelling is checked; sim.world.build_world says whether the world exists.
    """
    return name in WORLD_NAMES or _FACTORY.fullmatch(name) is not None


def direction_towards_deg(
    frm: tuple[float, float], to: tuple[float, float], rng: np.random.Generator | None = None
) -> float:
    """Direction (deg, from +x counter-clockwise) from one point towards another.

    When the points coincide the direction is drawn uniformly from rng (0 without one).
    """
    dx, dy = to[0] - frm[0], to[1] - frm[1]
    if math.hypot(dx, dy) < 1e-9:
        return float(rng.uniform(0.0, 360.0)) if rng is not None else 0.0
    return math.degrees(math.atan2(dy, dx))


def random_direction_deg(seed: int) -> float:
    """The ``"random"`` mode's direction for a seed: uniform in [0, 360) deg, drawn from a
    stream of its own (not the one the random scenario's source comes from)."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, _DIRECTION_STREAM]))
    return float(rng.uniform(0.0, 360.0))


def make_scenario(
    cfg: Config,
    name: str | None = None,
    seed: int | None = None,
    wind: str | None = None,
    direction: str | None = None,
) -> Scenario:
    """The named scenario; name, seed, wind kind and direction mode default to
    cfg.scenario / cfg.world.wind (``[world.wind] direction_deg``, when set, wins over
    the direction mode).

    Raises ConfigError for an unknown name, wind kind or direction mode, or an arena too
    small for the random scenario's margin.
    """
    name = cfg.scenario.name if name is None else name
    seed = cfg.scenario.seed if seed is None else seed
    if name not in SCENARIO_NAMES:
        expected = ", ".join(SCENARIO_NAMES)
        raise ConfigError(f"scenario.name: unknown scenario {name!r} (expected one of {expected})")
    if seed < 0:
        raise ConfigError(f"scenario.seed: must be >= 0 (got {seed})")
    x_min, x_max, y_min, y_max = cfg.arena.bounds
    middle = (0.5 * (x_min + x_max), 0.5 * (y_min + y_max))
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5CE]))
    if name == "random":
        m = random_source_margin_m(cfg.arena.bounds)
        if x_max - x_min <= 2 * m or y_max - y_min <= 2 * m:
            raise ConfigError("arena: too small for the random scenario's source margin")
        source = (
            float(rng.uniform(x_min + m, x_max - m)),
            float(rng.uniform(y_min + m, y_max - m)),
        )
        own_kind, own_speed = _RANDOM_WIND
    else:
        sx, sy, own_kind, own_speed = _NAMED[name]
        source = (sx, sy)
    # towards-start draws from rng only when the source sits on the middle (as it always
    # did); random draws from a stream of its own, so the source never depends on the mode
    towards = direction_towards_deg(source, middle, rng)
    wcfg = cfg.world.wind
    kind = wind if wind is not None else (wcfg.kind if wcfg.kind is not None else own_kind)
    if kind not in WIND_KINDS:
        raise ConfigError(
            f"world.wind.kind: unknown wind {kind!r} (expected one of {', '.join(WIND_KINDS)})"
        )
    mode = wcfg.direction if direction is None else direction
    if mode not in DIRECTION_MODES:
        raise ConfigError(
            f"world.wind.direction: unknown direction {mode!r}"
            f" (expected one of {', '.join(DIRECTION_MODES)})"
        )
    if wcfg.direction_deg is not None:
        mode, wind_direction = "fixed", float(wcfg.direction_deg)
    elif mode == "random":
        wind_direction = random_direction_deg(seed)
    else:
        wind_direction = towards
    return Scenario(
        name=name,
        source_x_m=source[0],
        source_y_m=source[1],
        start_x_m=cfg.arena.start_x_m,
        start_y_m=cfg.arena.start_y_m,
        wind_kind=kind,
        wind_speed_mps=own_speed if wcfg.speed_mps is None else wcfg.speed_mps,
        wind_direction_deg=wind_direction,
        seed=seed,
        wind_direction_mode=mode,
    )
