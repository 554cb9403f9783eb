"""Where the plume begins: the centre of the passes over the estimate (our addition).

The passes over the estimate (``refine.py``) centre on b, the centroid of the three
highest readings. In a meandering plume those readings are usually taken where the
swinging core happened to cross the UAV, a few to fifteen centimetres *downwind* of the
source, and the three are often consecutive samples of one crossing. Passes through
such a b climb no further: the upwind pass reads nothing higher, b stays put and the
passes settle off the source.

But nothing is upwind of a source, so the plume's upwind end marks it whatever the wind
does. Among the strong readings (at least ``fraction`` × the highest so far) taken near
the axis through b (within ``across_m`` of it, across the mean wind), the one furthest
upwind gives the end's upwind coordinate e; the passes then centre on

    c = b + max(0, (e − b) · u) u                      (u = −mean wind direction)

b moved upwind to the plume's end, along the wind only, so the across-wind position
still comes from the three best readings. The estimate itself stays the paper's rule
(the three best readings' centroid); c only says where to fly so that the best readings
come from the source.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from companion.planner.geofence import Vec, rotate, unit


class StrongReadings:
    """The readings of at least ``fraction`` × the highest so far, with where they were taken.

    Readings that fall below the bar when a higher one arrives are dropped, so the store
    holds only the plume's strongest part, not the flight.
    """

    def __init__(self, fraction: float) -> None:
        if not 0.0 < fraction <= 1.0:
            raise ValueError(f"fraction must lie in (0, 1], got {fraction}")
        self.fraction = fraction
        self.highest = -np.inf
        self._kept: list[tuple[float, float, float]] = []
        self._xy: NDArray[np.float64] | None = None  # positions(), until the store changes

    def add(self, reading: float, x_m: float, y_m: float) -> None:
        if reading > self.highest:
            self.highest = reading
            bar = self.fraction * reading
            self._kept = [r for r in self._kept if r[0] >= bar]
            self._xy = None
        if reading >= self.fraction * self.highest:
            self._kept.append((reading, x_m, y_m))
            self._xy = None

    def positions(self) -> NDArray[np.float64]:
        """(n, 2) positions of the kept readings, in arrival order (read-only: the
        running estimate asks for them after every sample, so the array is kept until
        the store changes)."""
        if self._xy is None:
            xy = np.array([(x, y) for _, x, y in self._kept], dtype=np.float64).reshape(-1, 2)
            xy.flags.writeable = False
            self._xy = xy
        return self._xy

    def __len__(self) -> int:
        return len(self._kept)


def pass_centre(b: Vec, upwind: Vec, strong_xy: NDArray[np.float64], across_m: float) -> Vec:
    """c: b moved upwind to the most upwind strong reading within ``across_m`` of its axis."""
    u = unit(upwind)
    if strong_xy.shape[0] == 0:
        return np.asarray(b, dtype=np.float64).copy()
    n = rotate(u, np.pi / 2.0)
    rel = strong_xy - b
    near = np.abs(rel @ n) <= across_m
    if not near.any():
        return np.asarray(b, dtype=np.float64).copy()
    ahead = float((rel[near] @ u).max())
    return np.asarray(b + max(ahead, 0.0) * u, dtype=np.float64)
