"""The records that cross the line between I/O and the pure core."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Sample:
    """One gas and wind reading at one place and time (arena frame, SI units).

    ``t_s`` is mission time in seconds (autopilot time when flying), non-decreasing.
    """

    t_s: float
    x_m: float
    y_m: float
    reading: float
    wind_u_mps: float
    wind_v_mps: float


@dataclass(frozen=True, slots=True)
class Waypoint:
    """The k-th waypoint the planner asks for (arena frame)."""

    k: int
    x_m: float
    y_m: float
    phase: str  # "survey" or "seek"
