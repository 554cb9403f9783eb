"""The vehicle adapter over mavsdk 4.x (the native binding, asyncio API).

Everything mavsdk stops here: callers see arena-frame positions, ``VehicleState`` and
the project's exceptions. mavsdk errors are translated at this edge
(``raise ... from exc``): a rejected command becomes ``CommandRejected``, no answer
``CommandTimeout``, no system ``ConnectionLost``, anything else ``VehicleError``.

Facts this code relies on (shared/MAVLINK.md):

- every blocking mavsdk call runs in the loop's default executor; cancelling the await
  does not cancel the C call, so each command is also bounded by ``asyncio.timeout``;
- ``offboard.start()`` needs a setpoint sent within the last 3 s, so ``start_offboard``
  always sends a fresh one right before; mavsdk then re-sends the last setpoint at
  20 Hz by itself and stops doing so silently when the autopilot leaves OFFBOARD;
- telemetry getters never raise and return defaults (NaN, False, UNKNOWN) before data
  arrives, so health is judged from the streams, not from one read.

Mission time follows the autopilot's ``time_boot_ms``: LOCAL_POSITION_NED arrives through
``MavlinkDirectAsync`` and each one's timestamp goes to the ``on_boot_time`` callback.
"""

from __future__ import annotations

import asyncio
import json
import logging
import math
import time
from collections.abc import AsyncIterator, Awaitable, Callable
from typing import Any, TypeVar

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk, MavsdkError, System
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync, PositionNedYaw
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

from companion.config import ArenaConfig, VehicleConfig
from companion.errors import CommandRejected, CommandTimeout, ConnectionLost, VehicleError
from companion.frames import arena_to_ned, ned_to_arena
from companion.vehicle.state import VehicleState

log = logging.getLogger(__name__)

T = TypeVar("T")

# Refusals worth a retry (CommandRejected). BUSY: mavsdk still has the same command in
# flight (its own retries of an unanswered one); the next try normally goes through.
_REJECTED = {
    "BUSY",
    "COMMAND_DENIED",
    "COMMAND_DENIED_LANDED_STATE_UNKNOWN",
    "COMMAND_DENIED_NOT_LANDED",
    "NO_SETPOINT_SET",
    "UNSUPPORTED",
    "FAILED",
}
_LOST = {"NO_SYSTEM", "CONNECTION_ERROR"}

# Each mavsdk command retries 4 x 0.5 s (2 s) and a PARAM_SET 3 s; bound them a bit above.
COMMAND_TIMEOUT_S = 5.0


def translate_error(exc: MavsdkError, what: str) -> VehicleError:
    """A mavsdk error as one of ours, keeping mavsdk's result name in the message."""
    result = getattr(exc, "result", None)
    name = getattr(result, "name", type(exc).__name__)
    message = f"{what}: {name}"
    if name in _REJECTED:
        return CommandRejected(message)
    if name == "TIMEOUT":
        return CommandTimeout(message)
    if name in _LOST:
        return ConnectionLost(message)
    return VehicleError(f"{what}: {exc}")


class MavsdkVehicle:
    """One autopilot over one mavsdk connection; use ``async with``.

    ``run_telemetry()`` must run (in the caller's TaskGroup) for ``state`` to update.
    """

    def __init__(
        self,
        vehicle_cfg: VehicleConfig,
        arena_cfg: ArenaConfig,
        *,
        on_boot_time: Callable[[float], None] | None = None,
        on_status_text: Callable[[str], None] | None = None,
    ) -> None:
        self._cfg = vehicle_cfg
        self._arena = arena_cfg
        self._on_boot_time = on_boot_time
        self._on_status_text = on_status_text
        self.state = VehicleState()
        self._mavsdk: Mavsdk | None = None
        self._system: System | None = None
        self._telemetry: TelemetryAsync | None = None
        self._action: ActionAsync | None = None
        self._offboard: OffboardAsync | None = None
        self._direct: MavlinkDirectAsync | None = None
        self.yaw_deg = arena_cfg.x_axis_yaw_deg  # face along the arena's x axis
        self.last_setpoint: tuple[float, float, float] | None = None  # arena x, y, height

    # ------------------------------------------------------------------ lifecycle

    async def __aenter__(self) -> MavsdkVehicle:
        return self

    async def __aexit__(self, *exc_info: object) -> None:
        await self.close()

    @property
    def system(self) -> System:
        """The mavsdk System (for sensors that read raw MAVLink); only after connect()."""
        if self._system is None:
            raise VehicleError("not connected")
        return self._system

    async def connect(self) -> None:
        """Open the connection and wait for an autopilot (``connect_timeout_s``)."""
        config = Configuration.create_with_component_type(ComponentType.COMPANION_COMPUTER)
        self._mavsdk = Mavsdk(config)
        url = self._cfg.connection_url
        try:
            await self._mavsdk.add_any_connection(url)
        except MavsdkError as exc:
            raise VehicleError(f"cannot open {url}: {exc}") from exc
        timeout_s = self._cfg.connect_timeout_s
        try:
            async with asyncio.timeout(timeout_s + 5.0):  # mavsdk's own timeout, guarded
                system = await self._mavsdk.first_autopilot(timeout_s=timeout_s)
        except TimeoutError:
            system = None
        if system is None:
            raise ConnectionLost(f"no autopilot heartbeat on {url} within {timeout_s:g} s")
        self._system = system
        self._telemetry = TelemetryAsync(system)
        self._action = ActionAsync(system)
        self._offboard = OffboardAsync(system)
        self._direct = MavlinkDirectAsync(system)
        self.state.connected = True
        self.state.last_heartbeat_wall_s = time.monotonic()
        log.info("connected to an autopilot on %s", url)

    async def close(self) -> None:
        """Release the plugins and the mavsdk instance (idempotent)."""
        for plugin in (self._direct, self._offboard, self._action, self._telemetry):
            if plugin is not None:
                plugin.destroy()
        self._direct = self._offboard = self._action = self._telemetry = None
        if self._mavsdk is not None:
            self._mavsdk.destroy()
            self._mavsdk = None
        self._system = None

    # ------------------------------------------------------------------ telemetry

    async def run_telemetry(self) -> None:
        """Keep ``state`` current from every stream; runs until cancelled.

        A stream that fails is logged and subscribed again a second later, so one broken
        stream never takes the flight down with it (stale data trips the link failsafe).
        """
        tm = self._tm
        streams: list[tuple[str, Callable[[], AsyncIterator[Any]], Callable[[Any], None]]] = [
            ("connection", self.system.is_connected_state, self._on_connected),
            ("position", tm.subscribe_position_velocity_ned, self._on_position),
            ("boot time", self._boot_times, self._on_boot_ms),
            ("battery", tm.subscribe_battery, self._on_battery),
            ("flight mode", tm.subscribe_flight_mode, self._on_mode),
            ("armed", tm.subscribe_armed, self._on_armed),
            ("in air", tm.subscribe_in_air, self._on_in_air),
            ("landed state", tm.subscribe_landed_state, self._on_landed),
            ("health", tm.subscribe_health, self._on_health),
            ("status text", tm.subscribe_status_text, self._on_text),
        ]
        async with asyncio.TaskGroup() as tg:
            for name, subscribe, handle in streams:
                tg.create_task(self._follow(name, subscribe, handle))

    @property
    def _tm(self) -> TelemetryAsync:
        if self._telemetry is None:
            raise VehicleError("not connected")
        return self._telemetry

    @staticmethod
    async def _follow(
        name: str, subscribe: Callable[[], AsyncIterator[Any]], handle: Callable[[Any], None]
    ) -> None:
        while True:
            try:
                async for item in subscribe():
                    handle(item)
            except Exception as exc:  # a telemetry stream must not end the flight
                log.error("telemetry stream %s failed (%s); subscribing again", name, exc)
            await asyncio.sleep(1.0)

    def _on_connected(self, connected: bool) -> None:
        self.state.connected = bool(connected)
        if connected:
            self.state.last_heartbeat_wall_s = time.monotonic()
        log.info("autopilot %s", "connected" if connected else "disconnected")

    def _on_position(self, pv: Any) -> None:
        s = self.state
        s.north_m, s.east_m, s.down_m = pv.position.north_m, pv.position.east_m, pv.position.down_m
        s.vn_mps, s.ve_mps = pv.velocity.north_m_s, pv.velocity.east_m_s
        s.vd_mps = pv.velocity.down_m_s
        s.x_m, s.y_m = ned_to_arena(self._arena, s.north_m, s.east_m)
        s.last_position_wall_s = time.monotonic()

    def _boot_times(self) -> AsyncIterator[Any]:
        """LOCAL_POSITION_NED as raw MAVLink, for its time_boot_ms (the mission clock)."""
        if self._direct is None:
            raise VehicleError("not connected")
        return self._direct.subscribe_message("LOCAL_POSITION_NED")

    def _on_boot_ms(self, message: Any) -> None:
        if message.component_id != 1:
            return
        try:
            boot_ms = json.loads(message.fields_json)["time_boot_ms"]
        except (ValueError, KeyError, TypeError):
            return
        self.state.boot_s = float(boot_ms) / 1000.0
        if self._on_boot_time is not None:
            self._on_boot_time(self.state.boot_s)

    def _on_battery(self, battery: Any) -> None:
        pct = float(battery.remaining_percent)
        # MAVLink's battery_remaining -1 means "not estimated"; mavsdk passes it through.
        known = math.isfinite(pct) and 0.0 <= pct <= 100.0
        self.state.battery_remaining = pct / 100.0 if known else math.nan

    def _on_mode(self, mode: Any) -> None:
        if mode.name != self.state.flight_mode:
            log.info("flight mode %s -> %s", self.state.flight_mode, mode.name)
        self.state.flight_mode = mode.name
        self.state.last_heartbeat_wall_s = time.monotonic()

    def _on_armed(self, armed: bool) -> None:
        self.state.armed = bool(armed)

    def _on_in_air(self, in_air: bool) -> None:
        self.state.in_air = bool(in_air)

    def _on_landed(self, landed: Any) -> None:
        self.state.landed_state = landed.name

    def _on_health(self, health: Any) -> None:
        self.state.local_position_ok = bool(health.is_local_position_ok)
        self.state.home_position_ok = bool(health.is_home_position_ok)
        self.state.armable = bool(health.is_armable)

    def _on_text(self, text: Any) -> None:
        line = f"{text.type.name}: {text.text}"
        self.state.status_texts.append(line)
        del self.state.status_texts[:-50]
        log.info("autopilot says %s", line)
        if self._on_status_text is not None:
            self._on_status_text(line)

    def link_age_s(self) -> float:
        """Wall seconds since the last position from the autopilot."""
        return time.monotonic() - self.state.last_position_wall_s

    async def wait_healthy(self, timeout_s: float) -> None:
        """Wait until ``state.healthy()`` (local position is enough indoors)."""
        try:
            async with asyncio.timeout(timeout_s):
                while not self.state.healthy():
                    await asyncio.sleep(0.05)
        except TimeoutError as exc:
            problems = ", ".join(self.state.health_problems())
            raise VehicleError(f"not healthy after {timeout_s:g} s: {problems}") from exc

    # ------------------------------------------------------------------ commands

    async def _call(self, what: str, call: Callable[[], Awaitable[T]], timeout_s: float) -> T:
        try:
            async with asyncio.timeout(timeout_s):
                return await call()
        except TimeoutError as exc:
            raise CommandTimeout(f"{what}: no answer within {timeout_s:g} s") from exc
        except MavsdkError as exc:
            raise translate_error(exc, what) from exc

    @property
    def _act(self) -> ActionAsync:
        if self._action is None:
            raise VehicleError("not connected")
        return self._action

    @property
    def _off(self) -> OffboardAsync:
        if self._offboard is None:
            raise VehicleError("not connected")
        return self._offboard

    async def arm(self) -> None:
        await self._call("arm", self._act.arm, COMMAND_TIMEOUT_S)

    async def disarm(self) -> None:
        await self._call("disarm", self._act.disarm, COMMAND_TIMEOUT_S)

    async def set_takeoff_altitude(self, height_m: float) -> None:
        act = self._act
        await self._call(
            "set_takeoff_altitude", lambda: act.set_takeoff_altitude(height_m), COMMAND_TIMEOUT_S
        )

    async def takeoff(self) -> None:
        """Action takeoff to the altitude set with ``set_takeoff_altitude``."""
        await self._call("takeoff", self._act.takeoff, COMMAND_TIMEOUT_S)

    async def land(self) -> None:
        await self._call("land", self._act.land, COMMAND_TIMEOUT_S)

    async def hold(self) -> None:
        await self._call("hold", self._act.hold, COMMAND_TIMEOUT_S)

    async def return_to_launch(self) -> None:
        """The autopilot's own RTL: it flies home and lands there by itself."""
        await self._call("return_to_launch", self._act.return_to_launch, COMMAND_TIMEOUT_S)

    def _ned_setpoint(self, x_m: float, y_m: float, height_m: float) -> PositionNedYaw:
        north_m, east_m = arena_to_ned(self._arena, x_m, y_m)
        return PositionNedYaw(north_m, east_m, -height_m, self.yaw_deg)

    async def set_setpoint(self, x_m: float, y_m: float, height_m: float) -> None:
        """Offboard position setpoint in the arena frame (mavsdk re-sends it at 20 Hz)."""
        setpoint = self._ned_setpoint(x_m, y_m, height_m)
        off = self._off
        await self._call("set_position_ned", lambda: off.set_position_ned(setpoint), 2.0)
        self.last_setpoint = (x_m, y_m, height_m)

    async def start_offboard(self, x_m: float, y_m: float, height_m: float) -> None:
        """A fresh setpoint, then OFFBOARD at once (MAVLINK.md §6: within 3 s)."""
        await self.set_setpoint(x_m, y_m, height_m)
        await self._call("offboard start", self._off.start, COMMAND_TIMEOUT_S)

    async def stop_offboard(self) -> None:
        """Stop streaming setpoints; mavsdk switches the autopilot to HOLD."""
        await self._call("offboard stop", self._off.stop, COMMAND_TIMEOUT_S)
