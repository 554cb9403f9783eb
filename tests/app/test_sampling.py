"""Samples for the Seeker (companion/mission/sampling.py), from serial sensors over real
pseudo-terminals, on a mission clock the test sets."""

from __future__ import annotations

import asyncio
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from companion.config import Config, SerialPortConfig, default_config_path, load_config
from companion.mission.sampling import Sampler
from companion.samples import Sample
from companion.seeker import Seeker, SeekerSettings, seeker_rng
from companion.sensors.constant import ConstantWindSensor
from companion.sensors.serial import SerialGasSensor, SerialWindSensor
from companion.summary import MissionMetrics


class Pty:
    """A pseudo-terminal: the sensor opens ``path``, the test writes the master side."""

    def __init__(self) -> None:
        self.master, slave = os.openpty()
        self.path = os.ttyname(slave)
        os.close(slave)

    def write(self, text: str) -> None:
        os.write(self.master, text.encode())

    def close(self) -> None:
        os.close(self.master)


class MissionTime:
    """The mission clock, set by the test."""

    def __init__(self) -> None:
        self.now_s = 0.0

    def __call__(self) -> float:
        return self.now_s


async def until(condition: Callable[[], bool], timeout_s: float = 2.0) -> None:
    async with asyncio.timeout(timeout_s):
        while not condition():
            await asyncio.sleep(0.005)


@pytest.fixture(scope="module")
def qball() -> Config:
    return load_config(default_config_path())


def sampler_for(cfg: Config, gas: Any, wind: Any, records: list[dict[str, Any]]) -> Sampler:
    seeker = Seeker(SeekerSettings.from_config(cfg), seeker_rng(1))

    def write(record_type: str, **fields: Any) -> None:
        records.append({"type": record_type, **fields})

    return Sampler(cfg, seeker, MissionMetrics(), gas, wind, write)


def test_a_sample_carries_the_time_of_its_reading_not_the_time_it_was_taken(
    qball: Config, tmp_path: Path
) -> None:
    pty = Pty()
    clock = MissionTime()
    gas = SerialGasSensor(SerialPortConfig(port=pty.path, fields=(0,)), clock)
    records: list[dict[str, Any]] = []
    sampler = sampler_for(qball, gas, ConstantWindSensor(0.05, 0.0), records)

    async def main() -> Sample | None:
        await gas.start()
        try:
            clock.now_s = 10.0
            pty.write("0.7\n")  # the reading arrives at 10.0 s ...
            await until(lambda: gas.stats.accepted == 1)
            clock.now_s = 10.35  # ... and is taken a few ticks later
            return sampler.maybe_sample(clock.now_s, 1.0, 1.0)
        finally:
            await gas.stop()

    try:
        sample = asyncio.run(main())
    finally:
        pty.close()
    assert sample is not None
    assert sample.t_s == pytest.approx(10.0)
    assert records[-1]["type"] == "sample"
    assert records[-1]["reading_t"] == pytest.approx(10.0)


def fly_past_a_mast_anemometer(cfg: Config, line: str) -> Sample | None:
    """The vehicle flies along x at 1 m/s; the anemometer on it prints ``line``."""
    gas_pty, wind_pty = Pty(), Pty()
    clock = MissionTime()
    gas = SerialGasSensor(SerialPortConfig(port=gas_pty.path, fields=(0,)), clock)
    wind = SerialWindSensor(SerialPortConfig(port=wind_pty.path, fields=(0, 1)), clock, cfg.arena)
    sampler = sampler_for(cfg, gas, wind, [])

    async def main() -> Sample | None:
        await gas.start()
        await wind.start()
        try:
            for k in range(5):  # the track: 0.1 s apart, x growing at 1 m/s
                clock.now_s = 20.0 + 0.1 * k
                sampler.maybe_sample(clock.now_s, 0.5 + 0.1 * k, 1.0, (1.0, 0.0))
            clock.now_s = 20.45
            wind_pty.write(line)
            gas_pty.write("0.2\n")
            await until(lambda: gas.stats.accepted == 1 and wind.stats.accepted == 1)
            clock.now_s = 20.5
            return sampler.maybe_sample(clock.now_s, 1.0, 1.0, (1.0, 0.0))
        finally:
            await gas.stop()
            await wind.stop()

    try:
        return asyncio.run(main())
    finally:
        gas_pty.close()
        wind_pty.close()


def test_a_mast_anemometer_reads_the_apparent_wind_and_the_sample_has_the_true_one(
    qball: Config,
) -> None:
    cfg = qball.with_overrides(sensors={"wind": "serial"})  # body-relative unless told
    assert cfg.sensors.wind_body_relative
    true_u, true_v = 0.3, 0.2
    sample = fly_past_a_mast_anemometer(cfg, f"{true_u - 1.0},{true_v - 0.0}\n")
    assert sample is not None
    assert (sample.wind_u_mps, sample.wind_v_mps) == pytest.approx((true_u, true_v))


def test_an_anemometer_that_measures_earth_wind_is_taken_as_it_reads(qball: Config) -> None:
    cfg = qball.with_overrides(sensors={"wind": "serial", "wind_frame": "earth"})
    sample = fly_past_a_mast_anemometer(cfg, "0.3,0.2\n")
    assert sample is not None
    assert (sample.wind_u_mps, sample.wind_v_mps) == pytest.approx((0.3, 0.2))


def test_the_sensor_types_default_frames() -> None:
    """A serial anemometer rides the vehicle; the virtual sensor reads the world's (true)
    wind, WIND_COV is the autopilot's estimate over the ground, a constant one is given."""
    cfg = load_config(default_config_path())
    kinds = ("serial", "virtual", "mavlink", "constant")
    sensors = {k: cfg.with_overrides(sensors={"wind": k}).sensors for k in kinds}
    relative = {k: s.wind_body_relative for k, s in sensors.items()}
    assert relative == {"serial": True, "virtual": False, "mavlink": False, "constant": False}
