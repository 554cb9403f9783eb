"""A constant wind from config: the paper's assumption that one mean wind over the
search area is enough (section 5.1). No device, no task: every ``latest()`` answers
the configured vector, stamped with the time it was asked for."""

from __future__ import annotations

import math

from companion.sensors.base import SensorStats, WindReading


class ConstantWindSensor:
    """Always the same wind ``(u_mps, v_mps)``, arena frame."""

    def __init__(self, u_mps: float, v_mps: float) -> None:
        if not (math.isfinite(u_mps) and math.isfinite(v_mps)):
            raise ValueError("a constant wind must be finite")
        self.stats = SensorStats()
        self._u_mps = u_mps
        self._v_mps = v_mps

    async def start(self) -> None:
        return None

    async def stop(self) -> None:
        return None

    def latest(self, now_s: float, max_age_s: float) -> WindReading | None:
        self.stats.received += 1
        self.stats.accepted += 1
        return WindReading(now_s, self._u_mps, self._v_mps)
