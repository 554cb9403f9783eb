"""The messages the stand-in sends, built from the vehicle's state, and their PX4 rates.

Rates are PX4's Onboard-link defaults as the real PX4 capture measured them ("Real PX4"
(b)), per wall-clock second; the high-rate attitude/IMU streams run at 35-70 Hz instead of
50-100 Hz (still within 2x of PX4) to spare a small companion computer's CPU. Every
timestamp (time_boot_ms, time_usec) is simulated time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as apm
from pymavlink.dialects.v20 import development as mavlink

from sim.sitl.arducopter import ArduCommander
from sim.sitl.battery import Battery
from sim.sitl.clock import SimClock
from sim.sitl.commander import Commander
from sim.sitl.copter_modes import copter_base_mode
from sim.sitl.dynamics import QballDynamics
from sim.sitl.geo import GeoOrigin
from sim.sitl.modes import base_mode

MAV_TYPE_QUADROTOR = 2
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_AUTOPILOT_PX4 = 12

# MAV_SYS_STATUS_SENSOR bits
SENSOR_GYRO = 0x1
SENSOR_ACCEL = 0x2
SENSOR_MAG = 0x4
SENSOR_ABS_PRESSURE = 0x8
SENSOR_GPS = 0x20
SENSOR_VISION_POSITION = 0x80
SENSOR_ANGULAR_RATE_CONTROL = 0x400
SENSOR_ATTITUDE_STABILIZATION = 0x800
SENSOR_YAW_POSITION = 0x1000
SENSOR_Z_ALTITUDE_CONTROL = 0x2000
SENSOR_XY_POSITION_CONTROL = 0x4000
SENSOR_MOTOR_OUTPUTS = 0x8000
SENSOR_AHRS = 0x200000
SENSOR_BATTERY = 0x2000000
SENSOR_PREARM_CHECK = 0x10000000

_BASE_SENSORS = (
    SENSOR_GYRO
    | SENSOR_ACCEL
    | SENSOR_MAG
    | SENSOR_ABS_PRESSURE
    | SENSOR_ANGULAR_RATE_CONTROL
    | SENSOR_ATTITUDE_STABILIZATION
    | SENSOR_YAW_POSITION
    | SENSOR_Z_ALTITUDE_CONTROL
    | SENSOR_XY_POSITION_CONTROL
    | SENSOR_MOTOR_OUTPUTS
    | SENSOR_AHRS
    | SENSOR_BATTERY
)

#: Default stream rates in Hz (wall clock); PX4's measured Onboard rates in the comments.
DEFAULT_RATES_HZ: dict[str, float] = {
    "HEARTBEAT": 1.0,  # 0.98
    "SYS_STATUS": 5.0,  # 4.9
    "SYSTEM_TIME": 1.0,  # 0.98
    "PING": 1.0,  # 1.18 incl. replies
    "GPS_RAW_INT": 8.0,  # 7.85
    "SCALED_PRESSURE": 1.0,  # 0.98
    "ATTITUDE": 70.0,  # 98
    "ATTITUDE_QUATERNION": 35.0,  # 49
    "LOCAL_POSITION_NED": 30.0,  # 29.4
    "GLOBAL_POSITION_INT": 35.0,  # 49
    "SERVO_OUTPUT_RAW": 10.0,  # 9.8
    "MISSION_CURRENT": 1.0,  # 0.98
    "VFR_HUD": 10.0,  # 9.8
    "ATTITUDE_TARGET": 10.0,  # 9.8
    "POSITION_TARGET_LOCAL_NED": 10.0,  # 9.8
    "HIGHRES_IMU": 35.0,  # 49
    "DISTANCE_SENSOR": 10.0,  # 9.8
    "ALTITUDE": 10.0,  # 9.8
    "BATTERY_STATUS": 0.5,  # 0.48
    "ESTIMATOR_STATUS": 1.0,  # 0.98
    "VIBRATION": 0.5,  # 0.48
    "HOME_POSITION": 0.5,  # 0.48
    "EXTENDED_SYS_STATE": 5.0,  # 4.9 until MAVSDK sets 1 Hz
    "ODOMETRY": 30.0,  # 29.4
    "CURRENT_MODE": 0.5,  # 0.48
}

#: Messages a REQUEST_MESSAGE may ask for beyond the streams.
ON_REQUEST = ("AUTOPILOT_VERSION", "GPS_GLOBAL_ORIGIN")

#: ArduPilot's own messages (ardupilotmega dialect) that the ArduPilot flavour sends.
ARDUPILOT_MESSAGES = ("WIND", "EKF_STATUS_REPORT")

_MSG_IDS: dict[str, int] = {
    **{
        name: int(getattr(mavlink, f"MAVLINK_MSG_ID_{name}"))
        for name in (*DEFAULT_RATES_HZ, *ON_REQUEST, "EXTENDED_SYS_STATE")
    },
    **{name: int(getattr(apm, f"MAVLINK_MSG_ID_{name}")) for name in ARDUPILOT_MESSAGES},
}
MSG_NAMES: dict[int, str] = {v: k for k, v in _MSG_IDS.items()}

_GRAVITY = 9.80665
_FLIGHT_SW_VERSION = 0x010F00FF  # 1.15.0 official
_CAPABILITIES = 59647  # what the PX4 capture reported (0xE8FF)


def _clamp(value: float, lo: int, hi: int) -> int:
    """An integer wire field, saturated to its type's range (NaN -> lo)."""
    if not math.isfinite(value):
        return lo if math.isnan(value) else (hi if value > 0 else lo)
    return max(lo, min(hi, int(value)))


def msg_id(name: str) -> int:
    return _MSG_IDS[name]


@dataclass(frozen=True)
class SensorSetup:
    positioning: str  # "vision" or "gps"
    global_origin: bool
    gps_error_m: float = 0.0
    receiver_eph_m: float = 0.0  # indoors: a GPS receiver's own eph beside the feed (0: none)


class TelemetryBuilder:
    """Builds each outgoing message from the commander, dynamics, battery and clock."""

    def __init__(
        self,
        commander: Commander | ArduCommander,
        dynamics: QballDynamics,
        battery: Battery,
        clock: SimClock,
        origin: GeoOrigin,
        sensors: SensorSetup,
        rng: np.random.Generator,
    ) -> None:
        self.cmd = commander
        self.dyn = dynamics
        self.battery = battery
        self.clock = clock
        self.origin = origin
        self.sensors = sensors
        self._rng = rng
        self._ping_seq = 0
        self._builders = {
            name: getattr(self, f"_{name.lower()}")
            for name in _MSG_IDS
            if hasattr(self, f"_{name.lower()}")
        }

    def can_build(self, name: str) -> bool:
        return name in self._builders

    def build(self, name: str) -> Any:
        """The message now; None when there is nothing to send (no position estimate yet)."""
        return self._builders[name]()

    def _ready(self) -> bool:
        return self.cmd.estimator_ready(self.clock.sim_s())

    def eph_m(self) -> float:
        """The horizontal position accuracy the estimator reports (1 sigma radial, m): a
        GPS-grade error's sqrt(2) std, else what the positioning is good for."""
        if self.sensors.gps_error_m > 0.0:
            return math.sqrt(2.0) * self.sensors.gps_error_m
        return 0.5 if self.sensors.positioning == "gps" else 0.02

    # ---------------------------------------------------------------- time
    def _boot_ms(self) -> int:
        return int(self.clock.sim_s() * 1000.0) & 0xFFFFFFFF

    def _usec(self) -> int:
        return int(self.clock.sim_s() * 1e6)

    # ---------------------------------------------------------------- sensors
    def sensor_bits(self) -> int:
        bits = _BASE_SENSORS
        if self.sensors.positioning == "vision":
            bits |= SENSOR_VISION_POSITION
        if self.sensors.positioning == "gps" or self.sensors.global_origin:
            bits |= SENSOR_GPS
        return bits

    def _position_bits(self) -> int:
        return SENSOR_GPS | SENSOR_VISION_POSITION

    # ---------------------------------------------------------------- builders
    def _heartbeat(self) -> Any:
        c = self.cmd
        assert isinstance(c, Commander)
        return mavlink.MAVLink_heartbeat_message(
            MAV_TYPE_QUADROTOR,
            MAV_AUTOPILOT_PX4,
            base_mode(c.mode, c.armed),
            c.mode.custom_mode,
            c.system_status,
            3,
        )

    def _sys_status(self) -> Any:
        present = self.sensor_bits() | SENSOR_PREARM_CHECK
        health = present
        if not self.cmd.prearm_ok(self.clock.sim_s(), self.clock.wall_s()):
            health &= ~SENSOR_PREARM_CHECK
        if not self._ready():
            health &= ~self._position_bits()  # cold start: no position estimate yet
        b = self.battery
        return mavlink.MAVLink_sys_status_message(
            present,
            present,
            health,
            250,
            _clamp(b.voltage_v * 1000, 0, 65534),
            _clamp(b.current_a * 100, -1, 32767),
            self._remaining_percent(),
            0,
            0,
            0,
            0,
            0,
            0,
        )

    def _system_time(self) -> Any:
        unix_us = int((self.clock.unix_at_start_s + self.clock.sim_s()) * 1e6)
        return mavlink.MAVLink_system_time_message(unix_us, self._boot_ms())

    def _ping(self) -> Any:
        self._ping_seq = (self._ping_seq + 1) & 0xFFFFFFFF
        return mavlink.MAVLink_ping_message(self._usec(), self._ping_seq, 0, 0)

    def _geodetic(self) -> tuple[int, int, int]:
        n, e, d = (float(v) for v in self.dyn.estimate)
        lat, lon, alt = self.origin.to_geodetic(n, e, d)
        return (
            _clamp(lat * 1e7, -900_000_000, 900_000_000),
            _clamp(lon * 1e7, -1_800_000_000, 1_800_000_000),
            _clamp(alt * 1000, -(2**31), 2**31 - 1),
        )

    def _gps_raw_int(self) -> Any:
        v = self.dyn.velocity
        gps = self.sensors.positioning == "gps"
        if gps or self.sensors.receiver_eph_m > 0.0:
            lat, lon, alt = self._geodetic()
            speed = math.hypot(float(v[0]), float(v[1]))
            cog = int(math.degrees(math.atan2(float(v[1]), float(v[0]))) % 360 * 100)
            # Indoors the receiver still reports its own fix; the estimator uses the feed.
            eph = self.eph_m() if gps else self.sensors.receiver_eph_m
            return mavlink.MAVLink_gps_raw_int_message(
                self._usec(),
                3 if self._ready() else 1,
                lat,
                lon,
                alt,
                _clamp(eph * 100, 0, 65534),  # PX4: eph in cm
                _clamp(eph * 150, 0, 65534),
                _clamp(speed * 100, 0, 65534),
                cog,
                12,
                alt,
                _clamp(eph * 1000, 0, 2**32 - 1),  # h_acc mm
                _clamp(eph * 1500, 0, 2**32 - 1),
                200,
                0,
                0,
            )
        # Indoors: no GPS receiver fix (PX4 without GPS reports fix type 0).
        return mavlink.MAVLink_gps_raw_int_message(
            self._usec(), 0, 0, 0, 0, 65535, 65535, 65535, 65535, 0, 0, 0, 0, 0, 0, 0
        )

    def _scaled_pressure(self) -> Any:
        alt = self.origin.alt_m - float(self.dyn.position[2])
        press_hpa = 1013.25 * (1.0 - 2.25577e-5 * alt) ** 5.25588
        return mavlink.MAVLink_scaled_pressure_message(self._boot_ms(), press_hpa, 0.0, 2000, 0)

    def _attitude_angles(self) -> tuple[float, float, float]:
        """Roll/pitch that a multicopter needs for its horizontal acceleration, and yaw."""
        a_n, a_e = float(self.dyn.acceleration[0]), float(self.dyn.acceleration[1])
        yaw = self.dyn.yaw_rad
        fwd = a_n * math.cos(yaw) + a_e * math.sin(yaw)
        right = -a_n * math.sin(yaw) + a_e * math.cos(yaw)
        pitch = -math.atan2(fwd, _GRAVITY)
        roll = math.atan2(right, _GRAVITY)
        return roll, pitch, yaw

    def _quaternion(self) -> tuple[float, float, float, float]:
        roll, pitch, yaw = self._attitude_angles()
        cr, sr = math.cos(roll / 2), math.sin(roll / 2)
        cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
        cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
        return (
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        )

    def _attitude(self) -> Any:
        roll, pitch, yaw = self._attitude_angles()
        return mavlink.MAVLink_attitude_message(
            self._boot_ms(), roll, pitch, yaw, 0.0, 0.0, self.dyn.yaw_rate_radps
        )

    def _attitude_quaternion(self) -> Any:
        q = self._quaternion()
        return mavlink.MAVLink_attitude_quaternion_message(
            self._boot_ms(), *q, 0.0, 0.0, self.dyn.yaw_rate_radps, (0.0, 0.0, 0.0, 0.0)
        )

    def _local_position_ned(self) -> Any:
        if not self._ready():
            return None
        n, e, d = (float(x) for x in self.dyn.estimate)
        vn, ve, vd = (float(x) for x in self.dyn.velocity)
        return mavlink.MAVLink_local_position_ned_message(self._boot_ms(), n, e, d, vn, ve, vd)

    def _global_position_int(self) -> Any:
        if not self._ready():
            return None
        lat, lon, alt = self._geodetic()
        rel_mm = _clamp(
            (self.cmd.home_ned[2] - float(self.dyn.estimate[2])) * 1000, -(2**31), 2**31 - 1
        )
        vn, ve, vd = (_clamp(float(x) * 100, -32768, 32767) for x in self.dyn.velocity)
        hdg = int(math.degrees(self.dyn.yaw_rad) % 360.0 * 100) % 36000
        return mavlink.MAVLink_global_position_int_message(
            self._boot_ms(), lat, lon, alt, rel_mm, vn, ve, vd, hdg
        )

    def _servo_output_raw(self) -> Any:
        pwm = 1500 if self.cmd.armed else 900
        return mavlink.MAVLink_servo_output_raw_message(
            self._usec() & 0xFFFFFFFF,
            0,
            pwm,
            pwm,
            pwm,
            pwm,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
        )

    def _mission_current(self) -> Any:
        return mavlink.MAVLink_mission_current_message(0, 0, 1, 0)

    def _vfr_hud(self) -> Any:
        v = self.dyn.velocity
        speed = math.hypot(float(v[0]), float(v[1]))
        heading = int(math.degrees(self.dyn.yaw_rad) % 360.0)
        alt = self.origin.alt_m - float(self.dyn.estimate[2])
        throttle = 50 if self.cmd.armed else 0
        return mavlink.MAVLink_vfr_hud_message(speed, speed, heading, throttle, alt, -float(v[2]))

    def _attitude_target(self) -> Any:
        return mavlink.MAVLink_attitude_target_message(
            self._boot_ms(), 0, self._quaternion(), 0.0, 0.0, 0.0, 0.5 if self.cmd.armed else 0.0
        )

    def _position_target_local_ned(self) -> Any:
        target = self.cmd.control_target()
        pos = (math.nan, math.nan, math.nan)
        if target is not None and target.position_ned is not None and not self.cmd.failsafe:
            pos = target.position_ned
        return mavlink.MAVLink_position_target_local_ned_message(
            self._boot_ms(),
            1,
            0,
            pos[0],
            pos[1],
            pos[2],
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            self.dyn.yaw_rad,
            0.0,
        )

    def _highres_imu(self) -> Any:
        a = self.dyn.acceleration
        noise = self._rng.standard_normal(3) * 0.02
        alt = self.origin.alt_m - float(self.dyn.position[2])
        return mavlink.MAVLink_highres_imu_message(
            self._usec(),
            float(a[0] + noise[0]),
            float(a[1] + noise[1]),
            float(a[2] - _GRAVITY + noise[2]),
            0.0,
            0.0,
            self.dyn.yaw_rate_radps,
            0.21,
            0.0,
            0.42,
            1013.25 - alt * 0.12,
            0.0,
            alt,
            20.0,
            0x1FFF,
            0,
        )

    def _distance_sensor(self) -> Any:
        dist_cm = _clamp(max(0.0, -float(self.dyn.position[2])) * 100 + 2, 0, 65535)
        return mavlink.MAVLink_distance_sensor_message(
            self._boot_ms(), 1, 1000, dist_cm, 0, 0, 25, 0, 0.0, 0.0, (0.0, 0.0, 0.0, 0.0), 100
        )

    def _altitude(self) -> Any:
        d = float(self.dyn.estimate[2])
        amsl = self.origin.alt_m - d
        rel = self.cmd.home_ned[2] - d
        return mavlink.MAVLink_altitude_message(
            self._usec(), amsl, amsl, -d, rel, -d, max(0.0, -float(self.dyn.position[2]))
        )

    def _remaining_percent(self) -> int:
        """battery_remaining: whole percent, or -1 (unknown) during a battery_unknown fault."""
        faults = self.cmd.faults
        if faults.active(faults.battery_unknown, self.clock.sim_s()):
            return -1
        return int(_clamp(round(self.battery.charge * 100), 0, 100))

    def _battery_status(self) -> Any:
        b = self.battery
        cell_mv = _clamp(b.cell_voltage_v * 1000, 0, 65534)
        voltages = [cell_mv] * min(b.cells, 10) + [65535] * (10 - min(b.cells, 10))
        low, critical = self.cmd.battery_thresholds()
        if b.charge <= critical:
            charge_state = 3  # CRITICAL
        elif b.charge <= low:
            charge_state = 2  # LOW
        else:
            charge_state = 1  # OK
        return mavlink.MAVLink_battery_status_message(
            0,
            1,
            1,
            2500,
            voltages,
            _clamp(b.current_a * 100, -1, 32767),
            _clamp(b.consumed_mah, -1, 2**31 - 1),
            -1,
            self._remaining_percent(),
            _clamp(b.time_remaining_s, 0, 2**31 - 1),
            charge_state,
            (0, 0, 0, 0),
            0,
            0,
        )

    def _estimator_status(self) -> Any:
        eph = self.eph_m()
        flags = 0x3FF if self._ready() else 0x1  # attitude only during the cold start
        return mavlink.MAVLink_estimator_status_message(
            self._usec(), flags, 0.1, 0.1, 0.1, 0.1, 0.0, 0.0, eph, max(0.02, 1.5 * eph)
        )

    def _vibration(self) -> Any:
        return mavlink.MAVLink_vibration_message(self._usec(), 0.01, 0.01, 0.01, 0, 0, 0)

    def _home_position(self) -> Any:
        if not self._ready():
            return None  # no home before the estimator has a position
        n, e, d = self.cmd.home_ned
        lat, lon, alt = self.origin.to_geodetic(n, e, d)
        return mavlink.MAVLink_home_position_message(
            int(lat * 1e7),
            int(lon * 1e7),
            int(alt * 1000),
            n,
            e,
            d,
            (1.0, 0.0, 0.0, 0.0),
            0.0,
            0.0,
            0.0,
            self._usec(),
        )

    def _extended_sys_state(self) -> Any:
        return mavlink.MAVLink_extended_sys_state_message(0, int(self.cmd.landed_state))

    def _odometry(self) -> Any:
        n, e, d = (float(x) for x in self.dyn.estimate)
        vn, ve, vd = (float(x) for x in self.dyn.velocity)
        nan21 = [math.nan] * 21
        return mavlink.MAVLink_odometry_message(
            self._usec(),
            1,
            1,
            n,
            e,
            d,
            self._quaternion(),
            vn,
            ve,
            vd,
            0.0,
            0.0,
            self.dyn.yaw_rate_radps,
            nan21,
            nan21,
            0,
            8,
            100,
        )

    def _current_mode(self) -> Any:
        return mavlink.MAVLink_current_mode_message(
            0, self.cmd.mode.custom_mode, self.cmd.intended_mode.custom_mode
        )

    def _autopilot_version(self) -> Any:
        return mavlink.MAVLink_autopilot_version_message(
            _CAPABILITIES,
            _FLIGHT_SW_VERSION,
            _FLIGHT_SW_VERSION,
            0,
            1,
            list(b"plumesit"),
            [0] * 8,
            [0] * 8,
            0,
            0,
            0x504C554D45534954,
            [0] * 18,
        )

    def _gps_global_origin(self) -> Any:
        o = self.origin
        return mavlink.MAVLink_gps_global_origin_message(
            int(o.lat_deg * 1e7), int(o.lon_deg * 1e7), int(o.alt_m * 1000), self._usec()
        )

    # ---------------------------------------------------------------- events
    def statustext(self, severity: int, text: str) -> Any:
        return mavlink.MAVLink_statustext_message(severity, text.encode()[:50], 0, 0)

    def command_ack(
        self, command: int, result: int, target_system: int, target_component: int
    ) -> Any:
        return mavlink.MAVLink_command_ack_message(
            command, result, 0, 0, target_system, target_component
        )


_ARDUCOPTER_VERSION = (4 << 24) | (6 << 16) | (2 << 8) | 255  # 4.6.2 official
_EKF_FLAGS_OK = 0x01 | 0x02 | 0x04 | 0x08 | 0x10 | 0x20 | 0x100 | 0x200  # att..pred_pos_abs


class ArduTelemetryBuilder(TelemetryBuilder):
    """The ArduCopter flavour: its heartbeat and version, WIND (#168, the world's wind) and
    EKF_STATUS_REPORT (#193), both from the ardupilotmega dialect.

    ``wind`` returns the last sampled world wind (NED, m/s) or None when it is missing.
    """

    def __init__(self, *args: Any, wind: Any, **kw: Any) -> None:
        self._wind_source = wind
        super().__init__(*args, **kw)

    def _heartbeat(self) -> Any:
        c = self.cmd
        assert isinstance(c, ArduCommander)
        return mavlink.MAVLink_heartbeat_message(
            MAV_TYPE_QUADROTOR,
            MAV_AUTOPILOT_ARDUPILOTMEGA,
            copter_base_mode(c.mode, c.armed),
            c.mode.custom_mode,
            c.system_status,
            3,
        )

    def _autopilot_version(self) -> Any:
        return mavlink.MAVLink_autopilot_version_message(
            _CAPABILITIES,
            _ARDUCOPTER_VERSION,
            0,
            0,
            0,
            list(b"1ebd4d99"),
            [0] * 8,
            [0] * 8,
            0x1209,
            0x5740,
            0x504C554D45534954,
            [0] * 18,
        )

    def _wind(self) -> Any:
        wind = self._wind_source()
        if wind is None:
            return None
        wn, we = wind
        speed = math.hypot(wn, we)
        from_deg = math.degrees(math.atan2(-we, -wn)) % 360.0 if speed > 0.0 else 0.0
        return apm.MAVLink_wind_message(from_deg, speed, 0.0)

    def _ekf_status_report(self) -> Any:
        ready = self._ready()
        ratio = min(1.0, self.eph_m() / 5.0)
        return apm.MAVLink_ekf_status_report_message(
            _EKF_FLAGS_OK if ready else 0x01, 0.05, ratio, 0.05, 0.05, 0.0, 0.0
        )
