"""ArduCopter flight modes as they travel in MAVLink: HEARTBEAT.custom_mode is the mode
number (pymavlink's ``mavutil.mode_mapping_acm``); DO_SET_MODE carries it as param2 with
CUSTOM_MODE_ENABLED in param1.

base_mode follows ArduCopter 4.6's GCS_MAVLINK_Copter::base_mode(): STABILIZE_ENABLED (16),
MANUAL_INPUT_ENABLED (64) and CUSTOM_MODE_ENABLED (1) always; GUIDED_ENABLED (8) while the
horizontal position controller runs (the position modes, armed); SAFETY_ARMED (128) armed.
"""

from __future__ import annotations

from enum import Enum

from pymavlink import mavutil
from pymavlink.dialects.v20.development import (  # the values, from the dialect
    MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    MAV_MODE_FLAG_GUIDED_ENABLED,
    MAV_MODE_FLAG_MANUAL_INPUT_ENABLED,
    MAV_MODE_FLAG_SAFETY_ARMED,
    MAV_MODE_FLAG_STABILIZE_ENABLED,
)

_NUMBER = {name: number for number, name in mavutil.mode_mapping_acm.items()}


class CopterMode(Enum):
    """The ArduCopter modes the stand-in knows, numbered as ArduCopter numbers them."""

    STABILIZE = _NUMBER["STABILIZE"]
    ACRO = _NUMBER["ACRO"]
    ALT_HOLD = _NUMBER["ALT_HOLD"]
    AUTO = _NUMBER["AUTO"]
    GUIDED = _NUMBER["GUIDED"]
    LOITER = _NUMBER["LOITER"]
    RTL = _NUMBER["RTL"]
    LAND = _NUMBER["LAND"]
    POSHOLD = _NUMBER["POSHOLD"]
    BRAKE = _NUMBER["BRAKE"]
    SMART_RTL = _NUMBER["SMART_RTL"]

    @property
    def custom_mode(self) -> int:
        return int(self.value)

    @property
    def needs_position(self) -> bool:
        """Entering the mode needs a position estimate (ArduCopter's requires_GPS)."""
        return self in _POSITION_MODES

    @property
    def allows_arming(self) -> bool:
        """ArduCopter's Mode::allows_arming for a GCS arm request."""
        return self not in _NO_ARMING

    @classmethod
    def from_number(cls, number: int) -> CopterMode | None:
        for mode in cls:
            if mode.value == number:
                return mode
        return None


_POSITION_MODES = frozenset(
    {
        CopterMode.AUTO,
        CopterMode.GUIDED,
        CopterMode.LOITER,
        CopterMode.RTL,
        CopterMode.POSHOLD,
        CopterMode.BRAKE,
        CopterMode.SMART_RTL,
    }
)
_NO_ARMING = frozenset(
    {CopterMode.AUTO, CopterMode.RTL, CopterMode.LAND, CopterMode.BRAKE, CopterMode.SMART_RTL}
)


def copter_base_mode(mode: CopterMode, armed: bool) -> int:
    """HEARTBEAT.base_mode for a mode and arming state (module docstring)."""
    bits = (
        MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        | MAV_MODE_FLAG_STABILIZE_ENABLED
        | MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    )
    if armed and (mode in _POSITION_MODES or mode is CopterMode.LAND):
        bits |= MAV_MODE_FLAG_GUIDED_ENABLED
    if armed:
        bits |= MAV_MODE_FLAG_SAFETY_ARMED
    return bits
