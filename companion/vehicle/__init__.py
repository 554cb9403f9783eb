"""The vehicle: the mavsdk adapter (``MavsdkVehicle``) and the state it keeps (``VehicleState``).

Import ``companion.vehicle.mavsdk_vehicle`` only where a vehicle is flown: it loads the
native mavsdk library.
"""

from companion.vehicle.state import VehicleState

__all__ = ["VehicleState"]
