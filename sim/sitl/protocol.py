"""Incoming MAVLink: commands (MAVLINK.md §3), parameters (§5), offboard setpoints (§6),
REQUEST_DATA_STREAM (ArduPilot), PING and TIMESYNC. Everything else is ignored; nothing
here raises on odd input.

A position setpoint with NaN in a field it uses is never applied; it is counted
(``commander.nan_setpoints``) and logged, loudly in the ArduPilot flavour with a STATUSTEXT:
real ArduCopter SITL dies of one (SIGFPE in GUIDED's set_destination), so a test can assert
that the app never sends one.

ACKs go from component 1 to the sender (target_system / target_component = the sender's
ids), on the link the command came in on, right after the HEARTBEAT showing the new state.
A retransmission (``confirmation`` > 0) of a command answered in the last few seconds gets
the same answer again without being executed twice (MAVSDK resends after 0.5 s when an ACK
is lost).
"""

from __future__ import annotations

import logging
import math
import time
from typing import Any, Protocol

from pymavlink.dialects.v20.development import (  # the values, from the dialect
    MAV_CMD_COMPONENT_ARM_DISARM,
    MAV_CMD_DO_CHANGE_SPEED,
    MAV_CMD_DO_REPOSITION,
    MAV_CMD_DO_SET_MODE,
    MAV_CMD_GET_HOME_POSITION,
    MAV_CMD_NAV_LAND,
    MAV_CMD_NAV_RETURN_TO_LAUNCH,
    MAV_CMD_NAV_TAKEOFF,
    MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
    MAV_CMD_REQUEST_MESSAGE,
    MAV_CMD_SET_MESSAGE_INTERVAL,
    MAV_FRAME_BODY_NED,
    MAV_FRAME_GLOBAL_INT,
    MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    MAV_FRAME_LOCAL_NED,
    MAV_RESULT_ACCEPTED,
    MAV_RESULT_DENIED,
    MAV_RESULT_FAILED,
    MAV_RESULT_UNSUPPORTED,
    MAV_SEVERITY_CRITICAL,
)

from sim.sitl.arducopter import ArduCommander
from sim.sitl.commander import FORCE_MAGIC, Commander
from sim.sitl.dynamics import Target
from sim.sitl.faults import FaultState
from sim.sitl.geo import GeoOrigin
from sim.sitl.link import Address, UdpLink
from sim.sitl.params import ParamTable
from sim.sitl.telemetry import MSG_NAMES

_MAX_SETPOINT_M = 1.0e4
_MAX_SETPOINT_MPS = 20.0
_RETRY_MEMORY_S = 3.0

log = logging.getLogger(__name__)


class Host(Protocol):
    """What the handlers need from the autopilot."""

    commander: Commander | ArduCommander
    params: ParamTable
    faults: FaultState
    origin: GeoOrigin
    airframe_xy_speed_mps: float

    def now(self) -> tuple[float, float]:
        """(simulated s, wall s) since start."""
        ...

    def reply(self, link: UdpLink, msg: Any) -> None: ...

    def publish_state_change(self) -> None:
        """Send HEARTBEAT (etc.) now if arming, mode, landed state or failsafe changed."""
        ...

    def broadcast(self, msg: Any) -> None: ...

    def send_message_now(self, link: UdpLink, name: str) -> bool | None:
        """True sent, False not a message this autopilot has, None not available yet."""
        ...

    def request_data_stream(
        self, link: UdpLink, stream_id: int, rate_hz: int, start: bool
    ) -> None: ...

    def announce(self, severity: int, text: str) -> None: ...

    def set_message_interval(self, link: UdpLink, msg_id: int, interval_us: float) -> bool: ...

    def command_ack(self, command: int, result: int, sysid: int, compid: int) -> Any: ...

    def param_value(self, name: str) -> Any: ...

    def ping_reply(self, msg: Any) -> Any: ...

    def mission_count(self, request: Any) -> Any: ...

    def timesync_reply(self, ts1: int) -> Any: ...


def _finite(*values: float) -> bool:
    return all(isinstance(v, float | int) and math.isfinite(v) for v in values)


def _for_us(msg: Any) -> bool:
    return getattr(msg, "target_system", 0) in (0, 1) and getattr(msg, "target_component", 0) in (
        0,
        1,
    )


class MessageHandler:
    """Dispatches each received message to the commander / parameter table / link."""

    def __init__(self, host: Host) -> None:
        self.host = host
        self._answered: dict[tuple[int, int, int], tuple[int, float]] = {}
        self._dispatch = {
            "COMMAND_LONG": self._command,
            "COMMAND_INT": self._command,
            "PARAM_SET": self._param_set,
            "PARAM_REQUEST_READ": self._param_read,
            "PARAM_REQUEST_LIST": self._param_list,
            "SET_POSITION_TARGET_LOCAL_NED": self._setpoint_local,
            "SET_POSITION_TARGET_GLOBAL_INT": self._setpoint_global,
            "MISSION_REQUEST_LIST": self._mission_list,
            "REQUEST_DATA_STREAM": self._data_stream,
            "PING": self._ping,
            "TIMESYNC": self._timesync,
        }

    def handle(self, msg: Any, link: UdpLink, addr: Address) -> None:
        handler = self._dispatch.get(msg.get_type())
        if handler is not None:
            handler(msg, link)

    # ---------------------------------------------------------------- commands
    def _command(self, msg: Any, link: UdpLink) -> None:
        if not _for_us(msg):
            return
        sysid, compid = msg.get_srcSystem(), msg.get_srcComponent()
        key = (sysid, compid, int(msg.command))
        now_wall = time.monotonic()
        cached = self._answered.get(key)
        retry = getattr(msg, "confirmation", 0) > 0
        if retry and cached is not None and now_wall - cached[1] < _RETRY_MEMORY_S:
            result = cached[0]
        else:
            result = self._execute(msg, link)
        self._answered[key] = (result, now_wall)
        # The new state's HEARTBEAT goes out before the ACK, so when a client's command call
        # returns, its telemetry already shows the new mode / arming state.
        self.host.publish_state_change()
        self.host.reply(link, self.host.command_ack(int(msg.command), result, sysid, compid))

    def _params(self, msg: Any) -> list[float]:
        if msg.get_type() == "COMMAND_INT":
            return [
                msg.param1,
                msg.param2,
                msg.param3,
                msg.param4,
                float(msg.x),
                float(msg.y),
                float(msg.z),
            ]
        return [msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7]

    def _execute(self, msg: Any, link: UdpLink) -> int:
        cmd = int(msg.command)
        p = self._params(msg)
        c = self.host.commander
        now_s, wall_s = self.host.now()
        if cmd == MAV_CMD_COMPONENT_ARM_DISARM:
            if p[0] == 1.0:
                return c.request_arm(now_s, wall_s)
            if p[0] == 0.0:
                return c.request_disarm(force=p[1] == FORCE_MAGIC)
            return MAV_RESULT_DENIED
        if cmd == MAV_CMD_DO_SET_MODE:
            return c.request_mode_command(p, now_s, wall_s)
        if cmd == MAV_CMD_NAV_TAKEOFF:
            return c.request_takeoff_command(p[6], self.host.origin.alt_m)
        if cmd == MAV_CMD_NAV_LAND:
            return c.request_land()
        if cmd == MAV_CMD_NAV_RETURN_TO_LAUNCH:
            return c.request_rtl()
        if cmd == MAV_CMD_DO_CHANGE_SPEED:
            return self._change_speed(p[1])
        if cmd == MAV_CMD_DO_REPOSITION:
            return self._reposition(msg, p)
        if cmd == MAV_CMD_SET_MESSAGE_INTERVAL:
            if not _finite(p[0], p[1]):
                return MAV_RESULT_DENIED
            ok = self.host.set_message_interval(link, int(p[0]), p[1])
            return MAV_RESULT_ACCEPTED if ok else MAV_RESULT_DENIED
        if cmd in (
            MAV_CMD_REQUEST_MESSAGE,
            MAV_CMD_GET_HOME_POSITION,
            MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
        ):
            if cmd == MAV_CMD_GET_HOME_POSITION:
                name: str | None = "HOME_POSITION"
            elif cmd == MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
                name = "AUTOPILOT_VERSION"
            else:
                name = MSG_NAMES.get(int(p[0])) if _finite(p[0]) and 0 <= p[0] < 1e6 else None
            sent = None if name is None else self.host.send_message_now(link, name)
            if sent is None and name is not None:
                return MAV_RESULT_FAILED  # e.g. HOME_POSITION before there is a home
            return MAV_RESULT_ACCEPTED if sent else MAV_RESULT_UNSUPPORTED
        return MAV_RESULT_UNSUPPORTED

    def _reposition(self, msg: Any, p: list[float]) -> int:
        """p5/p6 latitude/longitude (COMMAND_INT: degE7 in x/y), p7 altitude AMSL."""
        if msg.get_type() == "COMMAND_INT":
            lat, lon = p[4] / 1e7, p[5] / 1e7
        else:
            lat, lon = p[4], p[5]
        if not (_finite(lat, lon) and abs(lat) <= 90.0 and abs(lon) <= 180.0):
            return MAV_RESULT_DENIED
        alt = p[6] if _finite(p[6]) else math.nan
        n, e, d = self.host.origin.to_ned(lat, lon, alt if math.isfinite(alt) else 0.0)
        if max(abs(n), abs(e)) > _MAX_SETPOINT_M:
            return MAV_RESULT_DENIED
        return self.host.commander.request_reposition((n, e, d if math.isfinite(alt) else math.nan))

    def _change_speed(self, speed_mps: float) -> int:
        airframe = self.host.airframe_xy_speed_mps
        if not _finite(speed_mps):
            return MAV_RESULT_DENIED
        value = airframe if speed_mps <= 0.0 else min(speed_mps, airframe)
        name, unit_mps = self.host.commander.speed_param
        self.host.params.set_value(name, value / unit_mps)
        return MAV_RESULT_ACCEPTED

    # ---------------------------------------------------------------- parameters
    @staticmethod
    def _param_name(raw: Any) -> str:
        name = raw.decode("utf-8", "replace") if isinstance(raw, bytes) else str(raw)
        return name.split("\x00", 1)[0]

    def _param_set(self, msg: Any, link: UdpLink) -> None:
        if not _for_us(msg):
            return
        name = self._param_name(msg.param_id)
        if self.host.params.set_from_wire(name, float(msg.param_value)) is not None:
            self.host.broadcast(self.host.param_value(name))

    def _param_read(self, msg: Any, link: UdpLink) -> None:
        if not _for_us(msg):
            return
        if msg.param_index >= 0:
            param = self.host.params.by_index(int(msg.param_index))
        else:
            param = self.host.params.by_name(self._param_name(msg.param_id))
        if param is not None:
            self.host.reply(link, self.host.param_value(param.name))

    def _param_list(self, msg: Any, link: UdpLink) -> None:
        if not _for_us(msg):
            return
        for param in self.host.params.all():
            self.host.reply(link, self.host.param_value(param.name))

    # ---------------------------------------------------------------- setpoints
    def _setpoints_dropped(self) -> bool:
        return self.host.faults.active(self.host.faults.drop_setpoints, self.host.now()[0])

    def _setpoint_local(self, msg: Any, link: UdpLink) -> None:
        if msg.target_system not in (0, 1) or self._setpoints_dropped():
            return
        if has_nan_position(msg):
            self._nan_setpoint(msg)
            return
        target = local_target(msg, self.host.commander.dyn.yaw_rad)
        if target is not None:
            self.host.commander.on_setpoint(target, *self.host.now())

    def _nan_setpoint(self, msg: Any) -> None:
        c = self.host.commander
        c.nan_setpoints += 1
        xyz = (msg.x, msg.y, msg.z)
        if isinstance(c, ArduCommander):
            if c.nan_setpoints in (1, 10, 100) or c.nan_setpoints % 1000 == 0:
                log.error(
                    "sitl: NaN position setpoint %s rejected (%d so far); real ArduPilot "
                    "SITL crashes on one",
                    xyz,
                    c.nan_setpoints,
                )
                self.host.announce(MAV_SEVERITY_CRITICAL, "NaN setpoint rejected (crashes AP)")
        elif c.nan_setpoints in (1, 100) or c.nan_setpoints % 1000 == 0:
            log.warning("sitl: NaN position setpoint %s ignored (%d)", xyz, c.nan_setpoints)

    def _data_stream(self, msg: Any, link: UdpLink) -> None:
        if _for_us(msg):
            self.host.request_data_stream(
                link, int(msg.req_stream_id), int(msg.req_message_rate), bool(msg.start_stop)
            )

    def _setpoint_global(self, msg: Any, link: UdpLink) -> None:
        if self._setpoints_dropped() or msg.target_system not in (0, 1):
            return
        if msg.coordinate_frame not in (MAV_FRAME_GLOBAL_INT, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
            return
        if msg.type_mask & 0b111:
            return  # only full position setpoints
        lat, lon, alt = msg.lat_int / 1e7, msg.lon_int / 1e7, float(msg.alt)
        if not (_finite(alt) and abs(lat) <= 90 and abs(lon) <= 180):
            return
        if msg.coordinate_frame == MAV_FRAME_GLOBAL_RELATIVE_ALT_INT:
            alt += self.host.origin.alt_m - self.host.commander.home_ned[2]
        n, e, d = self.host.origin.to_ned(lat, lon, alt)
        if max(abs(n), abs(e), abs(d)) > _MAX_SETPOINT_M:
            return
        yaw = msg.yaw if not msg.type_mask & 0x400 and _finite(msg.yaw) else None
        self.host.commander.on_setpoint(
            Target(position_ned=(n, e, d), yaw_rad=yaw), *self.host.now()
        )

    # ---------------------------------------------------------------- mission
    def _mission_list(self, msg: Any, link: UdpLink) -> None:
        """No mission on board: MISSION_COUNT 0 (ground stations ask on connect)."""
        if _for_us(msg):
            self.host.reply(link, self.host.mission_count(msg))

    # ---------------------------------------------------------------- link
    def _ping(self, msg: Any, link: UdpLink) -> None:
        if msg.target_system == 0 and msg.target_component == 0:
            self.host.reply(link, self.host.ping_reply(msg))

    def _timesync(self, msg: Any, link: UdpLink) -> None:
        if msg.tc1 == 0:
            self.host.reply(link, self.host.timesync_reply(int(msg.ts1)))


def has_nan_position(msg: Any) -> bool:
    """A SET_POSITION_TARGET_LOCAL_NED whose used x/y/z holds a NaN."""
    mask = int(msg.type_mask)
    return any(
        not mask & (1 << i) and isinstance(v, float) and math.isnan(v)
        for i, v in enumerate((msg.x, msg.y, msg.z))
    )


def local_target(msg: Any, yaw_rad: float) -> Target | None:
    """SET_POSITION_TARGET_LOCAL_NED -> Target; None when unusable (frame, NaN, out of range).

    type_mask bits set = ignore: 0-2 position x/y/z, 3-5 velocity, 6-8 acceleration,
    10 yaw, 11 yaw rate (MAVSDK's position setpoint is 2552 = use x, y, z, yaw).
    """
    mask = int(msg.type_mask)
    frame = int(msg.coordinate_frame)
    if frame not in (MAV_FRAME_LOCAL_NED, MAV_FRAME_BODY_NED):
        return None
    pos_vals = (msg.x, msg.y, msg.z)
    vel_vals = (msg.vx, msg.vy, msg.vz)
    pos_used = [not mask & (1 << i) for i in range(3)]
    vel_used = [not mask & (1 << (3 + i)) for i in range(3)]
    if not any(pos_used) and not any(vel_used):
        return None
    for used, value, limit in (
        *((u, v, _MAX_SETPOINT_M) for u, v in zip(pos_used, pos_vals, strict=True)),
        *((u, v, _MAX_SETPOINT_MPS) for u, v in zip(vel_used, vel_vals, strict=True)),
    ):
        if used and not (_finite(value) and abs(value) <= limit):
            return None
    position = None
    if any(pos_used):
        if frame != MAV_FRAME_LOCAL_NED:
            return None  # body-frame positions: not supported
        position = tuple(v if u else math.nan for u, v in zip(pos_used, pos_vals, strict=True))
    velocity = None
    if any(vel_used):
        vx, vy, vz = (v if u else 0.0 for u, v in zip(vel_used, vel_vals, strict=True))
        if frame == MAV_FRAME_BODY_NED:
            c, s = math.cos(yaw_rad), math.sin(yaw_rad)
            vx, vy = vx * c - vy * s, vx * s + vy * c
        velocity = (vx, vy, vz)
    yaw = msg.yaw if not mask & 0x400 and _finite(msg.yaw) else None
    yaw_rate = msg.yaw_rate if not mask & 0x800 and _finite(msg.yaw_rate) else None
    return Target(
        position_ned=position,  # type: ignore[arg-type]
        velocity_ned=velocity,
        yaw_rad=yaw,
        yaw_rate_radps=yaw_rate,
    )
