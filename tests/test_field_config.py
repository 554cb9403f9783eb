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
