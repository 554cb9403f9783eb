"""The SITL stand-in: a pymavlink (MAVLink 2) PX4-like autopilot with its simulated world.

An unmodified MAVSDK client accepts it as PX4 (see shared MAVLINK.md). Public interface:

    from sim.sitl import SitlOptions, SitlAutopilot, SitlThread, FaultSpec
    opts = SitlOptions.from_config(cfg, port=..., client_port=..., speed_factor=5.0,
                                   faults=FaultSpec.parse("loss=10,cut=30:5"))
    async with SitlAutopilot(cfg, scenario, opts) as sitl: ...       # caller's loop
    with SitlThread(cfg, scenario, opts) as sitl: ...                # own thread and loop
    sitl.client_url, sitl.sim_time_s, sitl.vehicle_state(), sitl.inject("cut", duration_s=5)
"""

from sim.sitl.autopilot import SitlAutopilot, VehicleState
from sim.sitl.faults import FaultSpec
from sim.sitl.options import SitlOptions, parse_param
from sim.sitl.thread import SitlThread
from sim.sitl.world_feed import WorldModel

__all__ = [
    "FaultSpec",
    "SitlAutopilot",
    "SitlOptions",
    "SitlThread",
    "VehicleState",
    "WorldModel",
    "parse_param",
]
