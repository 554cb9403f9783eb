"""What differs between PX4 and ArduPilot, as data the mavsdk adapter reads.

Measured against a real PX4 (SIH SITL) and a real ArduCopter 4.6.2 SITL
(shared/REAL_AUTOPILOTS.md):

- **Telemetry rates.** ArduPilot sends almost nothing until asked (``SRn_*`` = 0), so the
  adapter asks every autopilot for the messages it needs with SET_MESSAGE_INTERVAL
  (``TELEMETRY_RATES_HZ``); PX4 already sends them at these rates or faster.
- **Modes.** mavsdk reports ArduCopter's GUIDED as OFFBOARD and both BRAKE and LOITER as
  HOLD. LOITER is a pilot's mode (the sticks fly it), so the adapter names ArduCopter's
  modes from the heartbeat's custom_mode itself (``arducopter_mode_name``): GUIDED is
  OFFBOARD (the app commands it), BRAKE is HOLD (stopped, nobody flying), LOITER is LOITER.
- **Take-off.** ArduCopter never lifts off on an offboard climb from the ground (it disarms
  after 10 s): take off with NAV_TAKEOFF, then GUIDED setpoints. PX4's NAV_TAKEOFF climbs
  to a parameter that can be stale: offboard holds the climb at the mission height
  (``takeoff_climb_held_at_height``).
- **Speed limit.** The autopilot's own horizontal limit is set for the mission and
  restored after (``SPEED_PARAMS``): PX4 ``MPC_XY_VEL_MAX`` (m/s; PX4 lowers
  ``MPC_XY_CRUISE`` and ``MPC_VEL_MANUAL`` to it by itself, so those are saved and
  restored too), ArduCopter ``WPNAV_SPEED`` (cm/s, at least 20: GUIDED position control
  flies at it).
- **After landing.** PX4 keeps OFFBOARD as its intended mode and refuses the next arm
  until put in HOLD; ArduCopter stays in LAND, where mavsdk's arm() first sets BRAKE,
  which ArduCopter does not arm in: the adapter sets STABILIZE, its boot mode.
"""

from __future__ import annotations

from dataclasses import dataclass

from companion.vehicle.state import ARDUPILOT, HOLD, OFFBOARD, PX4

#: message name -> (MAVLink id, Hz) the adapter asks for on any autopilot.
TELEMETRY_RATES_HZ: dict[str, tuple[int, float]] = {
    "LOCAL_POSITION_NED": (32, 30.0),
    "GLOBAL_POSITION_INT": (33, 30.0),
    "SYS_STATUS": (1, 2.0),
    "EXTENDED_SYS_STATE": (245, 5.0),  # landed state: mavsdk itself asks for 1 Hz
    "BATTERY_STATUS": (147, 1.0),
    "GPS_RAW_INT": (24, 2.0),
    "HOME_POSITION": (242, 0.5),
}
#: asked for only where the autopilot has them (PX4's estimator accuracy).
PX4_RATES_HZ: dict[str, tuple[int, float]] = {"ESTIMATOR_STATUS": (230, 1.0)}

#: ArduCopter's custom_mode numbers (ArduCopter/mode.h) and our names for them.
ARDUCOPTER_MODES: dict[int, str] = {
    0: "STABILIZED",  # STABILIZE
    1: "ACRO",
    2: "ALTCTL",  # ALT_HOLD
    3: "MISSION",  # AUTO
    4: OFFBOARD,  # GUIDED: position setpoints from the companion
    5: "LOITER",  # a pilot flies it (mavsdk says HOLD)
    6: "RETURN_TO_LAUNCH",  # RTL
    7: "CIRCLE",
    9: "LAND",
    11: "DRIFT",
    13: "SPORT",
    15: "AUTOTUNE",
    16: "POSCTL",  # POSHOLD
    17: HOLD,  # BRAKE: where offboard.stop() and hold() put it; nobody flies
    18: "THROW",
    20: "GUIDED_NOGPS",
    21: "RETURN_TO_LAUNCH",  # SMART_RTL
    25: "SYSTEMID",
    27: "AUTO_RTL",
}


def arducopter_mode_name(custom_mode: int) -> str:
    return ARDUCOPTER_MODES.get(int(custom_mode), f"ARDUCOPTER_MODE_{int(custom_mode)}")


@dataclass(frozen=True)
class SpeedParam:
    """One parameter of the autopilot's horizontal speed limit."""

    name: str
    per_mps: float  # parameter units per m/s (cm/s: 100)
    minimum: float  # the autopilot's own lower bound, in parameter units
    limit: bool  # True: set to the mission's speed; False: only saved and restored


SPEED_PARAMS: dict[str, tuple[SpeedParam, ...]] = {
    PX4: (
        SpeedParam("MPC_XY_VEL_MAX", 1.0, 0.0, True),
        SpeedParam("MPC_XY_CRUISE", 1.0, 0.0, False),  # PX4 constrains these two to
        SpeedParam("MPC_VEL_MANUAL", 1.0, 0.0, False),  # VEL_MAX itself (and keeps them)
    ),
    ARDUPILOT: (SpeedParam("WPNAV_SPEED", 100.0, 20.0, True),),
}


def offboard_takeoff_supported(autopilot: str) -> bool:
    """An offboard climb from the ground: PX4 flies it, ArduCopter never lifts off."""
    return autopilot != ARDUPILOT


def takeoff_climb_held_at_height(autopilot: str) -> bool:
    """PX4 climbs on NAV_TAKEOFF to its navigator's ``MIS_TAKEOFF_ALT``, which real PX4 SIH
    once read before the app's value took (to 2.5 m in a 0.7 m mission), and it reports
    the landed state at 1 Hz: the app takes over with offboard as soon as the height is
    reached, before the landed state says so. ArduCopter's NAV_TAKEOFF carries the
    altitude itself, and GUIDED setpoints are sent only once it says it flies."""
    return autopilot != ARDUPILOT


def hold_after_landing(autopilot: str) -> bool:
    """PX4 keeps OFFBOARD as the intended mode after landing and will not arm from it."""
    return autopilot == PX4
