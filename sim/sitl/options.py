"""``SitlOptions``: everything about one stand-in run, usually from ``cfg.sitl`` (SitlConfig)."""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from typing import Any

from companion.config import Config
from sim.sitl.faults import FaultSpec
from sim.sitl.params import ARDUPILOT_STREAM_PARAMS

AUTOPILOTS = ("px4", "ardupilot")
STREAM_GROUPS = tuple(name for name, _ in ARDUPILOT_STREAM_PARAMS)


@dataclass(frozen=True)
class SitlOptions:
    """One run's link, timing, vehicle and fault settings (units in the names).

    ``SitlOptions.from_config(cfg, port=..., ...)`` takes the ``[sitl]`` section and
    overrides; the bare constructor gives the same defaults as SitlConfig.

    The flavour and the real autopilots' habits (docs/MAVLINK.md, "Stand-in flavours"):

    * ``autopilot``: "px4" (PX4 SIH-like, the default) or "ardupilot" (ArduCopter 4.6-like:
      its heartbeat and custom modes, GUIDED's rules, the SRn_* stream-rate rule);
    * ``sticky_offboard`` (PX4): after a landing from OFFBOARD, PX4 returns to OFFBOARD on
      disarm and is not armable until put in HOLD (real PX4 did; on by default);
    * ``height_bias_m`` (PX4): local NED z on the ground at boot (real PX4 SIH with GPS/baro:
      -0.6 .. +0.76 m boot to boot); relative altitude stays right;
    * ``gps_error_m``: a GPS-grade position error (std per horizontal axis of a slowly
      wandering error, correlation ``gps_error_tau_s``; real SIH: 0.3-0.8 m), reported as
      eph in GPS_RAW_INT, ESTIMATOR_STATUS (PX4) and EKF_STATUS_REPORT (ArduPilot);
    * ``receiver_eph_m`` (vision positioning): a GPS receiver beside the indoor feed,
      reporting a 3D fix with this eph in GPS_RAW_INT while the estimator's accuracy
      (ESTIMATOR_STATUS) stays the feed's; real PX4 SIH with the vision feed: eph 0.9 m;
      0 (default): no receiver, fix type 0;
    * ``stale_takeoff_alt_m`` (PX4): a NAV_TAKEOFF without an altitude climbs to this,
      whatever MIS_TAKEOFF_ALT was set to (real PX4 SIH: "Using default takeoff altitude:
      2.5 m" in one flight of three, although mavsdk's set_takeoff_altitude(0.7) had been
      acknowledged); None (default): MIS_TAKEOFF_ALT;
    * ``xy_speed_max_mps``: the autopilot's horizontal speed limit at boot (PX4
      MPC_XY_VEL_MAX, ArduPilot WPNAV_SPEED; real defaults 12 and 10 m/s); None: the
      vehicle's ``max_speed_mps`` (the Qball);
    * ``cold_start_s``: simulated seconds from boot until the estimator has a position and
      the vehicle is armable (real ArduCopter SITL: about 42 s, real PX4 SIH about 4 s);
    * ``stream_rates_hz`` (ArduPilot): SR0_* at boot, e.g. {"POSITION": 10}; real default
      all 0 (almost no telemetry until the client asks);
    * ``disarm_delay_s`` (ArduPilot): DISARM_DELAY, auto-disarm on the ground (real: 10 s).

    * ``params`` (not in the config: ``companion sitl --param NAME=VALUE``): autopilot
      parameters set at start.
    """

    host: str = "127.0.0.1"
    port: int = 14580
    client_port: int = 14540
    gcs_port: int | None = 14550
    speed_factor: float = 1.0
    seed: int | None = None
    faults: FaultSpec = field(default_factory=FaultSpec)
    positioning: str = "vision"
    global_origin: bool = True
    home_lat_deg: float = 47.3977427
    home_lon_deg: float = 8.5455953
    home_alt_m: float = 488.0
    vertical_speed_mps: float | None = None
    response_time_s: float = 0.3
    position_gain_per_s: float = 1.5
    position_noise_m: float = 0.003
    tracking_jitter_mps: float = 0.01
    jitter_tau_s: float = 2.0
    failsafe_sink_mps: float = 0.0
    offboard_loss_min_wall_s: float = 0.3
    disarm_land_s: float = 2.0
    disarm_preflight_s: float = 10.0
    gas_rate_hz: float = 10.0
    wind_rate_hz: float = 2.0
    telemetry_rate_scale: float = 1.0
    battery_cells: int = 3
    battery_capacity_mah: float = 2500.0
    battery_low_fraction: float = 0.15
    battery_critical_fraction: float = 0.07
    autopilot: str = "px4"
    sticky_offboard: bool = True
    height_bias_m: float = 0.0
    gps_error_m: float = 0.0
    gps_error_tau_s: float = 30.0
    receiver_eph_m: float = 0.0
    stale_takeoff_alt_m: float | None = None
    xy_speed_max_mps: float | None = None
    cold_start_s: float = 0.0
    stream_rates_hz: dict[str, float] = field(default_factory=dict)
    disarm_delay_s: int = 10
    #: PX4 parameters set at start, e.g. (("COM_OBL_RC_ACT", 4),): offboard loss lands
    params: tuple[tuple[str, float], ...] = ()

    def __post_init__(self) -> None:
        if not 0.0 < self.speed_factor <= 20.0:
            raise ValueError(f"speed_factor must be in (0, 20], got {self.speed_factor}")
        if self.autopilot not in AUTOPILOTS:
            raise ValueError(f'autopilot must be "px4" or "ardupilot", got {self.autopilot!r}')
        for name in ("gps_error_m", "receiver_eph_m", "cold_start_s"):
            if not 0.0 <= getattr(self, name) < 1e4:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if not abs(self.height_bias_m) <= 10.0:
            raise ValueError(f"height_bias_m must be within +-10 m, got {self.height_bias_m}")
        if not self.gps_error_tau_s > 0.0:
            raise ValueError(f"gps_error_tau_s must be > 0, got {self.gps_error_tau_s}")
        if self.stale_takeoff_alt_m is not None and not 0.0 < self.stale_takeoff_alt_m <= 120.0:
            raise ValueError("stale_takeoff_alt_m must be in (0, 120]")
        if self.xy_speed_max_mps is not None and not 0.0 < self.xy_speed_max_mps <= 20.0:
            raise ValueError(f"xy_speed_max_mps must be in (0, 20], got {self.xy_speed_max_mps}")
        for group, hz in self.stream_rates_hz.items():
            if group not in STREAM_GROUPS or not 0.0 <= hz <= 50.0:
                raise ValueError(
                    f"stream_rates_hz: {group}={hz} (groups {', '.join(STREAM_GROUPS)}, 0-50 Hz)"
                )
        if not 0 <= self.disarm_delay_s <= 127:
            raise ValueError(f"disarm_delay_s must be in 0..127, got {self.disarm_delay_s}")
        if self.positioning not in ("vision", "gps"):
            raise ValueError(f'positioning must be "vision" or "gps", got {self.positioning!r}')
        for name in ("port", "client_port"):
            value = getattr(self, name)
            if not 0 <= value <= 65535:
                raise ValueError(f"{name} must be a UDP port, got {value}")

    @classmethod
    def from_config(cls, cfg: Config, **overrides: Any) -> SitlOptions:
        data = cfg.sitl.model_dump()
        data["faults"] = FaultSpec.parse(data["faults"])
        data["gcs_port"] = data["gcs_port"] or None
        known = {f.name for f in fields(cls)}
        opts = cls(**{k: v for k, v in data.items() if k in known})
        return replace(opts, **overrides) if overrides else opts


def parse_param(text: str) -> tuple[str, float]:
    """``"NAME=VALUE"`` (``companion sitl --param``) -> (NAME, VALUE); ValueError if not."""
    name, sep, value = text.partition("=")
    try:
        number = float(value)
    except ValueError:
        number = float("nan")
    if not sep or not name.strip() or number != number:
        raise ValueError(f"--param {text!r}: expected NAME=NUMBER, e.g. COM_OBL_RC_ACT=4")
    return name.strip().upper(), number
