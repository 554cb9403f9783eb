"""Simulated time: K x wall time since the stand-in started (``--speed-factor K``)."""

from __future__ import annotations

import time
from collections.abc import Callable


class SimClock:
    """sim_s = K (wall - wall_at_start); wall is time.monotonic unless told otherwise."""

    def __init__(self, speed_factor: float, wall: Callable[[], float] = time.monotonic) -> None:
        if not speed_factor > 0.0:
            raise ValueError(f"speed_factor must be > 0, got {speed_factor}")
        self.speed_factor = float(speed_factor)
        self._wall = wall
        self._wall0 = wall()
        self.unix_at_start_s = time.time()

    def wall_s(self) -> float:
        """Wall seconds since start."""
        return self._wall() - self._wall0

    def sim_s(self) -> float:
        """Simulated seconds since start (boot)."""
        return (self._wall() - self._wall0) * self.speed_factor

    def wall_delay_for(self, sim_dt_s: float) -> float:
        """Wall seconds that pass while sim_dt_s simulated seconds do."""
        return sim_dt_s / self.speed_factor
