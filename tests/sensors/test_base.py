"""The age and validity rule every sensor's latest() follows."""

from __future__ import annotations

import asyncio
import math

from companion.sensors.base import GasReading, LatestReading, SensorStats, WindReading
from companion.sensors.constant import ConstantWindSensor


def test_latest_returns_a_reading_only_within_its_max_age() -> None:
    stats = SensorStats()
    held: LatestReading[GasReading] = LatestReading(stats)
    held.offer(GasReading(10.0, 3.0))
    assert held.latest(11.5, max_age_s=2.0) == GasReading(10.0, 3.0)
    assert held.latest(12.5, max_age_s=2.0) is None
    assert stats.stale == 1


def test_reading_from_a_foreign_future_clock_is_refused() -> None:
    held: LatestReading[GasReading] = LatestReading(SensorStats())
    held.offer(GasReading(500.0, 1.0))
    assert held.latest(3.0, max_age_s=2.0) is None


def test_nan_and_infinite_readings_are_counted_and_never_held() -> None:
    stats = SensorStats()
    held: LatestReading[WindReading] = LatestReading(stats)
    held.offer(WindReading(1.0, 0.1, 0.2))
    held.offer(WindReading(2.0, math.nan, 0.2))
    held.offer(WindReading(3.0, 0.1, math.inf))
    assert held.latest(3.0, max_age_s=5.0) == WindReading(1.0, 0.1, 0.2)
    assert (stats.received, stats.accepted, stats.rejected_nan) == (3, 1, 2)


def test_an_older_reading_does_not_replace_a_newer_one() -> None:
    stats = SensorStats()
    held: LatestReading[GasReading] = LatestReading(stats)
    held.offer(GasReading(5.0, 2.0))
    held.offer(GasReading(4.0, 9.0))
    assert held.latest(5.0, max_age_s=1.0) == GasReading(5.0, 2.0)
    assert stats.out_of_order == 1


def test_constant_wind_answers_the_configured_vector_at_the_asked_time() -> None:
    sensor = ConstantWindSensor(0.05, -0.02)
    asyncio.run(sensor.start())
    assert sensor.latest(42.0, max_age_s=0.5) == WindReading(42.0, 0.05, -0.02)
    asyncio.run(sensor.stop())
