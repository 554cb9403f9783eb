"""The gas sensor and wind estimate the stand-in publishes, read from the simulated world.

The world (``sim.world.build_world``) speaks the arena frame: ``concentration(x, y, t)`` and
``wind(x, y, t) -> (u, v)``. The feed maps the vehicle's true NED position into the arena
(``companion.frames``), samples there at simulated time t, and turns the result into
MAVLink: the reading as NAMED_VALUE_FLOAT (or DEBUG_VECT) named ``sensors.mavlink.gas_name``,
the wind (rotated back to NED) as WIND_COV. The gas faults (NaN, stuck, dropout) and the
wind-missing fault are applied here.
"""

from __future__ import annotations

import math
from typing import Any, Protocol

from pymavlink.dialects.v20 import development as mavlink

from companion.config import ArenaConfig, MavlinkSensorConfig
from companion.frames import arena_vector_to_ned, ned_to_arena
from sim.sitl.faults import FaultState


class WorldModel(Protocol):
    """What the stand-in needs from a simulated world (arena frame, SI units)."""

    def concentration(self, x_m: float, y_m: float, t_s: float) -> float: ...

    def wind(self, x_m: float, y_m: float, t_s: float) -> tuple[float, float]: ...


class WorldFeed:
    """Samples the world at the vehicle and builds the sensor messages."""

    def __init__(
        self,
        world: WorldModel,
        arena: ArenaConfig,
        gas: MavlinkSensorConfig,
        faults: FaultState,
    ) -> None:
        self.world = world
        self.arena = arena
        self.gas = gas
        self.faults = faults
        self._last_reading = math.nan
        self.last_true_reading = math.nan
        self.last_wind_ned = (0.0, 0.0)

    def arena_position(self, north_m: float, east_m: float) -> tuple[float, float]:
        return ned_to_arena(self.arena, north_m, east_m)

    def sample_gas(self, north_m: float, east_m: float, t_s: float) -> float:
        """The world's reading at the vehicle (may be slow: run it off the event loop)."""
        x, y = self.arena_position(north_m, east_m)
        return float(self.world.concentration(x, y, t_s))

    def sample_wind_ned(self, north_m: float, east_m: float, t_s: float) -> tuple[float, float]:
        x, y = self.arena_position(north_m, east_m)
        u, v = self.world.wind(x, y, t_s)
        self.last_wind_ned = arena_vector_to_ned(self.arena, float(u), float(v))
        return self.last_wind_ned

    def gas_message(self, reading: float, t_s: float) -> Any | None:
        """The gas message for a reading taken at t_s, after the gas faults (None: dropout)."""
        self.last_true_reading = reading
        f = self.faults
        if f.active(f.gas_dropout, t_s):
            return None
        if f.active(f.gas_nan, t_s):
            value = math.nan
        elif f.active(f.gas_stuck, t_s):
            value = self._last_reading
        else:
            value = reading
        self._last_reading = value
        name = self.gas.gas_name.encode()[:10]
        if self.gas.gas_message == "DEBUG_VECT":
            xyz = {"x": 0.0, "y": 0.0, "z": 0.0}
            xyz["x" if self.gas.gas_field == "value" else self.gas.gas_field] = value
            return mavlink.MAVLink_debug_vect_message(
                name, int(t_s * 1e6), xyz["x"], xyz["y"], xyz["z"]
            )
        return mavlink.MAVLink_named_value_float_message(
            int(t_s * 1000.0) & 0xFFFFFFFF, name, value
        )

    def wind_message(
        self, wind_ned: tuple[float, float], alt_amsl_m: float, t_s: float
    ) -> Any | None:
        if self.faults.active(self.faults.wind_missing, t_s):
            return None
        wn, we = wind_ned
        return mavlink.MAVLink_wind_cov_message(
            int(t_s * 1e6), wn, we, 0.0, 0.0004, 0.0001, alt_amsl_m, 0.02, 0.02
        )
