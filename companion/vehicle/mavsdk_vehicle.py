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

What differs between PX4 and ArduPilot lives in ``companion.vehicle.autopilots``; the
adapter detects the autopilot at connect and asks it for every message it needs
(SET_MESSAGE_INTERVAL), so ArduPilot flies with its default ``SRn_*`` of 0. Height is
above the take-off point (``companion.vehicle.height``) and setpoints are sent against
it; a setpoint with a NaN in it is never sent (one crashes ArduCopter SITL).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import math
import time
from collections.abc import AsyncIterator, Awaitable, Callable
from typing import Any, TypeVar

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk, MavsdkError, System
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync, MavlinkMessage
from mavsdk.asyncio.plugins.offboard import OffboardAsync, PositionNedYaw, VelocityNedYaw
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

from companion.config import ArenaConfig, VehicleConfig
from companion.errors import CommandRejected, CommandTimeout, ConnectionLost, VehicleError
from companion.frames import arena_to_ned, arena_vector_to_ned, ned_to_arena
from companion.vehicle.autopilots import (
    PX4_RATES_HZ,
    SPEED_PARAMS,
    TELEMETRY_RATES_HZ,
    arducopter_mode_name,
    hold_after_landing,
)
from companion.vehicle.height import HeightDatum
from companion.vehicle.state import ARDUPILOT, PX4, VehicleState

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
PARAM_LIST_TIMEOUT_S = 30.0  # PARAM_REQUEST_LIST: PX4 has about 900 parameters
MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_CMD_DO_SET_MODE = 176
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
ARDUCOPTER_STABILIZE = 0
MAV_RESULT_ACCEPTED = 0
MAV_SENSOR_ROTATION_PITCH_270 = 25  # a DISTANCE_SENSOR looking down
GPS_FIX_3D = 3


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
        self._param: ParamAsync | None = None
        self._system_id = 1
        self._datum = HeightDatum()
        self._saved_params: list[tuple[str, float, bool]] = []  # name, value, is_int
        self._rates_wanted = asyncio.Event()  # (re)connected: ask for the telemetry rates
        self.yaw_deg = arena_cfg.x_axis_yaw_deg  # face along the arena's x axis
        self.last_setpoint: tuple[float, float, float] | None = None  # arena x, y, height
        self.last_velocity_xy: tuple[float, float] = (0.0, 0.0)  # its feed-forward (arena)
        self.rate_results: dict[str, str] = {}  # message -> what the autopilot answered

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
        self._param = ParamAsync(system)
        try:
            self.state.autopilot = (await system.autopilot_type()).name
            self._system_id = int(await system.get_system_id())
        except MavsdkError as exc:  # never seen; the PX4 rules then apply
            log.warning("autopilot type unknown: %s", exc)
        self.state.connected = True
        self.state.last_heartbeat_wall_s = time.monotonic()
        self._rates_wanted.set()
        log.info("connected to an autopilot (%s) on %s", self.state.autopilot, url)

    async def close(self) -> None:
        """Restore what the mission changed, release the plugins and mavsdk (idempotent)."""
        if self._saved_params and self._param is not None:
            with contextlib.suppress(VehicleError):
                await self.restore_params()
        for plugin in (self._param, self._direct, self._offboard, self._action, self._telemetry):
            if plugin is not None:
                plugin.destroy()
        self._param = None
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
            ("relative altitude", tm.subscribe_position, self._on_global_position),
            ("boot time", lambda: self._raw("LOCAL_POSITION_NED"), self._on_boot_ms),
            ("heartbeat", lambda: self._raw("HEARTBEAT"), self._on_heartbeat),
            ("sys status", lambda: self._raw("SYS_STATUS"), self._on_seen),
            ("gps", lambda: self._raw("GPS_RAW_INT"), self._on_gps_raw),
            ("battery", tm.subscribe_battery, self._on_battery),
            ("armed", tm.subscribe_armed, self._on_armed),
            ("in air", tm.subscribe_in_air, self._on_in_air),
            ("landed state", tm.subscribe_landed_state, self._on_landed),
            ("health", tm.subscribe_health, self._on_health),
            ("status text", tm.subscribe_status_text, self._on_text),
        ]
        if self.state.autopilot != ARDUPILOT:  # there the heartbeat's custom_mode is read
            streams.append(("flight mode", tm.subscribe_flight_mode, self._on_mode))
        if self.state.autopilot == PX4:
            streams.append(("estimator", lambda: self._raw("ESTIMATOR_STATUS"), self._on_estimator))
        if self._cfg.height_source == "distance_sensor":
            streams.append(("distance", tm.subscribe_distance_sensor, self._on_distance))
        async with asyncio.TaskGroup() as tg:
            tg.create_task(self._keep_rates())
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
        was = self.state.connected
        self.state.connected = bool(connected)
        if connected:
            self.state.last_heartbeat_wall_s = time.monotonic()
            if not was:
                self._rates_wanted.set()  # an autopilot that rebooted forgot our rates
        log.info("autopilot %s", "connected" if connected else "disconnected")

    # ---------------------------------------------------------------- telemetry rates

    async def _keep_rates(self) -> None:
        """Ask for every needed message's rate at connect and again after a reconnect."""
        while True:
            await self._rates_wanted.wait()
            self._rates_wanted.clear()
            await self.request_rates()

    async def request_rates(self) -> None:
        """SET_MESSAGE_INTERVAL for each needed message; a refusal is logged, not fatal
        (PX4 already streams them; ArduPilot needs the request unless its SRn_* are set)."""
        wanted = dict(TELEMETRY_RATES_HZ)
        if self.state.autopilot == PX4:
            wanted |= PX4_RATES_HZ
        for name, (msg_id, hz) in wanted.items():
            self.rate_results[name] = await self._set_message_interval(msg_id, hz)
        refused = {k: v for k, v in self.rate_results.items() if v != "ACCEPTED"}
        if refused:
            log.warning("telemetry rates not accepted: %s", refused)
        else:
            log.info("telemetry rates accepted for %s", ", ".join(self.rate_results))

    async def _set_message_interval(self, msg_id: int, hz: float) -> str:
        return await self._command_long(MAV_CMD_SET_MESSAGE_INTERVAL, float(msg_id), 1e6 / hz)

    async def _command_long(self, command_id: int, *args: float) -> str:
        """A COMMAND_LONG through mavlink_direct (unset params 0); "ACCEPTED" or what the
        autopilot answered instead."""
        if self._direct is None:
            return "not connected"
        params = {f"param{i}": 0.0 for i in range(1, 8)}
        params |= {f"param{i}": float(v) for i, v in enumerate(args, start=1)}
        fields = {
            "target_system": self._system_id,
            "target_component": 1,
            "command": command_id,
            "confirmation": 0,
            **params,
        }
        command = MavlinkMessage(
            message_name="COMMAND_LONG",
            system_id=0,
            component_id=0,
            target_system_id=self._system_id,
            target_component_id=1,
            fields_json=json.dumps(fields),
        )
        direct = self._direct
        try:
            async with asyncio.timeout(COMMAND_TIMEOUT_S):
                ack = await direct.send_command(command)
            result = json.loads(ack.fields_json or "{}").get("result")
        except (TimeoutError, MavsdkError, ValueError) as exc:
            return f"no answer ({type(exc).__name__})"
        if result is None:
            return "no answer"
        return "ACCEPTED" if result == MAV_RESULT_ACCEPTED else f"MAV_RESULT {result}"

    # ---------------------------------------------------------------- streams

    def _raw(self, name: str) -> AsyncIterator[Any]:
        """One MAVLink message as raw JSON (mavsdk's mavlink_direct)."""
        if self._direct is None:
            raise VehicleError("not connected")
        return self._direct.subscribe_message(name)

    @staticmethod
    def _fields(message: Any) -> dict[str, Any] | None:
        """The autopilot's (component 1) message fields, or None."""
        if message.component_id != 1:
            return None
        try:
            fields = json.loads(message.fields_json)
        except (ValueError, TypeError):
            return None
        return fields if isinstance(fields, dict) else None

    def _on_seen(self, message: Any) -> None:
        if message.component_id == 1:
            self.state.seen.add(message.message_name)

    def _on_position(self, pv: Any) -> None:
        s = self.state
        s.north_m, s.east_m, s.down_m = pv.position.north_m, pv.position.east_m, pv.position.down_m
        s.vn_mps, s.ve_mps = pv.velocity.north_m_s, pv.velocity.east_m_s
        s.vd_mps = pv.velocity.down_m_s
        s.x_m, s.y_m = ned_to_arena(self._arena, s.north_m, s.east_m)
        now = time.monotonic()
        s.last_position_wall_s = now
        self._datum.on_down(float(s.down_m), now)

    def _on_global_position(self, position: Any) -> None:
        rel = float(position.relative_altitude_m)
        if not math.isfinite(rel):
            return
        self.state.seen.add("GLOBAL_POSITION_INT")
        self.state.relative_alt_m = rel
        self._update_height()

    def _on_distance(self, sensor: Any) -> None:
        d = float(sensor.current_distance_m)
        lo, hi = float(sensor.minimum_distance_m), float(sensor.maximum_distance_m)
        in_range = math.isfinite(d) and (not math.isfinite(lo) or d > lo)
        in_range = in_range and (not math.isfinite(hi) or d < hi)
        self.state.distance_m = d if in_range else math.nan
        self._update_height()

    def _update_height(self) -> None:
        """Height from the configured source (relative altitude where the sensor is out of
        range), and one datum sample paired with the latest local down."""
        s = self.state
        if self._cfg.height_source == "distance_sensor" and math.isfinite(s.distance_m):
            s.height_m, s.height_source = s.distance_m, "distance_sensor"
        elif math.isfinite(s.relative_alt_m):
            s.height_m, s.height_source = s.relative_alt_m, "relative_altitude"
        else:
            return
        self._datum.on_height(s.height_m, time.monotonic())
        s.ground_down_m = self._datum.ground_down_m

    def _on_boot_ms(self, message: Any) -> None:
        fields = self._fields(message)
        if fields is None or "time_boot_ms" not in fields:
            return
        self.state.seen.add("LOCAL_POSITION_NED")
        self.state.boot_s = float(fields["time_boot_ms"]) / 1000.0
        if self._on_boot_time is not None:
            self._on_boot_time(self.state.boot_s)

    def _on_heartbeat(self, message: Any) -> None:
        fields = self._fields(message)
        if fields is None:
            return
        self.state.seen.add("HEARTBEAT")
        if self.state.autopilot == ARDUPILOT and "custom_mode" in fields:
            self._set_mode(arducopter_mode_name(int(fields["custom_mode"])))

    def _on_estimator(self, message: Any) -> None:
        fields = self._fields(message)
        if fields is None:
            return
        acc = fields.get("pos_horiz_accuracy")
        if isinstance(acc, int | float) and math.isfinite(acc) and acc > 0.0:
            self.state.h_accuracy_m = float(acc)
            self.state.h_accuracy_source = "ESTIMATOR_STATUS.pos_horiz_accuracy"

    def _on_gps_raw(self, message: Any) -> None:
        """GPS accuracy, used only where the estimator reports none (ArduPilot).

        Never on PX4: there GPS_RAW_INT is the receiver's own fix, not what the estimator
        fuses. Real PX4 SIH with an indoor feed kept a 3D fix of eph 0.9 m at 8 Hz while
        ESTIMATOR_STATUS (1 Hz) said 0.02 m; read first, it refused a second mission."""
        fields = self._fields(message)
        if fields is None or self.state.autopilot == PX4:
            return
        if int(fields.get("fix_type") or 0) < GPS_FIX_3D:
            return
        h_acc_mm = fields.get("h_acc") or 0
        eph_cm = fields.get("eph") or 65535
        if h_acc_mm > 0:
            self.state.h_accuracy_m = h_acc_mm / 1000.0
            self.state.h_accuracy_source = "GPS_RAW_INT.h_acc"
        elif eph_cm < 65535:
            self.state.h_accuracy_m = eph_cm / 100.0
            self.state.h_accuracy_source = "GPS_RAW_INT.eph"

    def _on_battery(self, battery: Any) -> None:
        pct = float(battery.remaining_percent)
        # MAVLink's battery_remaining -1 means "not estimated"; mavsdk passes it through.
        known = math.isfinite(pct) and 0.0 <= pct <= 100.0
        self.state.battery_remaining = pct / 100.0 if known else math.nan

    def _on_mode(self, mode: Any) -> None:
        self._set_mode(mode.name)

    def _set_mode(self, name: str) -> None:
        if name != self.state.flight_mode:
            log.info("flight mode %s -> %s", self.state.flight_mode, name)
        self.state.flight_mode = name
        self.state.last_heartbeat_wall_s = time.monotonic()

    def _on_armed(self, armed: bool) -> None:
        self.state.armed = bool(armed)

    def _on_in_air(self, in_air: bool) -> None:
        self.state.in_air = bool(in_air)

    def _on_landed(self, landed: Any) -> None:
        self.state.landed_state = landed.name
        if landed.name != "UNKNOWN":
            self.state.seen.add("EXTENDED_SYS_STATE")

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
        """Wait until ``state.healthy()`` (local position is enough indoors); on timeout
        the error names what never arrived and which checks still fail."""
        try:
            async with asyncio.timeout(timeout_s):
                while not self.state.healthy():
                    await asyncio.sleep(0.05)
        except TimeoutError as exc:
            problems = "; ".join(self.state.health_problems())
            refused = [k for k, v in self.rate_results.items() if v != "ACCEPTED"]
            hint = ""
            if refused:
                hint = f" (telemetry rate requests not accepted for {', '.join(refused)}"
                if self.state.autopilot == ARDUPILOT:
                    hint += ": set the link's SRn_* stream rates on the ArduPilot"
                hint += ")"
            texts = self.state.status_texts[-3:]
            said = f"; the autopilot said: {' | '.join(texts)}" if texts else ""
            message = f"not healthy after {timeout_s:g} s: {problems}{hint}{said}"
            raise VehicleError(message) from exc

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
        """The NED setpoint; never one with a NaN (ArduCopter SITL dies of it: SIGFPE)."""
        north_m, east_m = arena_to_ned(self._arena, x_m, y_m)
        down_m = self.state.ground_down_m - height_m
        values = (north_m, east_m, down_m, self.yaw_deg)
        if not all(math.isfinite(v) for v in values):
            raise VehicleError(
                f"refusing a setpoint that is not finite: x={x_m}, y={y_m}, height={height_m},"
                f" take-off datum {self.state.ground_down_m} (no height above take-off yet?)"
            )
        return PositionNedYaw(north_m, east_m, down_m, self.yaw_deg)

    async def set_setpoint(
        self, x_m: float, y_m: float, height_m: float, velocity_xy: tuple[float, float] = (0.0, 0.0)
    ) -> None:
        """Offboard position setpoint in the arena frame (mavsdk re-sends it at 20 Hz), with
        ``velocity_xy`` (arena frame, m/s) as the velocity feed-forward when not zero."""
        setpoint = self._ned_setpoint(x_m, y_m, height_m)
        off = self._off
        if velocity_xy == (0.0, 0.0):
            await self._call("set_position_ned", lambda: off.set_position_ned(setpoint), 2.0)
        else:
            north, east = arena_vector_to_ned(self._arena, *velocity_xy)
            if not (math.isfinite(north) and math.isfinite(east)):
                raise VehicleError(f"refusing a feed-forward that is not finite: {velocity_xy}")
            ff = VelocityNedYaw(north, east, 0.0, self.yaw_deg)
            send = off.set_position_velocity_ned
            await self._call("set_position_velocity_ned", lambda: send(setpoint, ff), 2.0)
        self.last_setpoint = (x_m, y_m, height_m)
        self.last_velocity_xy = velocity_xy

    async def start_offboard(self, x_m: float, y_m: float, height_m: float) -> None:
        """A fresh setpoint, then OFFBOARD at once (MAVLINK.md §6: within 3 s)."""
        await self.set_setpoint(x_m, y_m, height_m)
        await self._call("offboard start", self._off.start, COMMAND_TIMEOUT_S)

    async def stop_offboard(self) -> None:
        """Stop streaming setpoints; mavsdk switches the autopilot to HOLD."""
        await self._call("offboard stop", self._off.stop, COMMAND_TIMEOUT_S)

    # ------------------------------------------------------------------ the mission's settings

    def place_arena(self, arena: ArenaConfig) -> None:
        """Fly in ``arena`` from now on (``[arena] origin = "vehicle"`` moves its origin)."""
        self._arena = arena
        s = self.state
        if math.isfinite(s.north_m) and math.isfinite(s.east_m):
            s.x_m, s.y_m = ned_to_arena(arena, s.north_m, s.east_m)

    @property
    def _params(self) -> ParamAsync:
        if self._param is None:
            raise VehicleError("not connected")
        return self._param

    async def limit_speed(self, speed_mps: float) -> str:
        """Set the autopilot's horizontal speed limit to ``speed_mps`` (saving the values to
        restore); returns what was set. VehicleError if the autopilot has none we know."""
        specs = SPEED_PARAMS.get(self.state.autopilot, ())
        if not specs:
            raise VehicleError(f"no known speed parameter on a {self.state.autopilot} autopilot")
        present = await self._read_params([spec.name for spec in specs])
        done = []
        for spec in specs:
            if spec.name not in present:
                if spec.limit:
                    raise VehicleError(f"the autopilot has no {spec.name}")
                continue
            value, is_int = present[spec.name]
            self._saved_params.append((spec.name, value, is_int))
            if spec.limit:
                target = max(spec.minimum, speed_mps * spec.per_mps)
                await self._set_param(spec.name, target, is_int)
                done.append(f"{spec.name} {value:g} -> {target:g}")
        return ", ".join(done)

    async def _read_params(self, names: list[str]) -> dict[str, tuple[float, bool]]:
        """The named parameters that exist: value and whether it is an integer one.

        With more than one name, PARAM_REQUEST_LIST once (an absent name costs a 3 s
        timeout each when read one by one); with one, read it."""
        params = self._params
        found: dict[str, tuple[float, bool]] = {}
        if len(names) == 1:
            name = names[0]
            try:
                found[name] = (float(await self._call_param(name, params)), False)
            except CommandRejected:
                value = await self._call(
                    f"get {name}", lambda: params.get_param_int(name), COMMAND_TIMEOUT_S
                )
                found[name] = (float(value), True)
            return found
        every = await self._call("get_all_params", params.get_all_params, PARAM_LIST_TIMEOUT_S)
        for p in every.float_params:
            if p.name in names:
                found[p.name] = (float(p.value), False)
        for p in every.int_params:
            if p.name in names:
                found[p.name] = (float(p.value), True)
        return found

    async def _call_param(self, name: str, params: ParamAsync) -> float:
        try:
            return float(
                await self._call(
                    f"get {name}", lambda: params.get_param_float(name), COMMAND_TIMEOUT_S
                )
            )
        except VehicleError as exc:
            if "WRONG_TYPE" in str(exc):
                raise CommandRejected(str(exc)) from exc
            raise

    async def _set_param(self, name: str, value: float, is_int: bool) -> None:
        params = self._params
        if is_int:
            await self._call(
                f"set {name}", lambda: params.set_param_int(name, round(value)), COMMAND_TIMEOUT_S
            )
        else:
            await self._call(
                f"set {name}", lambda: params.set_param_float(name, value), COMMAND_TIMEOUT_S
            )

    async def restore_params(self) -> list[str]:
        """Put back every parameter the mission changed (in the order saved); returns the
        names restored. Raises VehicleError naming the ones that could not be."""
        failed: list[str] = []
        restored: list[str] = []
        for name, value, is_int in self._saved_params:
            try:
                await self._set_param(name, value, is_int)
                restored.append(name)
            except VehicleError as exc:
                failed.append(f"{name} = {value:g} ({exc})")
        self._saved_params = []
        if failed:
            raise VehicleError("could not restore " + "; ".join(failed))
        return restored

    async def ready_to_arm_again(self) -> str | None:
        """After landing: leave the autopilot where the next mission can arm; the mode set.

        PX4 keeps OFFBOARD as its intended mode and refuses to arm: HOLD. ArduCopter stays
        in LAND, and mavsdk's arm() from LAND first sets BRAKE, which ArduCopter does not
        arm in: STABILIZE, the mode it boots in (mavsdk's takeoff sets GUIDED itself)."""
        if hold_after_landing(self.state.autopilot):
            await self.hold()
            return "HOLD"
        if self.state.autopilot == ARDUPILOT:
            result = await self._command_long(
                MAV_CMD_DO_SET_MODE, MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, ARDUCOPTER_STABILIZE
            )
            if result != "ACCEPTED":
                raise CommandRejected(f"set mode STABILIZE: {result}")
            return "STABILIZED"
        return None
