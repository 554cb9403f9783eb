"""How long the vehicle has flown towards its current waypoint: the waypoint's deadline
(``vehicle.waypoint_timeout_s``) counts this, not the mission time since the waypoint
was set, so a hold (a stale sensor, a cut link, a pilot, the geofence) does not use it
up. A tick next to a pause does not count either: when a cut link comes back, mission
time jumps over the gap in that tick."""

from __future__ import annotations


class LegTimer:
    """Mission seconds flown on the current leg, paused time left out."""

    def __init__(self, now_s: float) -> None:
        self.flown_s = 0.0
        self._last_s = now_s
        self._was_paused = False
        self.start(now_s)

    def start(self, now_s: float) -> None:
        """A new waypoint: its leg starts now."""
        self.flown_s = 0.0
        self._last_s = now_s
        self._was_paused = False

    def tick(self, now_s: float, paused: bool) -> None:
        """Once a tick, with whether the mission is paused now."""
        if not (paused or self._was_paused):
            self.flown_s += max(0.0, now_s - self._last_s)
        self._last_s = now_s
        self._was_paused = paused
