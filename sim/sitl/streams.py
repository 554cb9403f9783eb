"""ArduPilot's stream-rate rule: which messages go out on a link, and how often.

ArduPilot sends almost nothing by default (every SRn_* is 0): a HEARTBEAT at 1 Hz, and
answers to requests. A message streams when the client asks, in one of three ways:

* ``SRn_<group>`` parameters (n = the MAVLink channel: 0 the client link, 1 the ground
  station link): every message of the group at that rate;
* REQUEST_DATA_STREAM (#66): sets that group's SRn_* (ArduPilot stores the rate in the
  parameter); MAV_DATA_STREAM_ALL (0) sets every group; start_stop 0 = rate 0;
* MAV_CMD_SET_MESSAGE_INTERVAL: one message at its own interval, whatever its group says;
  interval 0 returns it to its group's rate, -1 stops it.

The groups are ArduCopter 4.6's (ArduCopter/GCS_Mavlink.cpp), restricted to the messages
the stand-in simulates (in each group's order):
"""

from __future__ import annotations

from dataclasses import dataclass, field

from sim.sitl.params import ARDUPILOT_STREAM_PARAMS, ParamTable

#: SRn_<group> -> its messages (ArduCopter's lists, minus what the stand-in does not model).
STREAM_GROUP_MESSAGES: dict[str, tuple[str, ...]] = {
    "RAW_SENS": ("SCALED_PRESSURE",),  # + RAW_IMU, SCALED_IMU2/3, SCALED_PRESSURE2/3
    "EXT_STAT": ("SYS_STATUS", "MISSION_CURRENT", "GPS_RAW_INT"),  # + POWER_STATUS, MEMINFO,
    # NAV_CONTROLLER_OUTPUT, FENCE_STATUS, POSITION_TARGET_GLOBAL_INT
    "RC_CHAN": ("SERVO_OUTPUT_RAW",),  # + RC_CHANNELS
    "RAW_CTRL": (),
    "POSITION": ("GLOBAL_POSITION_INT", "LOCAL_POSITION_NED"),
    "EXTRA1": ("ATTITUDE",),  # + SIMSTATE, AHRS2, PID_TUNING
    "EXTRA2": ("VFR_HUD",),
    "EXTRA3": (  # + AHRS, TERRAIN_*, MAG_CAL_*, RPM, ESC_TELEMETRY, ...
        "SYSTEM_TIME",
        "WIND",
        "DISTANCE_SENSOR",
        "BATTERY_STATUS",
        "EKF_STATUS_REPORT",
        "VIBRATION",
    ),
    "PARAMS": (),
    "ADSB": (),
}
DATA_STREAM_GROUPS: dict[int, str] = {sid: g for g, sid in ARDUPILOT_STREAM_PARAMS if sid > 0}
MAV_DATA_STREAM_ALL = 0
ALWAYS: dict[str, float] = {"HEARTBEAT": 1.0}  # seconds between; whatever the SRn_* say


@dataclass
class ArduStreams:
    """One link's stream plan: SRn_* from the parameter table, plus interval overrides."""

    channel: int
    overrides: dict[str, float | None] = field(default_factory=dict)  # None: stopped

    def intervals(self, params: ParamTable) -> dict[str, float]:
        """Message name -> seconds between sends, for every message that streams now."""
        out = dict(ALWAYS)
        for group, names in STREAM_GROUP_MESSAGES.items():
            hz = params.get(f"SR{self.channel}_{group}")
            if hz > 0.0:
                for name in names:
                    out.setdefault(name, 1.0 / hz)
        for name, interval in self.overrides.items():
            if interval is None:
                out.pop(name, None)
            else:
                out[name] = interval
        return out

    def set_interval(self, name: str, interval_us: float) -> None:
        """MAV_CMD_SET_MESSAGE_INTERVAL: <0 stop, 0 back to the group's rate, >0 that."""
        if interval_us < 0:
            self.overrides[name] = None
        elif interval_us == 0:
            self.overrides.pop(name, None)
        else:
            self.overrides[name] = max(interval_us / 1e6, 0.005)

    def request_data_stream(
        self, params: ParamTable, stream_id: int, rate_hz: int, start: bool
    ) -> bool:
        """REQUEST_DATA_STREAM: store the rate in SRn_<group> (every group for ALL)."""
        if stream_id == MAV_DATA_STREAM_ALL:
            groups = list(DATA_STREAM_GROUPS.values())
        elif stream_id in DATA_STREAM_GROUPS:
            groups = [DATA_STREAM_GROUPS[stream_id]]
        else:
            return False
        hz = max(0, min(50, int(rate_hz))) if start else 0
        for group in groups:
            params.set_value(f"SR{self.channel}_{group}", hz)
        return True
