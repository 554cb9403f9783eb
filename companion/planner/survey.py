"""The initial deterministic survey P0 → P1 (paper section 5.2, Fig. 7).

The UAV flies a fixed list of waypoints before the metaheuristic takes over, so the
LMLS has detection and non-detection events to give the first heuristic h_0. Points
closer than γ to where the UAV is are skipped (the waypoint resolution), points outside
the geofence are pulled inside it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from companion.planner.geofence import Geofence, Vec


class Survey:
    """Hands out the survey points in order; ``done`` once the last is handed out."""

    def __init__(self, points: Sequence[Sequence[float]], fence: Geofence, gamma_m: float) -> None:
        self._points = [fence.clamp(np.asarray(p, dtype=np.float64)) for p in points]
        self._gamma_m = gamma_m
        self._next = 0

    @property
    def done(self) -> bool:
        return self._next >= len(self._points)

    def next_point(self, position: Vec) -> Vec | None:
        """The next survey point at least γ away from ``position``, or None when done."""
        while self._next < len(self._points):
            point = self._points[self._next]
            self._next += 1
            if float(np.hypot(*(point - position))) >= self._gamma_m * (1.0 - 1e-9):
                return point
        return None
