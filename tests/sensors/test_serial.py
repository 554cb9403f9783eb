"""Serial line sensors over a real pseudo-terminal (os.openpty), no fake objects."""

from __future__ import annotations

import asyncio
import logging
import os
from collections.abc import Callable
from pathlib import Path

import pytest

from companion.config import ArenaConfig, SerialPortConfig
from companion.errors import ConfigError, SensorError
from companion.sensors.base import GasReading, WindReading
from companion.sensors.serial import SerialGasSensor, SerialWindSensor


class Pty:
    """A pseudo-terminal; the sensor opens ``path`` (the slave), the test writes the master."""

    def __init__(self) -> None:
        self.master, slave = os.openpty()
        self.path = os.ttyname(slave)
        os.close(slave)

    def write(self, text: str | bytes) -> None:
        os.write(self.master, text.encode() if isinstance(text, str) else text)

    def close(self) -> None:
        if self.master >= 0:
            os.close(self.master)
            self.master = -1


def _clock() -> float:
    return asyncio.get_running_loop().time()


async def _until(condition: Callable[[], bool], timeout_s: float = 2.0) -> None:
    async with asyncio.timeout(timeout_s):
        while not condition():
            await asyncio.sleep(0.005)


def test_gas_lines_are_parsed_scaled_and_malformed_ones_counted_and_skipped() -> None:
    pty = Pty()
    cfg = SerialPortConfig(port=pty.path, baud=115200, fields=(1,), scale=2.0, offset=-1.0)

    async def main() -> tuple[GasReading | None, int, int]:
        sensor = SerialGasSensor(cfg, _clock)
        await sensor.start()
        pty.write("10.0,3.0\r\n")
        pty.write("garbage\n12.0\n")  # no number; too few fields
        pty.write(b"\xff\xfe,\x01\n")  # not ASCII
        pty.write("13.0,n/a\n14.0,nan\n")  # unparsable; NaN
        pty.write("15.0,4.")  # a line split across two reads
        await asyncio.sleep(0.02)
        pty.write("25\n")
        await _until(lambda: sensor.stats.received >= 7)
        reading = sensor.latest(_clock(), max_age_s=1.0)
        await sensor.stop()
        return reading, sensor.stats.malformed, sensor.stats.rejected_nan

    try:
        reading, malformed, nan = asyncio.run(main())
    finally:
        pty.close()
    assert reading is not None
    assert reading.value == pytest.approx(4.25 * 2.0 - 1.0)
    assert malformed == 4
    assert nan == 1


def test_whitespace_separated_anemometer_gives_wind_in_the_arena_frame() -> None:
    pty = Pty()
    # An anemometer giving north and east, arena x axis pointing east (yaw 90°).
    cfg = SerialPortConfig(port=pty.path, separator="", fields=(2, 1), frame="ned")

    async def main() -> WindReading | None:
        sensor = SerialWindSensor(cfg, _clock, ArenaConfig(x_axis_yaw_deg=90.0))
        await sensor.start()
        pty.write("W  -0.50\t1.00\n")  # fields: tag, east, north
        await _until(lambda: sensor.stats.accepted >= 1)
        reading = sensor.latest(_clock(), max_age_s=1.0)
        await sensor.stop()
        return reading

    try:
        reading = asyncio.run(main())
    finally:
        pty.close()
    assert reading is not None
    # north = 1.0, east = -0.5 → arena (u, v) = (east, -north) = (-0.5, -1.0)
    assert (reading.u_mps, reading.v_mps) == (pytest.approx(-0.5), pytest.approx(-1.0))


def test_vanished_port_is_one_error_then_reopens_through_its_symlink(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    first, second = Pty(), Pty()
    link = tmp_path / "gas-sensor"  # like /dev/serial/by-id/...
    link.symlink_to(first.path)
    cfg = SerialPortConfig(port=str(link), reopen_interval_s=0.02)

    async def main() -> tuple[GasReading | None, GasReading | None, int, int]:
        sensor = SerialGasSensor(cfg, _clock)
        await sensor.start()
        first.write("1.5\n")
        await _until(lambda: sensor.stats.accepted >= 1)
        first.close()  # the device goes away
        await _until(lambda: sensor.stats.errors >= 1)
        link.unlink()
        await asyncio.sleep(0.1)  # several failed re-open attempts
        during = sensor.latest(_clock(), max_age_s=0.05)
        link.symlink_to(second.path)
        await _until(lambda: sensor.stats.reopens >= 1)
        await asyncio.sleep(0.02)
        second.write("2.5\n")
        await _until(lambda: sensor.stats.accepted >= 2)
        after = sensor.latest(_clock(), max_age_s=1.0)
        await sensor.stop()
        return during, after, sensor.stats.errors, sensor.stats.reopens

    caplog.set_level(logging.ERROR, logger="companion.sensors.serial")
    try:
        during, after, errors, reopens = asyncio.run(main())
    finally:
        first.close()
        second.close()
    assert during is None
    assert after is not None
    assert after.value == pytest.approx(2.5)
    assert (errors, reopens) == (1, 1)
    assert len([r for r in caplog.records if "vanished" in r.getMessage()]) == 1


def test_a_missing_port_at_start_is_a_sensor_error(tmp_path: Path) -> None:
    sensor = SerialGasSensor(SerialPortConfig(port=str(tmp_path / "ttyUSB9")), _clock)
    with pytest.raises(SensorError, match="cannot open"):
        asyncio.run(sensor.start())


def test_a_file_that_is_not_a_tty_is_refused(tmp_path: Path) -> None:
    plain = tmp_path / "not-a-port"
    plain.write_text("1.0\n")
    sensor = SerialGasSensor(SerialPortConfig(port=str(plain)), _clock)
    with pytest.raises(SensorError, match="not a serial port"):
        asyncio.run(sensor.start())


def test_an_unsupported_baud_rate_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="baud"):
        SerialGasSensor(SerialPortConfig(baud=12345), _clock)
