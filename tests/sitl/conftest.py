"""Shared pieces of the SITL stand-in tests.

The client here is an unmodified mavsdk 4.1.0 client written for the tests (it imports no
project code); project code is used only to start the stand-in. Every test runs its own
stand-in on free UDP ports on 127.0.0.1.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import math
import socket
import time
from collections.abc import AsyncIterator, Awaitable, Callable
from typing import Any

import mavsdk
import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync, PositionNedYaw
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

from companion.config import Config
from sim.sitl import SitlAutopilot, SitlOptions


def _quiet_mavsdk_log(level: Any, message: str, file: str | None, line: int) -> bool:
    return True  # keep MAVSDK's C++ log off stderr


@pytest.fixture(autouse=True, scope="session")
def _quiet_mavsdk() -> None:
    mavsdk.log_subscribe(_quiet_mavsdk_log)


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class LinearWorld:
    """concentration = x + 10 y (arena frame); wind (u, v) = (0.1, -0.05) m/s."""

    def concentration(self, x_m: float, y_m: float, t_s: float) -> float:
        return x_m + 10.0 * y_m

    def wind(self, x_m: float, y_m: float, t_s: float) -> tuple[float, float]:
        return (0.1, -0.05)


class Flyer:
    """A plain mavsdk client around one System (what any MAVSDK user would write)."""

    def __init__(self, system: Any) -> None:
        self.system = system
        self.telemetry = TelemetryAsync(system)
        self.action = ActionAsync(system)
        self.offboard = OffboardAsync(system)
        self.direct = MavlinkDirectAsync(system)

    async def wait_until(
        self, probe: Callable[[], Awaitable[Any]], ok: Callable[[Any], bool], timeout_s: float
    ) -> Any:
        """Poll ``probe`` (a telemetry getter) until ``ok`` holds; the last value on success."""
        async with asyncio.timeout(timeout_s):
            while True:
                value = await probe()
                if ok(value):
                    return value
                await asyncio.sleep(0.05)

    async def take_off(self, timeout_s: float) -> None:
        """takeoff(), then wait for the climb to end in HOLD (in_air first: the vehicle
        is in HOLD before the takeoff too)."""
        await self.action.takeoff()
        await self.wait_until(self.telemetry.in_air, bool, timeout_s)
        await self.wait_until(self.telemetry.flight_mode, lambda m: m.name == "HOLD", timeout_s)

    async def hover_in_offboard(self, speed_factor: float) -> None:
        """Healthy, take off to 0.4 m, then OFFBOARD holding where the climb ended."""
        t = self.telemetry
        await self.wait_until(t.health_all_ok, bool, 10.0)
        await self.action.set_takeoff_altitude(0.4)
        await self.action.arm()
        await self.take_off(10.0 / speed_factor + 5.0)
        n, e, d = await self.position_ned()
        await self.offboard.set_position_ned(PositionNedYaw(n, e, d, 0.0))
        await self.offboard.start()
        await self.wait_until(t.flight_mode, lambda m: m.name == "OFFBOARD", 3.0)

    async def position_ned(self) -> tuple[float, float, float]:
        pv = await self.telemetry.position_velocity_ned()
        return pv.position.north_m, pv.position.east_m, pv.position.down_m

    async def fly_square(
        self, side_m: float, down_m: float, speed_mps: float, tolerance_m: float, timeout_s: float
    ) -> list[tuple[float, float]]:
        """Offboard square from the current point; returns the corners reached (N, E)."""
        n0, e0, _ = await self.position_ned()
        corners = [(n0 + side_m, e0), (n0 + side_m, e0 + side_m), (n0, e0 + side_m), (n0, e0)]
        reached = []
        for n, e in corners:
            await self.offboard.set_position_ned(PositionNedYaw(n, e, down_m, 0.0))
            async with asyncio.timeout(timeout_s):
                while True:
                    pn, pe, _ = await self.position_ned()
                    if math.hypot(pn - n, pe - e) < tolerance_m:
                        reached.append((pn, pe))
                        break
                    await asyncio.sleep(0.05)
        return reached


class Recorder:
    """Collects raw messages a mavsdk client receives (mavlink_direct), by name."""

    def __init__(self, flyer: Flyer, names: list[str]) -> None:
        self.messages: list[tuple[float, str, dict[str, Any]]] = []
        self._tasks = [asyncio.create_task(self._collect(flyer, n)) for n in names]

    async def _collect(self, flyer: Flyer, name: str) -> None:
        async for msg in flyer.direct.subscribe_message(name):
            self.messages.append((time.monotonic(), msg.message_name, json.loads(msg.fields_json)))

    def of(self, name: str) -> list[dict[str, Any]]:
        return [f for _, n, f in self.messages if n == name]

    async def close(self) -> None:
        for task in self._tasks:
            task.cancel()
        await asyncio.gather(*self._tasks, return_exceptions=True)


@contextlib.asynccontextmanager
async def mavsdk_client(url: str, timeout_s: float = 10.0) -> AsyncIterator[Flyer]:
    config = Configuration.create_with_component_type(ComponentType.COMPANION_COMPUTER)
    async with Mavsdk(config) as drone:
        await drone.add_any_connection(url)
        system = await drone.first_autopilot(timeout_s=timeout_s)
        assert system is not None, f"no autopilot on {url} within {timeout_s} s"
        yield Flyer(system)


@pytest.fixture
def cfg() -> Config:
    """The code defaults (the Qball mission); not config/qball.toml, which peers edit."""
    return Config()


@pytest.fixture
def make_opts() -> Callable[..., SitlOptions]:
    """SitlOptions on free ports (no ground-station stream unless asked)."""

    def make(cfg: Config, **overrides: Any) -> SitlOptions:
        overrides.setdefault("port", 0)
        overrides.setdefault("client_port", free_udp_port())
        overrides.setdefault("gcs_port", None)
        overrides.setdefault("seed", 7)
        return SitlOptions.from_config(cfg, **overrides)

    return make


@contextlib.asynccontextmanager
async def running(
    cfg: Config, opts: SitlOptions, world: Any = None, scenario: Any = None
) -> AsyncIterator[SitlAutopilot]:
    sitl = SitlAutopilot(
        cfg,
        scenario if scenario is not None else _scenario(cfg),
        opts,
        world if world is not None else LinearWorld(),
    )
    await sitl.start()
    try:
        yield sitl
    finally:
        await sitl.stop()


def _scenario(cfg: Config) -> Any:
    from sim.scenarios import make_scenario

    return make_scenario(cfg, "exp1", 1)


@pytest.fixture
def sitl_env() -> Any:
    """Namespace of helpers: running(), mavsdk_client(), LinearWorld, free_udp_port."""

    class Env:
        pass

    env = Env()
    env.running = running  # type: ignore[attr-defined]
    env.client = mavsdk_client  # type: ignore[attr-defined]
    env.LinearWorld = LinearWorld  # type: ignore[attr-defined]
    env.Recorder = Recorder  # type: ignore[attr-defined]
    env.free_udp_port = free_udp_port  # type: ignore[attr-defined]
    env.monotonic = time.monotonic  # type: ignore[attr-defined]
    return env
