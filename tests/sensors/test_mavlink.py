"""MAVLink sensors against a real peer: a pymavlink sender on 127.0.0.1 and real mavsdk."""

from __future__ import annotations

import asyncio
import math
import socket
from collections.abc import Awaitable, Callable
from typing import Any

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from companion.config import ArenaConfig, MavlinkSensorConfig
from companion.errors import ConfigError
from companion.sensors.mavlink import MavlinkGasSensor, MavlinkWindSensor, SenderClock

mavsdk_asyncio = pytest.importorskip("mavsdk.asyncio")


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Peer:
    """A MAVLink 2 sender posing as autopilot 1/1: heartbeats, and whatever a test sends.

    It "booted" ``BOOTED_BEFORE_S`` before the test's mission started, like a real
    autopilot that has been on for minutes when the mission clock starts at 0.
    """

    BOOTED_BEFORE_S = 500.0

    def __init__(self, port: int) -> None:
        self.mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setblocking(False)
        self.addr = ("127.0.0.1", port)
        self.t0 = asyncio.get_running_loop().time()

    def boot_ms(self) -> int:
        return int((self.clock() + self.BOOTED_BEFORE_S) * 1e3)

    def clock(self) -> float:
        """The mission clock: seconds since the test began."""
        return asyncio.get_running_loop().time() - self.t0

    def send(self, msg: Any) -> None:
        self.sock.sendto(msg.pack(self.mav), self.addr)

    async def heartbeats(self) -> None:
        while True:
            self.send(
                mavlink2.MAVLink_heartbeat_message(
                    mavlink2.MAV_TYPE_QUADROTOR, mavlink2.MAV_AUTOPILOT_PX4, 1, 0, 3, 3
                )
            )
            await asyncio.sleep(0.05)

    def named_value(self, name: str, value: float, boot_ms: int | None = None) -> None:
        t = self.boot_ms() if boot_ms is None else boot_ms
        self.send(mavlink2.MAVLink_named_value_float_message(t, name.encode(), value))

    def debug_vect(self, name: str, x: float, y: float, z: float) -> None:
        t_us = self.boot_ms() * 1000
        self.send(mavlink2.MAVLink_debug_vect_message(name.encode(), t_us, x, y, z))

    def wind_cov(self, north: float, east: float) -> None:
        t_us = self.boot_ms() * 1000
        self.send(
            mavlink2.MAVLink_wind_cov_message(t_us, north, east, 0.0, 0.1, 0.1, 480.0, 0.3, 0.2)
        )


async def _with_mavsdk(body: Callable[[Peer, object], Awaitable[None]]) -> None:
    from mavsdk.asyncio import Configuration, Mavsdk
    from mavsdk.component_type import ComponentType

    port = _free_udp_port()
    peer = Peer(port)
    config = Configuration.create_with_component_type(ComponentType.COMPANION_COMPUTER)
    async with Mavsdk(config) as sdk, asyncio.TaskGroup() as tg:
        await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        beats = tg.create_task(peer.heartbeats())
        try:
            system = await sdk.first_autopilot(timeout_s=5.0)
            assert system is not None, "mavsdk did not see the test peer"
            await body(peer, system)
        finally:
            beats.cancel()
            peer.sock.close()


async def _until(
    condition: Callable[[], bool], poke: Callable[[], None] | None = None, timeout_s: float = 3.0
) -> None:
    """Wait for ``condition``, calling ``poke`` (send a message again) between checks."""
    async with asyncio.timeout(timeout_s):
        while not condition():
            if poke is not None:
                poke()
            await asyncio.sleep(0.01)


def test_named_value_float_gas_is_stamped_on_the_mission_clock_and_nan_is_rejected() -> None:
    seen: dict[str, Any] = {}

    async def body(peer: Peer, system: object) -> None:
        sensor = MavlinkGasSensor(system, MavlinkSensorConfig(gas_name="GAS"), peer.clock)
        await sensor.start()
        # Wait until the subscription delivers, then send the messages the test checks.
        await _until(lambda: sensor.stats.accepted > 0, lambda: peer.named_value("GAS", 0.0))
        await asyncio.sleep(0.1)  # let the priming messages still in flight arrive
        base = sensor.stats.received
        peer.named_value("OTHER", 99.0)
        peer.named_value("GAS", math.nan)
        stamped_at_s = peer.clock()
        peer.named_value("GAS", 1.25)
        await _until(lambda: sensor.stats.received >= base + 2)
        seen["reading"] = sensor.latest(peer.clock(), max_age_s=1.0)
        seen["stamped_at_s"] = stamped_at_s
        seen["nan"] = sensor.stats.rejected_nan
        seen["received"] = sensor.stats.received - base
        await sensor.stop()

    asyncio.run(_with_mavsdk(body))
    reading = seen["reading"]
    assert reading is not None
    assert reading.value == pytest.approx(1.25)
    # The autopilot's boot time (500 s ahead) mapped back onto the mission clock.
    assert reading.t_s == pytest.approx(seen["stamped_at_s"], abs=0.05)
    assert seen["nan"] == 1
    assert seen["received"] == 2  # "OTHER" is someone else's value: not counted


def test_a_message_delayed_in_the_link_keeps_its_age_and_is_stale() -> None:
    seen: dict[str, Any] = {}

    async def body(peer: Peer, system: object) -> None:
        sensor = MavlinkGasSensor(system, MavlinkSensorConfig(gas_name="GAS"), peer.clock)
        await sensor.start()
        await _until(lambda: sensor.stats.accepted > 0, lambda: peer.named_value("GAS", 0.0))
        await asyncio.sleep(0.3)
        received = sensor.stats.received
        # Sampled 1.5 s ago, delivered now (it sat in a radio's buffer).
        peer.named_value("GAS", 4.0, boot_ms=peer.boot_ms() - 1500)
        await _until(lambda: sensor.stats.received > received)
        seen["latest"] = sensor.latest(peer.clock(), max_age_s=1.0)
        seen["dropped"] = sensor.stats.out_of_order
        await sensor.stop()

    asyncio.run(_with_mavsdk(body))
    # Stamped on arrival it would have been the newest reading; on its own clock it is
    # older than the one held, so it never reaches the map.
    assert seen["latest"] is not None
    assert seen["latest"].value == 0.0
    assert seen["dropped"] == 1


def test_debug_vect_gas_reads_the_configured_field() -> None:
    seen: dict[str, Any] = {}

    async def body(peer: Peer, system: object) -> None:
        cfg = MavlinkSensorConfig(gas_message="DEBUG_VECT", gas_name="PID", gas_field="y")
        sensor = MavlinkGasSensor(system, cfg, peer.clock)
        await sensor.start()
        await _until(lambda: sensor.stats.accepted > 0, lambda: peer.debug_vect("PID", 1, 7.5, 3))
        seen["reading"] = sensor.latest(peer.clock(), max_age_s=1.0)
        await sensor.stop()

    asyncio.run(_with_mavsdk(body))
    assert seen["reading"] is not None
    assert seen["reading"].value == pytest.approx(7.5)


def test_wind_cov_is_rotated_into_the_arena_frame_and_goes_stale() -> None:
    seen: dict[str, Any] = {}

    async def body(peer: Peer, system: object) -> None:
        # Arena x axis pointing east: arena (u, v) = (east, -north).
        arena = ArenaConfig(x_axis_yaw_deg=90.0)
        sensor = MavlinkWindSensor(system, MavlinkSensorConfig(), peer.clock, arena)
        await sensor.start()
        await _until(lambda: sensor.stats.accepted > 0, lambda: peer.wind_cov(1.0, -0.5))
        seen["reading"] = sensor.latest(peer.clock(), max_age_s=1.0)
        await asyncio.sleep(0.3)
        seen["stale"] = sensor.latest(peer.clock(), max_age_s=0.2)
        await sensor.stop()

    asyncio.run(_with_mavsdk(body))
    reading = seen["reading"]
    assert reading is not None
    assert (reading.u_mps, reading.v_mps) == (pytest.approx(-0.5), pytest.approx(-1.0))
    assert seen["stale"] is None


def test_debug_vect_with_the_value_field_is_a_config_error() -> None:
    cfg = MavlinkSensorConfig(gas_message="DEBUG_VECT", gas_field="value")
    with pytest.raises(ConfigError, match="gas_field"):
        MavlinkGasSensor(object(), cfg, lambda: 0.0)


def test_sender_clock_maps_a_constant_offset_out_and_keeps_link_delays() -> None:
    clock = SenderClock(window_s=10.0)
    # Sender 500 s ahead of the mission clock; link delays 0.02, 0.01, 0.3, 0.01 s.
    # The offset is known to within the least delay seen (0.01 s).
    stamped = [1.0, 1.5, 2.0, 3.0]
    delays = [0.02, 0.01, 0.3, 0.01]
    mapped = [clock.to_mission(500.0 + t, t + d) for t, d in zip(stamped, delays, strict=True)]
    assert mapped[0] == pytest.approx(1.02)  # first message: no better reference yet
    for t, m in zip(stamped[1:], mapped[1:], strict=True):
        assert m == pytest.approx(t, abs=0.011)
    assert 2.3 - mapped[2] == pytest.approx(0.3, abs=0.011)  # the delayed one keeps its age


def test_sender_clock_follows_a_reboot_after_its_window() -> None:
    clock = SenderClock(window_s=5.0)
    for k in range(10):
        clock.to_mission(500.0 + k, float(k))
    # The sender rebooted at mission time 10 s: its clock starts again from 0.
    early = clock.to_mission(0.5, 10.5)
    assert early < 10.5 - 5.0  # looks old (stale) while the window still holds 500 s
    for k in range(11, 17):
        late = clock.to_mission(k - 10.0, float(k))
    assert late == pytest.approx(16.0)
