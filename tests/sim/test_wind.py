"""The wind (sim/wind.py): constant, gusty and variant OU processes, seeded."""

from __future__ import annotations

import math

import numpy as np
import pytest

from companion.config import WindConfig
from sim.wind import WindSeries


def _series(kind: str, seed: int = 7, cfg: WindConfig | None = None) -> WindSeries:
    return WindSeries(
        kind,
        0.05,
        30.0,
        cfg or WindConfig(),
        dt_s=0.1,
        t0_s=-10.0,
        rng=np.random.default_rng(seed),
    )


def _speed_and_direction(uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.hypot(uv[:, 0], uv[:, 1]), np.degrees(np.arctan2(uv[:, 1], uv[:, 0]))


def test_constant_wind_is_the_mean_at_every_time() -> None:
    series = _series("constant")
    for t in (-10.0, 0.0, 3.33, 500.0):
        u, v = series.at(t)
        assert (u, v) == pytest.approx(
            (0.05 * math.cos(math.radians(30)), 0.05 * math.sin(math.radians(30)))
        )


def test_gusty_wind_has_the_configured_ou_mean_std_and_correlation_time() -> None:
    cfg = WindConfig(speed_std_mps=0.01, direction_std_deg=10.0, tau_s=5.0)
    series = _series("gusty", cfg=cfg)
    n = 40_000  # 4000 s = 800 correlation times
    speed, direction = _speed_and_direction(series.samples(n))
    # standard error of an OU mean over T: sigma sqrt(2 tau / T) = 0.05 sigma
    assert speed.mean() == pytest.approx(0.05, abs=4 * 0.05 * 0.01)
    assert direction.mean() == pytest.approx(30.0, abs=4 * 0.05 * 10.0)
    assert speed.std() == pytest.approx(0.01, rel=0.15)
    assert direction.std() == pytest.approx(10.0, rel=0.15)
    lag = round(cfg.tau_s / 0.1)
    dev = direction - direction.mean()
    rho = float(np.mean(dev[:-lag] * dev[lag:]) / np.var(dev))
    assert rho == pytest.approx(math.exp(-1.0), abs=0.1)


def test_variant_wind_swings_wider_and_faster_than_gusty() -> None:
    n = 20_000
    _, gusty = _speed_and_direction(_series("gusty").samples(n))
    _, variant = _speed_and_direction(_series("variant").samples(n))
    assert variant.std() > 3 * gusty.std()
    # faster: the direction changes more in one second
    assert np.abs(np.diff(variant[::10])).mean() > 3 * np.abs(np.diff(gusty[::10])).mean()
    assert variant.std() == pytest.approx(WindConfig().variant_direction_std_deg, rel=0.2)


def test_wind_speed_never_goes_negative() -> None:
    cfg = WindConfig(variant_speed_std_mps=0.2)  # 4x the mean: the OU often dips below 0
    speed, _ = _speed_and_direction(_series("variant", cfg=cfg).samples(5000))
    assert speed.min() >= 0.0


def test_same_seed_same_wind_whatever_the_query_pattern() -> None:
    a, b = _series("gusty", seed=11), _series("gusty", seed=11)
    times = np.linspace(-10.0, 200.0, 997)
    dense = [a.at(float(t)) for t in times]
    sparse = [b.at(float(t)) for t in times[::-1]]  # b generates everything at once
    assert dense == sparse[::-1]
    assert _series("gusty", seed=12).at(100.0) != a.at(100.0)


def test_wind_is_piecewise_constant_over_each_step() -> None:
    series = _series("variant")
    assert series.at(0.0) == series.at(0.0999) == series.at_step(100)
    assert series.at(0.1) == series.at_step(101)
    with pytest.raises(ValueError):
        series.at_step(-1)


def test_an_unknown_kind_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown wind kind"):
        _series("tornado")
