"""Where a waypoint may go: inside the geofence, never closer than γ to the UAV.

The geofence is the arena shrunk by ``geofence_margin_m`` on every side. A step of
length L along a unit direction d from p is shortened to stay inside the fence; if the
room left along d is shorter than γ (the waypoint resolution), the direction is turned
by the smallest angle that leaves at least γ of room.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Vec = NDArray[np.float64]


def unit(v: Vec, fallback: Vec | None = None) -> Vec:
    """v / |v|; ``fallback`` (or +x) when v is (nearly) zero."""
    n = float(np.hypot(v[0], v[1]))
    if n < 1e-12:
        return np.array([1.0, 0.0]) if fallback is None else unit(fallback)
    return np.asarray(v, dtype=np.float64) / n


def rotate(v: Vec, angle_rad: float) -> Vec:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


@dataclass(frozen=True)
class Geofence:
    """Axis-aligned box (x_min, x_max, y_min, y_max) in the arena frame, metres."""

    x_min_m: float
    x_max_m: float
    y_min_m: float
    y_max_m: float

    @classmethod
    def from_arena(
        cls, bounds: tuple[float, float, float, float], margin_m: float, gamma_m: float
    ) -> Geofence:
        x0, x1, y0, y1 = bounds
        fence = cls(x0 + margin_m, x1 - margin_m, y0 + margin_m, y1 - margin_m)
        # From any point of a box there is >= half its diagonal of room towards the
        # farthest corner, so a gamma step always fits if gamma <= half the diagonal.
        width_m, depth_m = fence.x_max_m - fence.x_min_m, fence.y_max_m - fence.y_min_m
        half_diagonal = 0.5 * math.hypot(width_m, depth_m)
        if fence.x_max_m <= fence.x_min_m or fence.y_max_m <= fence.y_min_m:
            raise ValueError("the geofence margin leaves no room inside the arena")
        if gamma_m > half_diagonal:
            raise ValueError(
                f"gamma_m = {gamma_m} m does not fit in the geofence"
                f" (half diagonal {half_diagonal:.3f} m)"
            )
        return fence

    def contains(self, x_m: float, y_m: float, tol_m: float = 1e-9) -> bool:
        return (
            self.x_min_m - tol_m <= x_m <= self.x_max_m + tol_m
            and self.y_min_m - tol_m <= y_m <= self.y_max_m + tol_m
        )

    def clamp(self, p: Vec) -> Vec:
        return np.array(
            [min(max(p[0], self.x_min_m), self.x_max_m), min(max(p[1], self.y_min_m), self.y_max_m)]
        )

    def room_m(self, p: Vec, d: Vec) -> float:
        """How far one can go from p (inside or on the fence) along unit d before leaving."""
        room = math.inf
        for axis, lo, hi in ((0, self.x_min_m, self.x_max_m), (1, self.y_min_m, self.y_max_m)):
            if d[axis] > 1e-12:
                room = min(room, (hi - p[axis]) / d[axis])
            elif d[axis] < -1e-12:
                room = min(room, (lo - p[axis]) / d[axis])
        return max(room, 0.0)

    def place(self, p: Vec, d: Vec, length_m: float, gamma_m: float) -> Vec:
        """The waypoint q = p' + L' d' inside the fence with |q − p| ≥ γ.

        p' is p clamped into the fence (the UAV may have drifted past it), d' is d turned
        by the smallest angle (5° steps, alternating sides) that leaves at least γ of
        room, and L' = min(max(L, γ), room).
        """
        start = self.clamp(p)
        d = unit(d)
        length_m = max(length_m, gamma_m)
        for step in range(37):  # 0, ±5°, ±10°, ..., ±180°
            for sign in (1.0, -1.0) if step else (1.0,):
                cand = rotate(d, sign * math.radians(5.0 * step))
                room = self.room_m(start, cand)
                if room < gamma_m:
                    continue
                wp = self.clamp(start + cand * min(length_m, room))
                if float(np.hypot(*(wp - p))) >= gamma_m * (1.0 - 1e-9):
                    return wp
        raise ValueError("no direction leaves gamma of room inside the geofence")
