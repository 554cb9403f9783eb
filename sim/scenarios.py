"""Scenarios as data: where the source is, where the UAV starts, the mean wind, the seed.

The paper's three experiments (section 6.2, arena frame x = paper's X, y = paper's Z):

| name | source (m) | wind (default kind, mean speed) |
| --- | --- | --- |
| exp1 | (1.8, 1.8) | gusty, 0.05 m/s |
| exp2 | (1.8, 0.2) | gusty, 0.05 m/s |
| exp3 | (0.5, 1.7) | variant, 0.08 m/s ("the winds effects were increased") |
| random | uniform in the arena, 0.1 m from its edges (drawn from the seed) | gusty, 0.05 m/s |

Every scenario's mean wind blows from the source towards the arena's middle, so the
plume crosses the arena (the paper: "a simulated polluted environment with high
advection"). The start is the config's (paper: (1.0, 1.0) m). ``[world.wind]`` kind,
speed_mps and direction_deg, when set, override the scenario's own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from companion.config import Config
from companion.errors import ConfigError

SCENARIO_NAMES = ("exp1", "exp2", "exp3", "random")
WIND_KINDS = ("constant", "gusty", "variant")

RANDOM_SOURCE_MARGIN_M = 0.1

# name -> (source x, source y, own wind kind, own mean wind speed m/s)
_NAMED = {
    "exp1": (1.8, 1.8, "gusty", 0.05),
    "exp2": (1.8, 0.2, "gusty", 0.05),
    "exp3": (0.5, 1.7, "variant", 0.08),
}
_RANDOM_WIND = ("gusty", 0.05)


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
            "seed": self.seed,
        }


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


def make_scenario(
    cfg: Config, name: str | None = None, seed: int | None = None, wind: str | None = None
) -> Scenario:
    """The named scenario; name, seed and wind kind default to cfg.scenario / cfg.world.wind.

    Raises ConfigError for an unknown name or wind kind, or an arena too small for the
    random scenario's margin.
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
        m = RANDOM_SOURCE_MARGIN_M
        if x_max - x_min <= 2 * m or y_max - y_min <= 2 * m:
            raise ConfigError("arena: too small for the random scenario's 0.1 m source margin")
        source = (
            float(rng.uniform(x_min + m, x_max - m)),
            float(rng.uniform(y_min + m, y_max - m)),
        )
        own_kind, own_speed = _RANDOM_WIND
    else:
        sx, sy, own_kind, own_speed = _NAMED[name]
        source = (sx, sy)
    direction = direction_towards_deg(source, middle, rng)
    wcfg = cfg.world.wind
    kind = wind if wind is not None else (wcfg.kind if wcfg.kind is not None else own_kind)
    if kind not in WIND_KINDS:
        raise ConfigError(
            f"world.wind.kind: unknown wind {kind!r} (expected one of {', '.join(WIND_KINDS)})"
        )
    return Scenario(
        name=name,
        source_x_m=source[0],
        source_y_m=source[1],
        start_x_m=cfg.arena.start_x_m,
        start_y_m=cfg.arena.start_y_m,
        wind_kind=kind,
        wind_speed_mps=own_speed if wcfg.speed_mps is None else wcfg.speed_mps,
        wind_direction_deg=direction if wcfg.direction_deg is None else wcfg.direction_deg,
        seed=seed,
    )
