"""The ``Vehicle`` interface the mission runner flies through (arena frame, SI units).

One real adapter implements it: ``companion.vehicle.mavsdk_vehicle.MavsdkVehicle``. Its
simulated twin is not a Python fake but the SITL stand-in (``sim.sitl``), a real MAVLink
peer the same adapter talks to.
"""

from __future__ import annotations

from typing import Protocol

from companion.vehicle.state import VehicleState


class Vehicle(Protocol):
    state: VehicleState
    last_setpoint: tuple[float, float, float] | None

    @property
    def system(self) -> object:
        """The connected link's system handle (for sensors that read raw MAVLink)."""
        ...

    async def connect(self) -> None: ...

    async def close(self) -> None: ...

    async def run_telemetry(self) -> None: ...

    async def wait_healthy(self, timeout_s: float) -> None: ...

    def link_age_s(self) -> float: ...

    async def arm(self) -> None: ...

    async def disarm(self) -> None: ...

    async def set_takeoff_altitude(self, height_m: float) -> None: ...

    async def takeoff(self) -> None: ...

    async def land(self) -> None: ...

    async def hold(self) -> None: ...

    async def set_setpoint(self, x_m: float, y_m: float, height_m: float) -> None: ...

    async def start_offboard(self, x_m: float, y_m: float, height_m: float) -> None: ...

    async def stop_offboard(self) -> None: ...
