"""What the companion knows about the vehicle right now, in our own terms (no mavsdk types).

The adapter keeps one ``VehicleState`` up to date from its telemetry streams; the
mission runner reads it every tick. Positions are in both the autopilot's local NED
frame and the arena frame; flight modes and landed states are the upper-case names
mavsdk uses (``"OFFBOARD"``, ``"HOLD"``, ``"ON_GROUND"``), so nothing downstream
imports mavsdk. On ArduPilot the adapter names the modes itself from the heartbeat
(``companion.vehicle.autopilots``): GUIDED is ``OFFBOARD``, BRAKE ``HOLD``, and LOITER
stays ``LOITER`` (a pilot's mode, where mavsdk would say HOLD).

Height is above the take-off point (the autopilot's home), from its relative altitude or
a distance sensor, never the local NED z: that z has a boot-to-boot bias on a real PX4
(-0.6 to +0.76 m measured, REAL_AUTOPILOTS.md). ``ground_down_m`` is where that height
is zero in local NED (the datum setpoints are sent against).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

OFFBOARD = "OFFBOARD"
HOLD = "HOLD"
LAND = "LAND"
TAKEOFF = "TAKEOFF"
ON_GROUND = "ON_GROUND"
IN_AIR = "IN_AIR"
OFF_THE_GROUND = frozenset({IN_AIR, "TAKEOFF"})  # landed states of a flying vehicle

PX4 = "PX4"
ARDUPILOT = "ARDUPILOT"

#: The messages health needs, each with what it feeds (for "no X received" messages).
NEEDED_MESSAGES: dict[str, str] = {
    "HEARTBEAT": "mode and armed state",
    "SYS_STATUS": "sensor health and armable",
    "LOCAL_POSITION_NED": "position and mission time",
    "GLOBAL_POSITION_INT": "height above take-off (relative altitude)",
    "EXTENDED_SYS_STATE": "landed state",
}


@dataclass(slots=True)
class VehicleState:
    """A live snapshot; ``*_wall_s`` fields are ``time.monotonic()`` of the last update."""

    connected: bool = False
    autopilot: str = "UNKNOWN"  # PX4, ARDUPILOT, GENERIC (mavsdk's detection)
    north_m: float = math.nan
    east_m: float = math.nan
    down_m: float = math.nan
    vn_mps: float = math.nan
    ve_mps: float = math.nan
    vd_mps: float = math.nan
    x_m: float = math.nan  # arena frame
    y_m: float = math.nan
    height_m: float = math.nan  # above the take-off point (home), up positive
    height_source: str = "none"  # "relative_altitude" or "distance_sensor"
    relative_alt_m: float = math.nan  # GLOBAL_POSITION_INT relative_alt
    distance_m: float = math.nan  # downward DISTANCE_SENSOR, NaN when out of range
    ground_down_m: float = math.nan  # local NED down where height_m is 0
    h_accuracy_m: float = math.nan  # the autopilot's horizontal position accuracy
    h_accuracy_source: str = "none"  # "ESTIMATOR_STATUS", "GPS_RAW_INT h_acc", ... eph
    boot_s: float | None = None  # autopilot time_boot_ms / 1000 of the last position
    battery_remaining: float = math.nan  # state of charge, fraction of 1
    flight_mode: str = "UNKNOWN"
    armed: bool = False
    in_air: bool = False
    landed_state: str = "UNKNOWN"
    local_position_ok: bool = False
    home_position_ok: bool = False
    armable: bool = False
    last_position_wall_s: float = -math.inf
    last_heartbeat_wall_s: float = -math.inf
    status_texts: list[str] = field(default_factory=list)
    seen: set[str] = field(default_factory=set)  # MAVLink messages received at least once

    @property
    def has_position(self) -> bool:
        return math.isfinite(self.x_m) and math.isfinite(self.y_m) and math.isfinite(self.down_m)

    @property
    def has_height(self) -> bool:
        return math.isfinite(self.height_m) and math.isfinite(self.ground_down_m)

    @property
    def off_the_ground(self) -> bool:
        """The autopilot's landed state says it flies (IN_AIR, or still in its TAKEOFF)."""
        return self.landed_state in OFF_THE_GROUND

    def healthy(self) -> bool:
        """Good enough to fly indoors: connected, local position and height, armable (and on
        ArduPilot a home: its NAV_TAKEOFF climbs relative to it)."""
        home_ok = self.home_position_ok or self.autopilot != ARDUPILOT
        return (
            self.connected
            and self.local_position_ok
            and self.armable
            and self.has_position
            and self.has_height
            and home_ok
        )

    def health_problems(self) -> list[str]:
        """What fails now, in words: first the messages that never arrived, then the flags."""
        problems = [
            f"no {name} received from the autopilot ({what})"
            for name, what in NEEDED_MESSAGES.items()
            if name not in self.seen
        ]
        checks = {
            "not connected (no heartbeat for 3 s)": self.connected,
            "local position not ok (the estimator has no position)": self.local_position_ok,
            "not armable (the autopilot's pre-arm checks fail)": self.armable,
            "no position yet (NaN)": self.has_position,
            "no height above take-off yet": self.has_height,
            "no home position": self.home_position_ok or self.autopilot != ARDUPILOT,
        }
        problems += [text for text, ok in checks.items() if not ok]
        return problems
