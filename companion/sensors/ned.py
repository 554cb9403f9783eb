"""NED → arena rotation of a horizontal vector (wind), for the sensor adapters.

The arena's x axis points along heading ``x_axis_yaw_deg`` (clockwise from north) and
its y axis 90° clockwise from that, so with yaw 0 the arena is (x, y) = (north, east).
For a vector (no origin shift), with ψ = x_axis_yaw_deg:

    u = N cos ψ + E sin ψ
    v = −N sin ψ + E cos ψ

Kept here, small and local, because the adapters need only vectors; it agrees with
``ArenaConfig``'s definition of the arena in local NED.
"""

from __future__ import annotations

import math


def ned_vector_to_arena(north: float, east: float, x_axis_yaw_deg: float) -> tuple[float, float]:
    """(u, v) in the arena frame of the horizontal NED vector (north, east)."""
    psi = math.radians(x_axis_yaw_deg)
    c, s = math.cos(psi), math.sin(psi)
    return (north * c + east * s, -north * s + east * c)
