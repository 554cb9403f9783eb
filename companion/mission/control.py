"""Who commands the vehicle right now, and where its setpoint is.

One ``Control`` is shared by the mission runner (which flies) and the failsafe supervisor
(which pauses, hands over and ends the flight). Everything here is plain state on the
event loop's thread; no locking is needed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass
class Control:
    carrot: tuple[float, float]  # the setpoint's arena position (m)
    airborne: bool = False  # from the arm command on: an ending lands
    offboard_engaged: bool = False  # we started OFFBOARD and nobody took it from us
    mode_confirmed: bool = False  # the heartbeat has shown OFFBOARD since then
    engaged_wall_s: float = 0.0  # when OFFBOARD was (re)started
    watch_sensors: bool = False  # the survey has begun: a stale gas sensor pauses
    watch_height: bool = False  # at mission height: the vertical fence holds it there
    sensor_grace_until_s: float = -math.inf  # mission time: sensors catch up after a gap
    paused: set[str] = field(default_factory=set)  # "link", "pilot", "geofence", "height", "sensor"

    def engaged(self, wall_s: float) -> None:
        """OFFBOARD was just (re)started; its heartbeat may lag."""
        self.offboard_engaged = True
        self.mode_confirmed = False
        self.engaged_wall_s = wall_s
