"""What the companion knows about the vehicle right now, in our own terms (no mavsdk types).

The adapter keeps one ``VehicleState`` up to date from its telemetry streams; the
mission runner reads it every tick. Positions are in both the autopilot's local NED
frame and the arena frame; flight modes and landed states are the upper-case names
mavsdk uses (``"OFFBOARD"``, ``"HOLD"``, ``"ON_GROUND"``), so nothing downstream
imports mavsdk.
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


@dataclass(slots=True)
class VehicleState:
    """A live snapshot; ``*_wall_s`` fields are ``time.monotonic()`` of the last update."""

    connected: bool = False
    north_m: float = math.nan
    east_m: float = math.nan
    down_m: float = math.nan
    vn_mps: float = math.nan
    ve_mps: float = math.nan
    vd_mps: float = math.nan
    x_m: float = math.nan  # arena frame
    y_m: float = math.nan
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

    @property
    def height_m(self) -> float:
        """Height above the NED origin (m, up positive)."""
        return -self.down_m

    @property
    def has_position(self) -> bool:
        return math.isfinite(self.x_m) and math.isfinite(self.y_m) and math.isfinite(self.down_m)

    def healthy(self) -> bool:
        """Good enough to fly indoors: connected, local position, armable."""
        return self.connected and self.local_position_ok and self.armable and self.has_position

    def health_problems(self) -> list[str]:
        """Names of the checks that fail now (for error messages)."""
        checks = {
            "connected": self.connected,
            "local_position_ok": self.local_position_ok,
            "armable": self.armable,
            "position": self.has_position,
        }
        return [name for name, ok in checks.items() if not ok]
