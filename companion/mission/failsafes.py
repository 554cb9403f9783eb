"""Companion-side failsafe checks: pure, synchronous, clocked by the caller.

Each check turns a stream of observations into edges the mission runner acts on:
``ENTERED`` (the condition went bad), ``CLEARED`` (it recovered) and ``EXPIRED`` (it has
been bad for its timeout). The runner decides what each edge does (pause, resume,
finish, land) and logs it as a ``failsafe`` record; nothing here touches the vehicle.

What is timed on which clock:

- link loss on the wall clock: with no telemetry the autopilot's time is unknown;
- everything else (sensor staleness, the geofence hold) on mission time, so the
  behaviour is the same at any speed factor of the stand-in.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from companion.config import ArenaConfig


class Edge(enum.Enum):
    ENTERED = "entered"
    CLEARED = "cleared"
    EXPIRED = "expired"


class Watch:
    """A condition that can go bad and recover, with an optional timeout while bad."""

    def __init__(self, name: str, timeout_s: float = math.inf) -> None:
        self.name = name
        self.timeout_s = timeout_s
        self.bad_since_s: float | None = None
        self._expired = False

    @property
    def bad(self) -> bool:
        return self.bad_since_s is not None

    def bad_for_s(self, now_s: float) -> float:
        return 0.0 if self.bad_since_s is None else now_s - self.bad_since_s

    def update(self, bad: bool, now_s: float) -> Edge | None:
        """Feed the condition now; returns the edge that happened, if any."""
        if bad and self.bad_since_s is None:
            self.bad_since_s = now_s
            self._expired = False
            return Edge.EXPIRED if self.timeout_s <= 0.0 else Edge.ENTERED
        if not bad and self.bad_since_s is not None:
            self.bad_since_s = None
            self._expired = False
            return Edge.CLEARED
        if bad and not self._expired and self.bad_for_s(now_s) >= self.timeout_s:
            self._expired = True
            return Edge.EXPIRED
        return None

    def reset(self) -> None:
        self.bad_since_s = None
        self._expired = False


@dataclass(frozen=True, slots=True)
class FailsafeFence:
    """The arena as the failsafes watch it: waypoints are clamped inside ``margin_m`` of
    its edge; the vehicle is *outside* once it is more than ``tolerance_m`` beyond the edge.
    (The planner's ``companion.planner.geofence.Geofence`` is where a waypoint may go.)"""

    x_min_m: float
    x_max_m: float
    y_min_m: float
    y_max_m: float
    margin_m: float
    tolerance_m: float

    @classmethod
    def from_config(cls, arena: ArenaConfig, tolerance_m: float) -> FailsafeFence:
        margin = min(
            arena.geofence_margin_m,
            (arena.x_max_m - arena.x_min_m) / 2.0,
            (arena.y_max_m - arena.y_min_m) / 2.0,
        )
        return cls(arena.x_min_m, arena.x_max_m, arena.y_min_m, arena.y_max_m, margin, tolerance_m)

    def clamp(self, x_m: float, y_m: float) -> tuple[float, float]:
        """The nearest point at least ``margin_m`` inside the arena."""
        x = min(max(x_m, self.x_min_m + self.margin_m), self.x_max_m - self.margin_m)
        y = min(max(y_m, self.y_min_m + self.margin_m), self.y_max_m - self.margin_m)
        return x, y

    def distance_outside_m(self, x_m: float, y_m: float) -> float:
        """How far (m) the point is outside the arena (0 inside)."""
        dx = max(self.x_min_m - x_m, 0.0, x_m - self.x_max_m)
        dy = max(self.y_min_m - y_m, 0.0, y_m - self.y_max_m)
        return math.hypot(dx, dy)

    def inside_by_margin(self, x_m: float, y_m: float) -> bool:
        """At least ``margin_m`` inside the arena (on its edge or inside when 0): where a
        flight that left the fence may go on."""
        m = self.margin_m
        return (self.x_min_m + m <= x_m <= self.x_max_m - m) and (
            self.y_min_m + m <= y_m <= self.y_max_m - m
        )

    def return_point(self, x_m: float, y_m: float) -> tuple[float, float]:
        """Where a vehicle outside flies back to: deeper inside than the resume line
        (``margin_m`` more, at least 5 cm, within the arena's half size), so it crosses it."""
        depth = self.margin_m + max(self.margin_m, 0.05)
        depth = min(depth, (self.x_max_m - self.x_min_m) / 2.0, (self.y_max_m - self.y_min_m) / 2.0)
        x = min(max(x_m, self.x_min_m + depth), self.x_max_m - depth)
        y = min(max(y_m, self.y_min_m + depth), self.y_max_m - depth)
        return x, y

    def outside(self, x_m: float, y_m: float) -> bool:
        """Beyond the fence plus tolerance (a non-finite position counts as outside)."""
        if not (math.isfinite(x_m) and math.isfinite(y_m)):
            return True
        return self.distance_outside_m(x_m, y_m) > self.tolerance_m


@dataclass(slots=True)
class HeightFence:
    """The vertical fence's way back: *off* beyond ``tolerance_m`` of the mission height;
    a vehicle that was off goes on only once it is back within half the tolerance, or has
    stayed within the tolerance for ``settle_s`` (a vehicle whose height holds a bias
    inside the band must not wait for ever). The hysteresis keeps one excursion one
    excursion: a height that jitters across the tolerance's edge on the way back is not a
    new one. Times are mission seconds."""

    target_m: float
    tolerance_m: float
    settle_s: float = 1.0
    _back_since_s: float | None = None

    def off(self, height_m: float) -> bool:
        """Beyond the tolerance (a non-finite height counts as off)."""
        return not abs(height_m - self.target_m) <= self.tolerance_m

    def back(self, height_m: float, now_s: float) -> bool:
        """Fed every tick of an excursion (off or not): True once the flight may go on."""
        if self.off(height_m):
            self._back_since_s = None
            return False
        if self._back_since_s is None:
            self._back_since_s = now_s
        near = abs(height_m - self.target_m) <= self.tolerance_m / 2.0
        if near or now_s - self._back_since_s >= self.settle_s:
            self._back_since_s = None
            return True
        return False


def below_reserve(battery_remaining: float, reserve: float) -> bool:
    """At or below the reserve; an unknown (NaN) charge is not treated as low (the
    supervisor's battery watch holds and then lands on it instead).

    "At" counts: autopilots report whole percent, and a battery that reads exactly the
    reserve has no margin left.
    """
    return math.isfinite(battery_remaining) and battery_remaining <= reserve
