"""Scenarios (sim/scenarios.py): the paper's experiments and seeded random ones."""

from __future__ import annotations

import math

import pytest

from companion.config import Config, default_config_path, load_config
from companion.errors import ConfigError
from sim.scenarios import SCENARIO_NAMES, WIND_KINDS, make_scenario

QBALL = load_config(default_config_path())


def _passes_middle(
    source: tuple[float, float], direction_deg: float, middle: tuple[float, float]
) -> float:
    """Distance from the middle to the downwind ray from the source."""
    th = math.radians(direction_deg)
    dx, dy = middle[0] - source[0], middle[1] - source[1]
    along = dx * math.cos(th) + dy * math.sin(th)
    across = -dx * math.sin(th) + dy * math.cos(th)
    return abs(across) if along > 0 else math.inf


@pytest.mark.parametrize(
    ("name", "source"), [("exp1", (1.8, 1.8)), ("exp2", (1.8, 0.2)), ("exp3", (0.5, 1.7))]
)
def test_paper_experiments_put_the_source_where_the_paper_did(
    name: str, source: tuple[float, float]
) -> None:
    s = make_scenario(QBALL, name)
    assert s.source_xy == pytest.approx(source)
    assert s.start_xy == (1.0, 1.0)
    assert _passes_middle(s.source_xy, s.wind_direction_deg, (1.0, 1.0)) < 1e-9
    assert s.wind_kind in WIND_KINDS


def test_exp3_has_the_stronger_more_variant_wind() -> None:
    exp1, exp3 = make_scenario(QBALL, "exp1"), make_scenario(QBALL, "exp3")
    assert exp3.wind_speed_mps > exp1.wind_speed_mps
    assert exp3.wind_kind == "variant"


def test_random_sources_lie_inside_the_margin_and_the_wind_crosses_the_middle() -> None:
    sources = set()
    for seed in range(200):
        s = make_scenario(QBALL, "random", seed=seed)
        assert 0.1 <= s.source_x_m <= 1.9 and 0.1 <= s.source_y_m <= 1.9
        assert _passes_middle(s.source_xy, s.wind_direction_deg, (1.0, 1.0)) < 1e-9
        sources.add(s.source_xy)
    assert len(sources) == 200
    xs = [x for x, _ in sources]
    assert min(xs) < 0.3 and max(xs) > 1.7  # spread over the arena, not clustered


def test_a_scenario_is_the_same_for_the_same_seed() -> None:
    assert make_scenario(QBALL, "random", seed=5) == make_scenario(QBALL, "random", seed=5)
    assert make_scenario(QBALL, "random", seed=5) != make_scenario(QBALL, "random", seed=6)


def test_defaults_come_from_the_config_and_the_world_wind_overrides_the_scenario() -> None:
    cfg = Config().with_overrides(scenario={"name": "exp2", "seed": 9})
    s = make_scenario(cfg)
    assert (s.name, s.seed) == ("exp2", 9)
    cfg = cfg.with_overrides(
        world={"wind": {"kind": "constant", "speed_mps": 0.2, "direction_deg": 10.0}}
    )
    s = make_scenario(cfg)
    assert (s.wind_kind, s.wind_speed_mps, s.wind_direction_deg) == ("constant", 0.2, 10.0)
    assert make_scenario(cfg, wind="variant").wind_kind == "variant"


def test_unknown_names_and_winds_are_config_errors() -> None:
    with pytest.raises(ConfigError, match=r"scenario\.name"):
        make_scenario(QBALL, "exp9")
    with pytest.raises(ConfigError, match=r"world\.wind\.kind"):
        make_scenario(QBALL, "exp1", wind="breezy")
    assert set(SCENARIO_NAMES) == {"exp1", "exp2", "exp3", "random"}
