"""The stand-in's parameter tables and the (non-extended) parameter protocol encodings.

PX4 sends INT32 parameters "bytewise": the int32's bytes reinterpreted as the float
``param_value`` (param_type 6); ArduPilot sends its integer parameters (INT8 / INT16 /
INT32) "cast": the integer's value as a float. REAL32 parameters (type 9) travel as they
are in both. A PARAM_SET is
answered with PARAM_VALUE carrying the stored type and value; unknown names get no answer
(MAVLINK.md §5). The autopilot reads its own behaviour (COM_OF_LOSS_T, COM_DISARM_LAND,
MPC_XY_VEL_MAX; ArduPilot's WPNAV_SPEED, DISARM_DELAY, SRn_*, ...) from its table, so a
PARAM_SET changes what the stand-in does.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

MAV_PARAM_TYPE_INT8 = 2
MAV_PARAM_TYPE_INT16 = 4
MAV_PARAM_TYPE_INT32 = 6
MAV_PARAM_TYPE_REAL32 = 9
_INT_TYPES = (MAV_PARAM_TYPE_INT8, MAV_PARAM_TYPE_INT16, MAV_PARAM_TYPE_INT32)


@dataclass
class Param:
    name: str
    value: float | int
    param_type: int
    min_value: float = -math.inf
    max_value: float = math.inf


def int32_to_wire(value: int) -> float:
    """INT32 parameter -> the float field, bytewise (PX4's encoding)."""
    return float(struct.unpack("<f", struct.pack("<i", int(value)))[0])


def wire_to_int32(value: float) -> int:
    """The float field of an INT32 PARAM_SET -> int32, bytewise."""
    return int(struct.unpack("<i", struct.pack("<f", value))[0])


class ParamTable:
    """Named parameters with fixed order (param_index), types and wire encoding.

    ``bytewise`` True: PX4's INT32 encoding; False: ArduPilot's (the value cast to float).
    """

    def __init__(self, params: list[Param], *, bytewise: bool = True) -> None:
        self._params = list(params)
        self._index = {p.name: i for i, p in enumerate(self._params)}
        self.bytewise = bytewise
        self.version = 0  # bumped by every change (the stand-in re-reads what depends on it)

    def __len__(self) -> int:
        return len(self._params)

    def __contains__(self, name: str) -> bool:
        return name in self._index

    def get(self, name: str) -> float:
        return float(self._params[self._index[name]].value)

    def index_of(self, name: str) -> int:
        return self._index[name]

    def by_index(self, index: int) -> Param | None:
        if 0 <= index < len(self._params):
            return self._params[index]
        return None

    def by_name(self, name: str) -> Param | None:
        i = self._index.get(name)
        return None if i is None else self._params[i]

    def all(self) -> list[Param]:
        return list(self._params)

    def set_from_wire(self, name: str, wire_value: float) -> Param | None:
        """Apply a PARAM_SET; returns the parameter (changed or not), None if unknown.

        Values outside the parameter's range or not finite are refused: the stored value
        stays and is what the PARAM_VALUE reply carries (the client then sees the refusal).
        """
        param = self.by_name(name)
        if param is None:
            return None
        candidate: float | int
        if param.param_type in _INT_TYPES:
            if self.bytewise and param.param_type == MAV_PARAM_TYPE_INT32:
                candidate = wire_to_int32(wire_value)
            elif math.isfinite(wire_value):
                candidate = round(wire_value)
            else:
                return param
        else:
            candidate = float(wire_value)
        if math.isfinite(candidate) and param.min_value <= candidate <= param.max_value:
            param.value = candidate
            self.version += 1
        return param

    def set_checked(self, name: str, value: float) -> None:
        """Set a parameter by value (the stand-in's ``params`` option); ValueError for an
        unknown name, a value outside its range or a fraction given to an INT32."""
        param = self.by_name(name)
        if param is None:
            raise ValueError(f"unknown parameter {name!r}")
        if not (math.isfinite(value) and param.min_value <= value <= param.max_value):
            raise ValueError(
                f"{name} = {value:g} is outside {param.min_value:g}..{param.max_value:g}"
            )
        if param.param_type == MAV_PARAM_TYPE_INT32 and value != int(value):
            raise ValueError(f"{name} is an integer parameter, got {value:g}")
        self.set_value(name, value)

    def set_value(self, name: str, value: float) -> None:
        param = self._params[self._index[name]]
        param.value = int(value) if param.param_type in _INT_TYPES else float(value)
        self.version += 1

    def wire_value(self, param: Param) -> float:
        if param.param_type in _INT_TYPES:
            if self.bytewise and param.param_type == MAV_PARAM_TYPE_INT32:
                return int32_to_wire(int(param.value))
            return float(int(param.value))
        return float(param.value)


def px4_params(
    *,
    takeoff_alt_m: float,
    xy_speed_mps: float,
    z_speed_mps: float,
    yaw_rate_degps: float,
    offboard_loss_s: float,
    disarm_land_s: float,
    disarm_preflight_s: float,
    battery_low: float,
    battery_critical: float,
) -> ParamTable:
    """The PX4 parameters the stand-in knows (names, types and meanings as in PX4)."""
    real = MAV_PARAM_TYPE_REAL32
    i32 = MAV_PARAM_TYPE_INT32
    return ParamTable(
        [
            Param("BAT_CRIT_THR", battery_critical, real, 0.0, 1.0),
            Param("BAT_LOW_THR", battery_low, real, 0.0, 1.0),
            Param("COM_DISARM_LAND", disarm_land_s, real, -1.0, 20.0),
            Param("COM_DISARM_PRFLT", disarm_preflight_s, real, -1.0, 20.0),
            Param("COM_FAIL_ACT_T", 5.0, real, 0.0, 25.0),
            Param("COM_OBL_RC_ACT", 0, i32, 0, 5),  # 6, 7 (terminate, disarm): not simulated
            Param("COM_OF_LOSS_T", offboard_loss_s, real, 0.0, 60.0),
            Param("COM_RC_IN_MODE", 1, i32, 0, 4),
            Param("MAV_SYS_ID", 1, i32, 1, 250),
            Param("MIS_TAKEOFF_ALT", takeoff_alt_m, real, 0.0, 120.0),
            Param("MPC_LAND_SPEED", z_speed_mps, real, 0.05, 5.0),
            Param("MPC_XY_VEL_MAX", xy_speed_mps, real, 0.0, 20.0),
            Param("MPC_YAWRAUTO_MAX", yaw_rate_degps, real, 0.0, 360.0),
            Param("MPC_Z_VEL_MAX_DN", z_speed_mps, real, 0.05, 5.0),
            Param("MPC_Z_VEL_MAX_UP", z_speed_mps, real, 0.05, 8.0),
            Param("NAV_ACC_RAD", 0.05, real, 0.01, 200.0),
            Param("NAV_DLL_ACT", 0, i32, 0, 6),
            Param("RTL_RETURN_ALT", takeoff_alt_m, real, 0.0, 150.0),
            Param("SYS_AUTOSTART", 10040, i32, 0, 9_999_999),
        ]
    )


#: ArduPilot's stream groups (SRn_<name>, MAV_DATA_STREAM id), in parameter order.
ARDUPILOT_STREAM_PARAMS = (
    ("RAW_SENS", 1),
    ("EXT_STAT", 2),
    ("RC_CHAN", 3),
    ("RAW_CTRL", 4),
    ("POSITION", 6),
    ("EXTRA1", 10),
    ("EXTRA2", 11),
    ("EXTRA3", 12),
    ("PARAMS", -1),
    ("ADSB", -1),
)


def ardupilot_params(
    *,
    xy_speed_mps: float,
    z_speed_mps: float,
    yaw_rate_degps: float,
    disarm_delay_s: int,
    stream_rates_hz: dict[str, float],
    links: int = 2,
) -> ParamTable:
    """The ArduCopter 4.6 parameters the stand-in knows (names, units, types as ArduPilot's:
    speeds in cm/s, SRn_* per MAVLink channel n, 0 = that stream group off)."""
    real, i8, i16, i32 = (
        MAV_PARAM_TYPE_REAL32,
        MAV_PARAM_TYPE_INT8,
        MAV_PARAM_TYPE_INT16,
        MAV_PARAM_TYPE_INT32,
    )
    params = [
        Param("ATC_RATE_Y_MAX", yaw_rate_degps, real, 0.0, 1080.0),
        Param("DISARM_DELAY", disarm_delay_s, i8, 0, 127),
        Param("LAND_SPEED", round(z_speed_mps * 100), i16, 30, 200),
        Param("RTL_ALT", 0, i32, 0, 300000),
        Param("SYSID_THISMAV", 1, i16, 1, 255),
        Param("WPNAV_RADIUS", 5.0, real, 5.0, 1000.0),
        Param("WPNAV_SPEED", xy_speed_mps * 100.0, real, 0.0, 2000.0),
        Param("WPNAV_SPEED_DN", z_speed_mps * 100.0, real, 1.0, 500.0),
        Param("WPNAV_SPEED_UP", z_speed_mps * 100.0, real, 1.0, 1000.0),
    ]
    for n in range(links):
        for group, _ in ARDUPILOT_STREAM_PARAMS:
            hz = stream_rates_hz.get(group, 0.0) if n == 0 else 0.0
            params.append(Param(f"SR{n}_{group}", round(hz), i16, 0, 50))
    return ParamTable(sorted(params, key=lambda p: p.name), bytewise=False)
