"""Scenarios (sim/scenarios.py): the paper's experiments and seeded random ones."""

from __future__ import annotations

import math

import pytest

from companion.config import Config, default_config_path, load_config, parse_config
from companion.errors import ConfigError
from sim.scenarios import DIRECTION_MODES, SCENARIO_NAMES, WIND_KINDS, make_scenario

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


# Today's random sources (seeds 0, 1, 7, 123), pinned: a new direction mode must not move them.
RANDOM_SOURCES = {
    0: (1.3731423359140214, 1.5671750786635017),
    1: (1.3477217021069807, 0.574728777632917),
    7: (1.4297461698703808, 1.6587015918710102),
    123: (1.6091425623669267, 0.14403761777087917),
}


def _towards_middle_deg(source: tuple[float, float]) -> float:
    """The geometry: from the source towards the arena's middle (1, 1), deg from +x."""
    return math.degrees(math.atan2(1.0 - source[1], 1.0 - source[0]))


def _with_wind(**wind: object) -> Config:
    return QBALL.with_overrides(world={"wind": {**QBALL.world.wind.model_dump(), **wind}})


@pytest.mark.parametrize("seed", [0, 1, 7, 123])
@pytest.mark.parametrize(
    ("name", "expected_deg"),
    [("exp1", -135.0), ("exp2", 135.0), ("exp3", math.degrees(math.atan2(-0.7, 0.5)))],
)
def test_towards_start_is_todays_direction_for_the_paper_experiments(
    name: str, expected_deg: float, seed: int
) -> None:
    assert QBALL.world.wind.direction == "towards-start"  # the shipped default
    for s in (
        make_scenario(QBALL, name, seed),
        make_scenario(QBALL, name, seed, None, "towards-start"),
    ):
        assert s.wind_direction_deg == pytest.approx(expected_deg, abs=1e-12)
        assert s.wind_direction_mode == "towards-start"


@pytest.mark.parametrize("seed", sorted(RANDOM_SOURCES))
def test_towards_start_is_todays_random_scenario_and_random_keeps_its_source(seed: int) -> None:
    source = RANDOM_SOURCES[seed]
    today = make_scenario(QBALL, "random", seed)
    assert today.source_xy == source
    assert today.wind_direction_deg == pytest.approx(_towards_middle_deg(source), abs=1e-12)
    drawn = make_scenario(QBALL, "random", seed, direction="random")
    assert drawn.source_xy == source
    assert drawn.wind_direction_mode == "random"
    assert make_scenario(_with_wind(direction="random"), "random", seed) == drawn


def test_random_directions_spread_over_the_circle_and_repeat_per_seed() -> None:
    directions = []
    for seed in range(200):
        s = make_scenario(QBALL, "random", seed, direction="random")
        assert 0.0 <= s.wind_direction_deg < 360.0
        assert (
            s.wind_direction_deg
            == make_scenario(QBALL, "random", seed, direction="random").wind_direction_deg
        )
        assert s.source_xy == make_scenario(QBALL, "random", seed).source_xy
        directions.append(s.wind_direction_deg)
    assert len(set(directions)) == 200
    quadrants = [sum(90.0 * q <= d < 90.0 * (q + 1) for d in directions) for q in range(4)]
    assert all(30 <= n <= 70 for n in quadrants), quadrants  # 50 each; 3.3 std from it
    rad = [math.radians(d) for d in directions]
    resultant = math.hypot(sum(map(math.cos, rad)), sum(map(math.sin, rad))) / len(rad)
    assert resultant < 0.2  # no preferred direction (uniform: about 0.06)
    # no longer aimed at the middle: most downwind rays miss it
    misses = [
        _passes_middle(
            make_scenario(QBALL, "exp1", seed, direction="random").source_xy, d, (1.0, 1.0)
        )
        > 0.1
        for seed, d in enumerate(directions)
    ]
    assert sum(misses) > 150


def test_the_random_direction_comes_from_the_seed_for_every_scenario() -> None:
    for seed in (0, 5):
        drawn = {
            make_scenario(QBALL, n, seed, direction="random").wind_direction_deg
            for n in SCENARIO_NAMES
        }
        assert len(drawn) == 1  # the seed's draw, whatever the scenario
    a = make_scenario(QBALL, "exp1", 0, direction="random")
    b = make_scenario(QBALL, "exp1", 1, direction="random")
    assert a.wind_direction_deg != b.wind_direction_deg
    assert a.source_xy == b.source_xy == (1.8, 1.8)


def test_direction_deg_wins_over_both_modes_and_the_argument() -> None:
    for mode in ("towards-start", "random"):
        cfg = _with_wind(direction=mode, direction_deg=10.0)
        for arg in (None, "towards-start", "random"):
            s = make_scenario(cfg, "random", 7, direction=arg)
            assert (s.wind_direction_deg, s.wind_direction_mode) == (10.0, "fixed")
            assert s.source_xy == RANDOM_SOURCES[7]


def test_the_argument_wins_over_the_config_mode_and_the_record_names_the_mode() -> None:
    cfg = _with_wind(direction="random")
    s = make_scenario(cfg, "exp2", 3, direction="towards-start")
    assert s.wind_direction_deg == pytest.approx(135.0, abs=1e-12)
    record = make_scenario(cfg, "exp2", 3).to_record()
    assert record["wind_direction_mode"] == "random"
    assert (
        record["wind_direction_deg"]
        == make_scenario(QBALL, "exp2", 3, direction="random").wind_direction_deg
    )
    assert s.to_record()["wind_direction_mode"] == "towards-start"


def test_an_unknown_direction_mode_is_a_config_error_naming_the_key() -> None:
    with pytest.raises(ConfigError, match=r"world\.wind\.direction"):
        make_scenario(QBALL, "exp1", direction="sideways")
    with pytest.raises(ConfigError, match=r"world\.wind\.direction"):
        parse_config('[world.wind]\ndirection = "sideways"\n')
    assert parse_config('[world.wind]\ndirection = "random"\n').world.wind.direction == "random"
    assert set(DIRECTION_MODES) == {"towards-start", "random"}


def test_towards_start_aims_at_the_arena_middle_even_when_the_start_is_elsewhere() -> None:
    cfg = QBALL.with_overrides(arena={"start_x_m": 0.4, "start_y_m": 1.6})
    s = make_scenario(cfg, "exp1")
    assert s.start_xy == (0.4, 1.6)
    assert s.wind_direction_deg == pytest.approx(-135.0, abs=1e-12)


def test_the_random_source_margin_scales_with_the_arena() -> None:
    """5 % of the shorter side: the Qball's 0.1 m exactly, 1.5 m over the 30 m field, so a
    field's random source always lies inside its 1 m geofence margin (issue 16)."""
    from sim.scenarios import RANDOM_SOURCE_MARGIN_M, random_source_margin_m

    qball = load_config(default_config_path())
    assert random_source_margin_m(qball.arena.bounds) == RANDOM_SOURCE_MARGIN_M == 0.1
    field = load_config(default_config_path().parent / "field.toml")
    margin = random_source_margin_m(field.arena.bounds)
    assert margin == pytest.approx(1.5) and margin > field.arena.geofence_margin_m
    xs, ys = zip(
        *(make_scenario(field, "random", seed=s).source_xy for s in range(300)), strict=True
    )
    assert min(xs) >= margin and max(xs) <= 30.0 - margin
    assert min(ys) >= margin and max(ys) <= 30.0 - margin
    assert min(xs) < 3.0 and max(ys) > 27.0  # still anywhere up to the margin
