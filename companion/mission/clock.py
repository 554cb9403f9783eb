"""The mission clock: mission time follows the autopilot's boot clock (``time_boot_ms``).

The stand-in autopilot may run its simulated world faster than real time (a speed
factor); a real autopilot runs at 1x. Timing every mission decision (sample rate,
map snapshots, sensor timeouts) on the autopilot's own clock lets the same app fly
both unchanged. Between two observations the clock extrapolates with the measured
rate of autopilot seconds per wall second::

    t_mission(now) = t_obs + rate * (wall_now - wall_obs),   capped at max_extrapolation_s

so it never runs ahead of the autopilot by more than that cap when telemetry stops
(a cut link freezes mission time, which is what the autopilot's world does too from
our point of view). Readings of ``now_s`` never decrease.

An autopilot reboot makes ``time_boot_ms`` jump backwards; the clock re-anchors so that
mission time stays non-decreasing.
"""

from __future__ import annotations

import time
from collections.abc import Callable


class MissionClock:
    """Mission time in seconds since the first autopilot time seen (0 before that)."""

    def __init__(
        self,
        monotonic: Callable[[], float] = time.monotonic,
        *,
        rate_smoothing: float = 0.2,
        max_extrapolation_s: float = 0.5,
    ) -> None:
        if not 0.0 < rate_smoothing <= 1.0:
            raise ValueError("rate_smoothing must be in (0, 1]")
        if max_extrapolation_s < 0.0:
            raise ValueError("max_extrapolation_s must be >= 0")
        self._monotonic = monotonic
        self._alpha = rate_smoothing
        self._max_extrapolation_s = max_extrapolation_s
        self._offset_s: float | None = None  # mission = boot - offset
        self._last_boot_s = 0.0
        self._last_mission_s = 0.0
        self._last_wall_s = 0.0
        self._last_returned_s = 0.0
        self.rate = 1.0  # autopilot seconds per wall second (estimated)

    @property
    def started(self) -> bool:
        """True once an autopilot time has been observed."""
        return self._offset_s is not None

    def observe(self, boot_s: float) -> None:
        """Feed one autopilot timestamp (``time_boot_ms / 1000``) as it arrives."""
        wall = self._monotonic()
        if self._offset_s is None:
            self._offset_s = boot_s
            self._last_boot_s = boot_s
            self._last_mission_s = 0.0
            self._last_wall_s = wall
            return
        if boot_s < self._last_boot_s:  # reboot: keep mission time continuous
            self._offset_s = boot_s - self._last_mission_s
        d_boot = boot_s - self._last_boot_s if boot_s >= self._last_boot_s else 0.0
        d_wall = wall - self._last_wall_s
        if d_wall > 1e-3 and d_boot > 0.0:
            measured = d_boot / d_wall
            self.rate = (1.0 - self._alpha) * self.rate + self._alpha * measured
        if d_boot > 0.0 or boot_s < self._last_boot_s:
            self._last_boot_s = boot_s
            self._last_mission_s = max(self._last_mission_s, boot_s - self._offset_s)
            self._last_wall_s = wall

    def now_s(self) -> float:
        """Mission time now (s): the last autopilot time, extrapolated a little."""
        if self._offset_s is None:
            return 0.0
        ahead_s = self.rate * (self._monotonic() - self._last_wall_s)
        now = self._last_mission_s + min(max(ahead_s, 0.0), self._max_extrapolation_s)
        # Never step back when a fresh observation lands behind the extrapolation.
        self._last_returned_s = max(self._last_returned_s, now)
        return self._last_returned_s

    def wall_s_for(self, mission_s: float) -> float:
        """How many wall seconds ``mission_s`` of mission time take at the current rate."""
        return mission_s / self.rate if self.rate > 0.0 else mission_s
