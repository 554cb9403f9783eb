"""The arena frame and the autopilot's local NED frame (DESIGN.md "Frames and units").

The arena frame is horizontal, (x, y) in metres from the arena's corner. It sits in local
NED by configuration (``cfg.arena``): its (0, 0) is at NED (origin_north_m, origin_east_m)
and its x axis points along the heading ``x_axis_yaw_deg`` (clockwise from north); its y
axis points 90 degrees clockwise from x. With yaw 0, arena x = north and y = east.

With psi the x axis heading, a point maps as

    north = origin_north + x cos(psi) - y sin(psi)
    east  = origin_east  + x sin(psi) + y cos(psi)

and vectors (wind, velocity) rotate the same way without the origin shift. Height is not
part of the arena frame: it is above the take-off point (companion.vehicle.state).
"""

from __future__ import annotations

import math

from companion.config import ArenaConfig


def _rotation(arena: ArenaConfig) -> tuple[float, float]:
    psi_rad = math.radians(arena.x_axis_yaw_deg)
    return math.cos(psi_rad), math.sin(psi_rad)


def arena_vector_to_ned(arena: ArenaConfig, u: float, v: float) -> tuple[float, float]:
    """A horizontal vector (u along arena x, v along arena y) as (north, east) components."""
    c, s = _rotation(arena)
    return u * c - v * s, u * s + v * c


def ned_vector_to_arena(arena: ArenaConfig, north: float, east: float) -> tuple[float, float]:
    """A horizontal NED vector as (u, v) components along the arena's x and y axes."""
    c, s = _rotation(arena)
    return north * c + east * s, -north * s + east * c


def arena_to_ned(arena: ArenaConfig, x_m: float, y_m: float) -> tuple[float, float]:
    """Arena point (x_m, y_m) -> local NED (north_m, east_m)."""
    dn, de = arena_vector_to_ned(arena, x_m, y_m)
    return arena.origin_north_m + dn, arena.origin_east_m + de


def ned_to_arena(arena: ArenaConfig, north_m: float, east_m: float) -> tuple[float, float]:
    """Local NED (north_m, east_m) -> arena point (x_m, y_m)."""
    return ned_vector_to_arena(arena, north_m - arena.origin_north_m, east_m - arena.origin_east_m)


def origin_placing_start_at(
    arena: ArenaConfig, north_m: float, east_m: float
) -> tuple[float, float]:
    """The (origin_north_m, origin_east_m) that puts the arena's start at NED (north, east)."""
    dn, de = arena_vector_to_ned(arena, arena.start_x_m, arena.start_y_m)
    return north_m - dn, east_m - de
