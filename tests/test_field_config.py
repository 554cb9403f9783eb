"""config/field.toml's swing gate: the outdoor wind the example mission meets is gusty,
not swinging, unless its direction really swings (companion/planner: swing_steadiness)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from companion.config import Config, load_config
from companion.samples import Sample
from companion.seeker import Seeker, SeekerSettings

FIELD = Path(__file__).resolve().parent.parent / "config" / "field.toml"


@pytest.fixture(scope="module")
def field() -> Config:
    return load_config(FIELD)


def steadiness_in(cfg: Config, direction_std_deg: float, seed: int = 5) -> float:
    """The Seeker's wind steadiness after 60 s of a 2 m/s wind whose direction wanders
    with this std (a first-order process of ~3 s, like the stand-in's variant wind)."""
    seeker = Seeker(SeekerSettings.from_config(cfg), np.random.default_rng(seed))
    rng = np.random.default_rng(seed)
    rate_hz = cfg.sensors.sample_rate_hz
    keep = math.exp(-1.0 / (3.0 * rate_hz))
    angle = 0.0
    for i in range(int(60 * rate_hz)):
        angle = keep * angle + math.sqrt(1 - keep**2) * math.radians(direction_std_deg) * float(
            rng.standard_normal()
        )
        u, v = 2.0 * math.cos(angle), 2.0 * math.sin(angle)
        seeker.add_sample(Sample(i / rate_hz, 15.0, 15.0, 0.0, u, v))
    return float(seeker.wind_steadiness)


@pytest.mark.parametrize("direction_std_deg", [0.0, 10.0, 20.0])
def test_a_gusty_outdoor_wind_does_not_count_as_swinging(
    field: Config, direction_std_deg: float
) -> None:
    assert steadiness_in(field, direction_std_deg) > field.planner.swing_steadiness


@pytest.mark.parametrize("direction_std_deg", [45.0, 60.0])
def test_a_wind_whose_direction_swings_does(field: Config, direction_std_deg: float) -> None:
    assert steadiness_in(field, direction_std_deg) <= field.planner.swing_steadiness


def test_the_field_world_is_at_field_scale(field: Config) -> None:
    """Issue 16: an outdoor wind (0.5-3 m/s), a turbulent diffusivity of 0.1-1 m^2/s (the
    LMLS's sigma^2 the same), ppm readings of the order of 10 across the field, a plume a
    few metres wide that reaches across it, the stand-in on a GPS."""
    from sim.scenarios import make_scenario
    from sim.world import build_world

    w = field.world
    assert w.wind.speed_mps is not None and 0.5 <= w.wind.speed_mps <= 3.0
    assert 0.1 <= w.plume.diffusivity_m2ps <= 1.0
    assert field.estimator.sigma2_m2ps == w.plume.diffusivity_m2ps
    scenario = make_scenario(field, "random", seed=3, wind="constant")
    world = build_world(field, scenario)
    (sx, sy), u = scenario.source_xy, math.radians(scenario.wind_direction_deg)
    along, across = np.array([math.cos(u), math.sin(u)]), np.array([-math.sin(u), math.cos(u)])

    def mean_reading(dist_m: float, off_m: float = 0.0) -> float:
        x, y = np.array([sx, sy]) + dist_m * along + off_m * across
        return float(np.mean([world.concentration(float(x), float(y), 0.0) for _ in range(50)]))

    at_15 = mean_reading(15.0)
    assert 5.0 < at_15 < 20.0  # ~10 ppm on the axis 15 m downwind (docs/benchmarks/field.md)
    assert mean_reading(25.0) > 2 * field.estimator.threshold  # detectable across the field
    assert mean_reading(15.0, 3.0) > 0.2 * at_15  # sigma_y ~ 3 m at 15 m, not centimetres
    assert mean_reading(15.0, 12.0) < field.estimator.threshold
    assert field.sitl.positioning == "gps" and 0.3 <= field.sitl.gps_error_m <= 1.0


def test_the_sitl_sections_gps_error_reaches_the_stand_in(field: Config) -> None:
    """[sitl] gps_error_m / gps_error_tau_s are config keys now: `companion sitl --config
    config/field.toml` flies on a wandering GPS error without a command-line flag."""
    from sim.sitl import SitlOptions

    opts = SitlOptions.from_config(field)
    assert (opts.positioning, opts.gps_error_m, opts.gps_error_tau_s) == ("gps", 0.5, 30.0)
    assert SitlOptions.from_config(Config()).gps_error_m == 0.0  # the Qball: motion capture
