"""The whole mission's configuration: pydantic v2 models, loaded once from TOML.

Every key carries its unit in its name (``_m``, ``_s``, ``_mps``, ``_hz``, ``_deg``).
Unknown keys are rejected everywhere (``extra="forbid"``), so a typo in a field
config is an error at start, not a silently ignored setting in the air.

``load_config(path)`` is the only entry point the rest of the code needs; it raises
``ConfigError`` with one message that names the file, the key and what is wrong.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from companion.errors import ConfigError


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)


class ArenaConfig(_Model):
    """The rectangular search area (paper's assumption 1) and its place in local NED.

    The arena frame is horizontal: x along the arena's x axis, y along its y axis,
    metres from the arena's corner (x = paper's X, y = paper's Z).
    """

    x_min_m: float = Field(0.0, description="arena edge, arena frame")
    x_max_m: float = Field(2.0, description="arena edge, arena frame")
    y_min_m: float = Field(0.0, description="arena edge, arena frame")
    y_max_m: float = Field(2.0, description="arena edge, arena frame")
    altitude_m: float = Field(0.7, gt=0.0, le=120.0, description="flight height above ground")
    start_x_m: float = Field(1.0, description="where the mission starts (the paper's P0)")
    start_y_m: float = Field(1.0, description="where the mission starts (the paper's P0)")
    origin_north_m: float = Field(0.0, description="NED north of the arena's (0, 0)")
    origin_east_m: float = Field(0.0, description="NED east of the arena's (0, 0)")
    x_axis_yaw_deg: float = Field(
        0.0, ge=-360.0, le=360.0, description="heading of the arena's x axis, clockwise from north"
    )
    geofence_margin_m: float = Field(
        0.0, ge=0.0, description="waypoints are kept this far inside the arena edge"
    )
    origin: Literal["config", "vehicle"] = Field(
        "config",
        description='"config": the arena sits at origin_north_m / origin_east_m; "vehicle": '
        "placed at preflight so that its start is where the vehicle stands",
    )
    start_tolerance_m: float = Field(
        0.3, gt=0.0, description="refuse to take off farther than this from the arena's start"
    )

    @model_validator(mode="after")
    def _check_extent(self) -> ArenaConfig:
        if not self.x_max_m > self.x_min_m:
            raise ValueError("x_max_m must be greater than x_min_m")
        if not self.y_max_m > self.y_min_m:
            raise ValueError("y_max_m must be greater than y_min_m")
        if not (self.x_min_m <= self.start_x_m <= self.x_max_m) or not (
            self.y_min_m <= self.start_y_m <= self.y_max_m
        ):
            raise ValueError("the start (start_x_m, start_y_m) must lie inside the arena")
        return self

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) in metres."""
        return (self.x_min_m, self.x_max_m, self.y_min_m, self.y_max_m)


class VehicleConfig(_Model):
    """How to reach the autopilot and what the airframe can do."""

    connection_url: str = Field(
        "udpin://0.0.0.0:14540", description="MAVSDK URL: udpin://, udpout://, serial://dev:baud"
    )
    connect_timeout_s: float = Field(30.0, gt=0.0, description="wait this long for a heartbeat")
    health_timeout_s: float = Field(
        60.0, gt=0.0, description="wait this long for health (ArduCopter cold start: ~42 s)"
    )
    max_speed_mps: float = Field(
        0.15, gt=0.0, le=20.0, description="horizontal speed along the leg (the carrot's pace)"
    )
    max_yaw_rate_degps: float = Field(15.0, gt=0.0, le=360.0, description="heading rate limit")
    takeoff: Literal["action", "offboard"] = Field(
        "action",
        description="the autopilot's takeoff (NAV_TAKEOFF), then offboard; or an offboard"
        " climb (PX4 only: ArduCopter never lifts off on one)",
    )
    height_source: Literal["relative_altitude", "distance_sensor"] = Field(
        "relative_altitude",
        description="height above take-off: the autopilot's relative altitude, or a downward"
        " distance sensor where in range (relative altitude elsewhere)",
    )
    autopilot_speed_limit: bool = Field(
        True,
        description="set the autopilot's own horizontal speed limit (PX4 MPC_XY_VEL_MAX,"
        " ArduCopter WPNAV_SPEED) to max_speed_mps for the mission, restored after",
    )
    velocity_feed_forward: bool = Field(
        False,
        description="send the carrot's velocity with each position setpoint, so the autopilot"
        " follows the carrot instead of trailing it (real SITL, exp1, true speed p95: PX4 SIH"
        " 0.197 -> 0.190 m/s, ArduCopter 0.165 -> 0.227 m/s: off unless measured better)",
    )
    acceptance_radius_m: float = Field(0.05, gt=0.0, description="a waypoint is reached within")
    waypoint_timeout_s: float = Field(60.0, gt=0.0, description="give up on a waypoint after")
    setpoint_rate_hz: float = Field(10.0, gt=0.0, le=50.0, description="carrot updates per second")
    command_retries: int = Field(3, ge=0, le=20, description="retries of a refused command")
    command_retry_interval_s: float = Field(
        1.0, ge=0.0, description="wall time between retries of a refused command"
    )
    altitude_tolerance_m: float = Field(0.08, gt=0.0, description="takeoff done within this")
    takeoff_handover_lead_s: float = Field(
        0.3, ge=0.0, le=5.0,
        description="PX4: offboard takes the climb over this long (at the climb rate) early",
    )  # fmt: skip
    land_timeout_s: float = Field(60.0, gt=0.0, description="give up waiting for the ground")


class BatteryConfig(_Model):
    """Eqs. 13–15: b(t) = b(t-1) - (E_m + E_p), state of charge as a fraction of 1."""

    e_motor_per_s: float = Field(
        0.004, ge=0.0, description="e_m: charge used by the motors per second of flight"
    )
    e_platform_per_s: float = Field(
        0.0004, ge=0.0, description="e_p: charge used by computer and sensors per second"
    )
    wind_scaled: bool = Field(
        True, description="eq. 16: scale the headwind share eta_w by wind speed / UAV speed"
    )
    reserve: float = Field(0.15, ge=0.0, lt=1.0, description="finish and land below this charge")


class MavlinkSensorConfig(_Model):
    """``"mavlink"`` sensors: gas from NAMED_VALUE_FLOAT or DEBUG_VECT, wind from WIND_COV."""

    gas_message: Literal["NAMED_VALUE_FLOAT", "DEBUG_VECT"] = "NAMED_VALUE_FLOAT"
    gas_name: str = Field("GAS", min_length=1, max_length=10)
    gas_field: Literal["value", "x", "y", "z"] = "value"
    time_source: Literal["message", "receipt"] = Field(
        "message",
        description='"message": the sender\'s time_boot_ms/time_usec, aligned to the mission '
        'clock (a delayed message keeps its age); "receipt": the mission clock at arrival',
    )


class SerialPortConfig(_Model):
    """One line-oriented ASCII instrument on a serial port (a ``"serial"`` sensor)."""

    port: str = "/dev/ttyUSB0"
    baud: int = Field(9600, gt=0)
    separator: str = Field(",", description="field separator; empty string = whitespace")
    fields: tuple[int, ...] = Field((0,), description="0-based field indices: gas, or u and v")
    scale: float = Field(1.0, description="value = raw * scale + offset")
    offset: float = 0.0
    frame: Literal["arena", "ned"] = Field(
        "arena", description="wind only: u, v given in the arena frame or as north, east"
    )
    reopen_interval_s: float = Field(1.0, gt=0.0, description="retry a vanished port every")


class SensorsConfig(_Model):
    """Which gas and wind sensors fly (companion/sensors) and when a reading is too old."""

    gas: Literal["virtual", "mavlink", "serial"] = Field("virtual", description="gas sensor")
    wind: Literal["virtual", "mavlink", "serial", "constant"] = Field(
        "virtual", description="wind sensor"
    )
    sample_rate_hz: float = Field(2.0, gt=0.0, le=50.0)
    stale_after_s: float = Field(2.0, gt=0.0, description="older readings never reach the map")
    constant_wind_u_mps: float = Field(0.0, description="wind = constant: along arena x")
    constant_wind_v_mps: float = Field(0.0, description="wind = constant: along arena y")
    wind_frame: Literal["body-relative", "earth"] | None = Field(
        None,
        description="body-relative: rides the vehicle, measures wind minus its velocity (added"
        " back at the reading's time); earth: true wind. None: body-relative for serial,"
        " earth for virtual, mavlink (WIND_COV, the autopilot's estimate) and constant",
    )
    mavlink: MavlinkSensorConfig = MavlinkSensorConfig()
    serial_gas: SerialPortConfig = SerialPortConfig()
    serial_wind: SerialPortConfig = SerialPortConfig(port="/dev/ttyUSB1", fields=(0, 1))

    @property
    def wind_body_relative(self) -> bool:
        """True when the wind sensor measures the apparent wind (``wind_frame``, resolved)."""
        frame = self.wind_frame
        if frame is None:
            frame = "body-relative" if self.wind == "serial" else "earth"
        return frame == "body-relative"


class EstimatorConfig(_Model):
    """LMLS, eqs. 21–26 (paper section 5.1, Pang & Farrell 2006)."""

    cell_m: float = Field(0.10, gt=0.0, description="L_x = L_y")
    sigma2_m2ps: float = Field(1e-3, gt=0.0, description="sigma_x^2 = sigma_y^2")
    mu: float = Field(0.95, gt=0.0, le=1.0, description="P(detect | detectable pollutant)")
    threshold: float = Field(0.5, description="reading above which a sample is a detection")
    history_window_s: float = Field(300.0, gt=0.0, description="release times older than this drop")
    history_max_entries: int = Field(
        512, ge=1, le=100_000, description="at most this many release times kept (newest win)"
    )
    puff_cutoff: float = Field(
        1e-14, gt=0.0, lt=1e-3, description="mu*S below this counts as 0 (puff bounding boxes)"
    )
    thin_after_s: float = Field(
        20.0, gt=0.0, description="releases older than this are thinned (merged in buckets)"
    )
    thin_factor: int = Field(
        4, ge=1, le=64, description="at most this many old releases per bucket; 1: no thinning"
    )
    false_alarm: float = Field(
        0.0, ge=0.0, lt=1.0, description="P(detection | no puff): p_fa in eqs. 23-24; 0 = paper"
    )
    detection_model: Literal["beta", "complement"] = Field(
        "beta", description="P(D|i): p_fa + (1-p_fa) beta (eq. 23), or 1 - (1-p_fa) gamma"
    )
    prehistory_s: float = Field(
        0.0, ge=0.0, le=3600.0, description="releases before the first sample, its wind; 0 = paper"
    )
    prehistory_step_s: float = Field(0.5, gt=0.0, description="spacing of those releases")
    map_log_interval_s: float = Field(2.0, gt=0.0, description="map snapshot in the log every")
    credible_false_alarm: float = Field(
        0.0, ge=0.0, lt=1.0,
        description="credible regions: from a map with this p_fa (the planner's map keeps its own)",
    )  # fmt: skip
    credible_kappa: float = Field(
        1.0, gt=0.0, le=1.0, description="... tempered: each update counts as kappa of a sample"
    )


class PlannerConfig(_Model):
    """ISA and the integrated method (eqs. 6–12, 27–28)."""

    name: Literal[
        "gs", "sa", "ts", "isa", "isa-lmls", "surge-lmls", "infotaxis", "sai", "surge-cast"
    ] = "isa-lmls"
    waypoint_budget: int = Field(30, ge=1, le=10_000)
    gamma_m: float = Field(0.30, gt=0.0, description="waypoint resolution (minimum spacing)")
    step_cap: float = Field(2.0, ge=1.0, le=5.0, description="longest step, in units of gamma")
    zeta: float = Field(0.8, gt=0.0, le=1.0, description="shorter random moves (eq. 9)")
    beta_m: float = Field(0.03, ge=0.0, description="std of the random deviation vector beta")
    epsilon: float = Field(0.05, ge=0.0, description="gradient threshold of eq. 6")
    t0: float = Field(1.0, gt=0.0, description="initial temperature T0")
    delta_t: float = Field(0.03, ge=0.0, description="cooling step per waypoint (eq. 8)")
    t_min: float = Field(1e-3, gt=0.0, description="T never drops below this")
    isa_pull: float = Field(0.5, ge=0.0, le=5.0, description="ISA's weight towards best reading")
    upwind_pull: float = Field(
        0.0, ge=0.0, le=5.0, description="isa-lmls: weight upwind after a leg with detections"
    )
    heuristic_upwind_pull: float = Field(
        0.0, ge=0.0, le=5.0, description="isa-lmls: the heuristic move's lean upwind, likewise"
    )
    tabu_length: int = Field(4, ge=1)
    tabu_cone_deg: float = Field(
        30.0, gt=0.0, lt=180.0, description="TS: a heading this close to a tabu one is tabu"
    )
    map_update_interval_s: float = Field(
        0.0, ge=0.0, description="feed the LMLS at most this often (the highest reading of the gap)"
    )
    stop_reading: float = Field(math.inf, gt=0.0, description="stop on a reading this high")
    refine_reading: float = Field(
        math.inf, gt=0.0, description="isa-lmls: a reading this high starts the crossing passes"
    )
    refine_half_m: float = Field(0.22, gt=0.0, description="half length of a crossing pass")
    refine_max_passes: int = Field(6, ge=1, le=100, description="at most this many passes")
    refine_settle_m: float = Field(
        0.02, ge=0.0, description="stop once a pair of passes moved the estimate less than this"
    )
    refine_collapse: float = Field(
        0.25, gt=0.0, le=1.0, description="upwind pass ends in clean air: readings below this x max"
    )
    refine_settled_pairs: int = Field(1, ge=1, le=20, description="settled pairs in a row to stop")
    refine_end_fraction: float = Field(
        0.0, ge=0.0, le=1.0,
        description="passes centre on the upwind end of readings >= this x max (0: on b)",
    )  # fmt: skip
    refine_end_across_m: float = Field(
        0.10, gt=0.0, description="... counting only readings this close to the axis through b"
    )
    approach_reading: float = Field(
        math.inf, gt=0.0, description="isa-lmls: a reading this high starts the upwind zigzag"
    )
    swing_steadiness: float = Field(
        1.0, gt=0.0, le=1.0,
        description="a wind at most this steady (|mean wind| / mean speed) swings: zigzag, h",
    )  # fmt: skip
    swing_heuristic_upwind_pull: float = Field(
        0.0,
        ge=0.0,
        le=5.0,
        description="in a swinging wind h comes from the credible-region map, with this lean",
    )
    approach_half_m: float = Field(0.18, gt=0.0, description="zigzag half width across the wind")
    approach_pitch_m: float = Field(0.04, gt=0.0, description="zigzag: each leg this much upwind")
    approach_max_legs: int = Field(16, ge=1, le=1000, description="zigzag: at most this many legs")
    approach_clean_legs: int = Field(
        2, ge=1, le=100, description="zigzag ends after this many legs in a row without detection"
    )
    wind_tau_s: float = Field(10.0, gt=0.0, description="time constant of the mean wind")
    tail_s: float = Field(0.5, gt=0.0, description="a leg's end: its readings of this last time")
    scale_k: float = Field(
        12.0, gt=0.0, le=100.0,
        description="surge-lmls: detection above floor + k median |reading change| (noise)",
    )  # fmt: skip
    scale_floor_quantile: float = Field(
        0.05, ge=0.0, le=0.5, description="surge-lmls: the readings' quantile taken as clean air"
    )
    scale_min_samples: int = Field(
        20, ge=2, le=1000, description="surge-lmls: no detection before this many readings"
    )
    start_recall_s: float = Field(
        0.0, ge=0.0, le=60.0,
        description="surge-lmls: readings taken before the level was known, for this long after, "
        "count as a crossing once above it (a start in the plume; 0: off)",
    )  # fmt: skip
    surge_m: float = Field(0.4, gt=0.0, description="surge-lmls: surge this far upwind of a hit")
    end_surge_m: float | None = Field(
        None, gt=0.0,
        description="surge-lmls: a surge from within end_agree_m of a plume end found already: "
        "this long (unset: surge_m)",
    )  # fmt: skip
    surge_aim_rad: float = Field(
        0.0, ge=0.0, le=math.pi / 2.0,
        description="surge-lmls: patchy plume: surge towards the estimate within this of upwind",
    )  # fmt: skip
    surge_aim_min_m: float = Field(
        0.1, ge=0.0, description="surge-lmls: ... when the estimate is farther from the start",
    )  # fmt: skip
    cast_half_m: float = Field(0.25, gt=0.0, description="surge-lmls: first cast's half width")
    cast_growth: float = Field(0.5, ge=0.0, description="surge-lmls: each cast wider by this")
    cast_drift_m: float = Field(0.1, ge=0.0, description="surge-lmls: each cast this downwind")
    exit_samples: int = Field(
        8, ge=1, le=1000, description="surge-lmls: a crossing ends after this many clean samples"
    )
    cast_max: int = Field(4, ge=1, le=50, description="surge-lmls: casts before the plume is lost")
    reacquire_back_m: float = Field(
        0.3, ge=0.0, description="surge-lmls: lost: climb again from this far downwind"
    )
    surge_estimate: Literal["readings", "plume-end", "wind-lines"] = Field(
        "plume-end",
        description="surge-lmls: the best readings' centroid, or moved to the plume's end, or"
        " that pulled onto the strong readings' recent-wind lines in a patchy plume",
    )
    lines_window_s: float = Field(
        3.0, gt=0.0, le=60.0,
        description="wind-lines: a strong reading's line runs along the wind's mean over this",
    )  # fmt: skip
    lines_fraction: float = Field(
        0.7, gt=0.0, le=1.0,
        description="wind-lines: readings >= this x the highest so far draw a line",
    )  # fmt: skip
    lines_prior: float = Field(
        0.1, gt=0.0,
        description="wind-lines: the plume-end estimate's weight against the lines (1 each)",
    )  # fmt: skip
    reacquire_max: int = Field(
        1, ge=0, le=20, description="surge-lmls: after this many losses the plume was a ghost"
    )
    inflow_edge_m: float = Field(
        0.1, ge=0.0, description="surge-lmls: gas this close to the upwind fence came from outside"
    )
    swing_inflow_edge_m: float | None = Field(
        None, ge=0.0,
        description="surge-lmls: inflow_edge_m in a swinging wind (unset: the same)",
    )  # fmt: skip
    end_count: int = Field(
        2, ge=2, le=10, description="surge-lmls: this many plume ends in a row must agree"
    )
    swing_end_count: int = Field(
        3, ge=2, le=10, description="surge-lmls: ... in a swinging wind (swing_steadiness)"
    )
    end_agree_m: float = Field(
        0.25, gt=0.0, description="surge-lmls: two plume ends this close: refine there"
    )
    swing_pair_agree_m: float | None = Field(
        None, gt=0.0,
        description="surge-lmls: in a swinging wind two plume ends this close agree too "
        "(unset: only swing_end_count within end_agree_m)",
    )  # fmt: skip
    end_agreement: Literal["last", "mission", "unsteady"] = Field(
        "last",
        description="surge-lmls: 'last': the last end_count ends agree (a return to the search"
        " forgets them); 'mission': the newest and end_count - 1 others of the whole mission;"
        " 'unsteady': 'mission' in a swinging wind (swing_steadiness) or a patchy plume"
        " (end_probe_jump), 'last' otherwise",
    )
    sweep_min_cos: float = Field(
        0.2, ge=0.0, lt=1.0, description="surge-lmls: sweep the edges facing the wind this much"
    )
    sweep_rounds: int = Field(1, ge=0, le=10, description="surge-lmls: downwind-edge sweeps")
    sweep_spacing_m: float = Field(
        0.35, gt=0.0, description="surge-lmls: then crosswind lines this far apart, upwind"
    )
    end_probe_legs: int = Field(
        0, ge=0, le=100,
        description="surge-lmls: ends agreed: zigzag up the axis (approach_*), legs at most",
    )  # fmt: skip
    end_probe_jump: float = Field(
        0.0, ge=0.0, le=1.0,
        description="surge-lmls: ... only if the median jump between plume samples is above",
    )  # fmt: skip
    refine_confirm_hits: int = Field(
        0, ge=0, le=1000,
        description="surge-lmls: passes with fewer detections found a ghost: search on (0: off)",
    )  # fmt: skip
    refine_confirm_legs: float = Field(
        0.0, ge=0.0, le=1.0,
        description="surge-lmls: a smooth plume met on fewer legs of the passes: a ghost (0: off)",
    )  # fmt: skip
    end_probe_back_m: float = Field(
        0.1, ge=0.0, description="surge-lmls: ... starting this far downwind of the agreed end"
    )
    surge_waypoint_budget: int = Field(
        60, ge=1, le=10_000, description="surge-lmls: its waypoint budget (legs are abandoned)"
    )
    info_directions: int = Field(
        8, ge=3, le=64, description="infotaxis, sai: candidate waypoints gamma away, this many"
    )
    info_stop_bits: float = Field(
        2.0, ge=0.0, description="infotaxis, sai: belief entropy (bits) that starts the passes"
    )
    survey: tuple[tuple[float, float], ...] = Field(
        ((1.0, 0.3), (1.7, 0.3), (1.7, 1.7), (0.3, 1.7), (0.3, 0.3)),
        description="deterministic survey waypoints P0 -> P1, arena frame (m)",
    )

    @model_validator(mode="after")
    def _check(self) -> PlannerConfig:
        if self.t_min > self.t0:
            raise ValueError("t_min must not exceed t0")
        zigzag = math.isfinite(self.approach_reading) or self.end_probe_legs > 0
        if zigzag and 2.0 * self.approach_half_m < self.gamma_m:
            raise ValueError("approach_half_m must be at least gamma_m / 2 (each leg >= gamma)")
        return self


_RENAMED_FAILSAFE_KEYS = {  # old key -> new key (they time the position telemetry)
    "heartbeat_loss_s": "telemetry_loss_s",
    "heartbeat_action": "telemetry_loss_action",
    "heartbeat_resume_timeout_s": "telemetry_resume_timeout_s",
}


class FailsafeConfig(_Model):
    @model_validator(mode="before")
    @classmethod
    def _refuse_renamed_keys(cls, data: Any) -> Any:
        if isinstance(data, dict):
            for old, new in _RENAMED_FAILSAFE_KEYS.items():
                if old in data:
                    raise ValueError(
                        f"{old} is now {new} (it times the position telemetry, not the"
                        " heartbeat): rename the key"
                    )
        return data

    geofence_tolerance_m: float = Field(0.3, ge=0.0, description="vehicle this far outside: act")
    height_tolerance_m: float = Field(
        0.25, gt=0.0, description="vertical fence: this far from arena.altitude_m: act"
    )
    position_accuracy_m: float | None = Field(
        None,
        gt=0.0,
        description="refuse to fly when the autopilot's horizontal position accuracy is worse;"
        " None: half geofence_tolerance_m, at most 1/20 of the arena's shorter side",
    )
    outside_fence_hold_s: float = Field(5.0, ge=0.0, description="hold this long, then land")
    telemetry_loss_s: float = Field(
        3.0, gt=0.0, description="no position telemetry this long: link lost"
    )
    telemetry_loss_action: Literal["resume", "land"] = Field(
        "resume", description="when the link comes back"
    )
    telemetry_resume_timeout_s: float = Field(15.0, gt=0.0, description="land if not back by")
    sensor_timeout_s: float = Field(10.0, gt=0.0, description="gas stale this long: finish")
    resume_after_pilot: bool = Field(False, description="resume when a pilot hands back")
    pilot_resume_timeout_s: float = Field(
        30.0, gt=0.0, description="wall time to wait for the pilot to hand back (HOLD)"
    )
    mode_grace_s: float = Field(
        3.0, gt=0.0, description="wall time for OFFBOARD to show in the heartbeat after start"
    )
    on_signal: Literal["hold", "land"] = Field("land", description="on SIGTERM / SIGINT")
    finish_action: Literal["land", "hold"] = Field("land", description="after the mission")


class PlumeConfig(_Model):
    """The built-in simulated world: eq. 4 on a grid (see sim/plume.py and sim/world.py).

    psi is in reading units (a reading of 1.0 = the steady centre-line value 1 m downwind
    of the source in a 0.05 m/s wind with the defaults below); in 2-D it is a density per
    m^2 of the flight plane, so release_rate is in reading units * m^2 / s. In 3-D psi is
    per m^3 (release_rate in reading units * m^3 / s): the same Q then reads 2-4x higher
    in the arena (centre line falls as 1/distance, not 1/sqrt(distance)).
    """

    dimensions: Literal[2, 3] = 2
    cell_m: float = Field(0.05, gt=0.0, description="grid cell, x, y (and z in 3-D)")
    margin_m: float = Field(0.6, ge=0.0, description="grid extends this far past the arena")
    dt_s: float = Field(0.1, gt=0.0, description="plume time step; diffusion is sub-stepped")
    diffusivity_m2ps: float = Field(1e-3, gt=0.0, description="D_x = D_y")
    diffusivity_z_m2ps: float = Field(1e-3, gt=0.0, description="D_z (3-D only)")
    release_rate: float = Field(0.025, gt=0.0, description="Q of the source (units/s)")
    source_height_m: float = Field(0.7, ge=0.0, description="3-D only: release height")
    height_m: float = Field(2.0, gt=0.0, description="3-D grid top")
    settling_mps: float = Field(0.0, ge=0.0, description="u_set (eq. 5), 3-D only")
    deposition_mps: float = Field(0.0, ge=0.0, description="W_dep (eq. 5), 3-D only")
    boundary: Literal["open", "closed"] = Field(
        "open", description='"open": outflow, clean inflow; "closed": no-flux walls (tests)'
    )
    noise_std: float = Field(0.05, ge=0.0, description="Gaussian N(X, t) on readings")
    noise_relative: float = Field(0.1, ge=0.0, description="extra noise std per unit reading")
    distractors: int = Field(2, ge=0, le=20, description="puff sources near the arena")
    distractor_rate_hz: float = Field(0.05, ge=0.0, description="releases per second, each")
    distractor_mass: float = Field(0.1, ge=0.0, description="mass of one puff (units)")
    distractor_distance_m: tuple[float, float] = Field(
        (0.2, 0.5), description="distractors sit this far outside the arena edge, upwind"
    )
    spinup_s: float = Field(60.0, ge=0.0, description="plume runs this long before t = 0")

    @model_validator(mode="after")
    def _check(self) -> PlumeConfig:
        lo, hi = self.distractor_distance_m
        if not 0.0 <= lo <= hi:
            raise ValueError("distractor_distance_m must be [low, high] with 0 <= low <= high")
        return self


class FilamentConfig(_Model):
    """The built-in filament/puff world (sim/filament.py, after Farrell et al. 2002).

    Puffs released at the source ride the scenario's mean wind plus a spatially correlated
    eddy field, wander (centre-relative dispersion) and grow; a reading is the sum of
    their Gaussian kernels, so it is intermittent. Shared with the built-in world
    ([world.plume]): the sensor noise (noise_std, noise_relative), the distractor sources
    (distractors, distractor_rate_hz, distractor_mass, distractor_distance_m) and, in 3-D,
    source_height_m. Units as in [world.plume]: in 2-D a reading is mass per m^2 of the
    flight plane, so release_rate is in reading units * m^2 / s.
    """

    dimensions: Literal[2, 3] = Field(
        2, description="2: puffs in the flight plane; 3: spheres, reflecting ground (uncalibrated)"
    )
    dt_s: float = Field(0.1, gt=0.0, le=1.0, description="puff time step")
    release: Literal["poisson", "regular"] = Field(
        "poisson", description="puff release times: a Poisson process or evenly spaced"
    )
    puff_rate_hz: float = Field(10.0, gt=0.0, le=100.0, description="puffs released per second")
    release_rate: float = Field(
        0.032,
        gt=0.0,
        description="Q of the source (units/s); each puff carries release_rate / puff_rate_hz."
        " Calibrated: time-mean 1 m downwind = the built-in world's (docs/benchmarks/filament.md)",
    )
    puff_radius_m: float = Field(0.005, gt=0.0, description="R_0, a puff's radius at release")
    puff_growth_m2ps: float = Field(
        2.0e-5, ge=0.0, description="gamma: R^2 = R_0^2 + gamma * age (puff growth)"
    )
    centre_diffusivity_m2ps: float = Field(
        1.0e-4, ge=0.0, description="K_c: a puff centre's random walk (centre-relative dispersion)"
    )
    eddy_modes: int = Field(8, ge=0, le=64, description="Fourier modes of the eddy field")
    eddy_std_mps: float = Field(
        0.02, ge=0.0, description="std of each eddy velocity component (0: the mean wind only)"
    )
    eddy_wavelength_m: tuple[float, float] = Field(
        (1.0, 4.0), description="eddy wavelengths are drawn log-uniformly in [low, high]"
    )
    eddy_tau_s: float = Field(5.0, gt=0.0, description="OU correlation time of the eddies")
    distractors: bool = Field(True, description="puffs from [world.plume]'s distractor sources")
    distractor_growth_m2ps: float = Field(
        4.0e-3, ge=0.0, description="gamma of a distractor puff (4 D: grows like the built-in's)"
    )
    margin_m: float = Field(0.6, ge=0.0, description="puffs this far past the arena are dropped")
    puff_cutoff: float = Field(
        1.0e-4, ge=0.0, description="puffs whose peak falls below this are dropped (units)"
    )
    max_age_s: float = Field(300.0, gt=0.0, description="puffs older than this are dropped")
    spinup_s: float = Field(60.0, ge=0.0, description="puffs are released this long before t = 0")

    @model_validator(mode="after")
    def _check(self) -> FilamentConfig:
        lo, hi = self.eddy_wavelength_m
        if not 0.0 < lo <= hi:
            raise ValueError("eddy_wavelength_m must be [low, high] with 0 < low <= high")
        return self


class WindConfig(_Model):
    """Mean wind and its fluctuations (sim/wind.py). Unset values come from the scenario."""

    kind: Literal["constant", "gusty", "variant"] | None = Field(
        None, description="None: the scenario's own kind"
    )
    speed_mps: float | None = Field(None, ge=0.0, description="None: the scenario's speed")
    direction: Literal["towards-start", "random"] = Field(
        "towards-start",
        description="towards-start: from the source towards the arena's middle (the paper's"
        " start, so the first leg meets the plume; a start elsewhere does not move it);"
        " random: uniform in [0, 360) deg from the scenario's seed. direction_deg wins",
    )
    direction_deg: float | None = Field(
        None,
        description="direction the wind blows towards, from +x counter-clockwise; when set"
        " it wins over direction",
    )
    speed_std_mps: float = Field(0.01, ge=0.0, description="gusty: OU std of the speed")
    direction_std_deg: float = Field(10.0, ge=0.0, description="gusty: OU std of the direction")
    tau_s: float = Field(10.0, gt=0.0, description="gusty: Ornstein-Uhlenbeck correlation time")
    variant_speed_std_mps: float = Field(0.02, ge=0.0, description="variant: OU std, speed")
    variant_direction_std_deg: float = Field(
        45.0, ge=0.0, description="variant: OU std of the direction"
    )
    variant_tau_s: float = Field(3.0, gt=0.0, description="variant: OU correlation time")


class WorldConfig(_Model):
    model: str = Field("builtin", description='"builtin", "filament" or "package.module:factory"')
    params: dict[str, Any] = Field(default_factory=dict)
    plume: PlumeConfig = PlumeConfig()
    filament: FilamentConfig = FilamentConfig()
    wind: WindConfig = WindConfig()


class ScenarioConfig(_Model):
    name: Literal["exp1", "exp2", "exp3", "random"] = Field("exp1", description="the world")
    seed: int = Field(1, ge=0, description="every random draw of the mission")


class LoggingConfig(_Model):
    log_dir: str = Field("flights", description="one JSONL flight log per mission here")
    level: Literal["DEBUG", "INFO", "WARNING", "ERROR"] = Field(
        "INFO", description="companion fly's log level on stderr (-v: DEBUG)"
    )
    fsync_interval_s: float = Field(1.0, gt=0.0, description="flight log fsync'd this often")


class SitlConfig(_Model):
    """The SITL stand-in autopilot (sim/sitl, `companion sitl`): link, timing, vehicle, faults.

    Stream rates are per wall-clock second (like a link's bandwidth); the world feed, PX4's
    timers and the dynamics run on simulated time (``speed_factor`` x wall time).
    """

    host: str = Field("127.0.0.1", description="address the stand-in binds and sends to")
    port: int = Field(14580, ge=0, le=65535, description="local UDP port (serves udpout://)")
    client_port: int = Field(14540, ge=1, le=65535, description="client's udpin:// port")
    gcs_port: int = Field(14550, ge=0, le=65535, description="ground station port, 0 = off")
    speed_factor: float = Field(1.0, gt=0.0, le=20.0, description="simulated s per wall s")
    seed: int | None = Field(None, ge=0, description="None: the scenario's seed")
    faults: str = Field("", description='fault spec, e.g. "loss=10,cut=30:5" (README, SITL)')
    positioning: Literal["vision", "gps"] = Field(
        "vision", description="indoor local positioning (VISION_POSITION) or a simulated GPS"
    )
    global_origin: bool = Field(
        True, description="EKF origin set: GPS health bit, valid global position (health_all_ok)"
    )
    home_lat_deg: float = Field(47.3977427, ge=-90.0, le=90.0, description="NED origin")
    home_lon_deg: float = Field(8.5455953, ge=-180.0, le=180.0)
    home_alt_m: float = Field(488.0, description="NED origin altitude AMSL")
    vertical_speed_mps: float | None = Field(
        None, gt=0.0, le=5.0, description="climb/sink limit; None: vehicle.max_speed_mps"
    )
    response_time_s: float = Field(0.3, gt=0.0, le=5.0, description="first-order velocity lag")
    position_gain_per_s: float = Field(1.5, gt=0.0, le=20.0, description="P loop on position")
    position_noise_m: float = Field(0.003, ge=0.0, le=1.0, description="std of reported position")
    tracking_jitter_mps: float = Field(
        0.01, ge=0.0, le=1.0, description="std of an OU velocity disturbance (path variation)"
    )
    gps_error_m: float = Field(
        0.0, ge=0.0, le=10.0,
        description="GPS-grade position error: std per horizontal axis of a wandering"
        " error (0 = off; real SIH 0.3-0.8 m), reported as eph",
    )  # fmt: skip
    gps_error_tau_s: float = Field(30.0, gt=0.0, description="correlation time of that error")
    jitter_tau_s: float = Field(2.0, gt=0.0, description="correlation time of that disturbance")
    failsafe_sink_mps: float = Field(
        0.0, ge=0.0, le=2.0, description="sink rate in the POSCTL offboard-loss fallback"
    )
    offboard_loss_min_wall_s: float = Field(
        0.3, ge=0.0, description="setpoint gaps shorter than this in wall time never failsafe"
    )
    disarm_land_s: float = Field(2.0, ge=0.0, description="COM_DISARM_LAND, 0 = off")
    disarm_preflight_s: float = Field(10.0, ge=0.0, description="COM_DISARM_PRFLT, 0 = off")
    gas_rate_hz: float = Field(10.0, gt=0.0, le=50.0, description="per simulated second")
    wind_rate_hz: float = Field(2.0, gt=0.0, le=50.0, description="per simulated second")
    telemetry_rate_scale: float = Field(
        1.0, gt=0.0, le=2.0, description="multiplies every stream rate (PX4-like at 1)"
    )
    battery_cells: int = Field(3, ge=1, le=12)
    battery_capacity_mah: float = Field(2500.0, gt=0.0)
    battery_low_fraction: float = Field(0.15, ge=0.0, lt=1.0, description="BAT_LOW_THR")
    battery_critical_fraction: float = Field(0.07, ge=0.0, lt=1.0, description="BAT_CRIT_THR")


class Config(_Model):
    """The resolved mission: everything the app, the simulator and the stand-in read."""

    arena: ArenaConfig = ArenaConfig()
    vehicle: VehicleConfig = VehicleConfig()
    battery: BatteryConfig = BatteryConfig()
    sensors: SensorsConfig = SensorsConfig()
    estimator: EstimatorConfig = EstimatorConfig()
    planner: PlannerConfig = PlannerConfig()
    failsafe: FailsafeConfig = FailsafeConfig()
    world: WorldConfig = WorldConfig()
    scenario: ScenarioConfig = ScenarioConfig()
    logging: LoggingConfig = LoggingConfig()
    sitl: SitlConfig = SitlConfig()

    def with_overrides(self, **sections: dict[str, Any]) -> Config:
        """A copy with some keys of some sections replaced, validated again."""
        data = self.model_dump()
        for section, values in sections.items():
            data[section] = {**data[section], **values}
        return Config.model_validate(data)


def _key_path(loc: tuple[int | str, ...]) -> str:
    return ".".join(str(part) for part in loc) or "(top level)"


def parse_config(text: str, source: str = "<string>") -> Config:
    """Parse TOML text into a validated Config; ConfigError names source, key and problem."""
    if not text.strip():
        raise ConfigError(f"{source}: the file is empty")
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: TOML syntax error: {exc}") from exc
    try:
        return Config.model_validate(raw)
    except ValidationError as exc:
        problems = []
        for err in exc.errors():
            key = _key_path(err["loc"])
            if err["type"] == "extra_forbidden":
                problems.append(f"{key}: unknown key")
            elif err["type"] == "missing":
                problems.append(f"{key}: required key is missing")
            else:
                got = err.get("input")
                shown = "" if isinstance(got, dict) else f" (got {got!r})"
                problems.append(f"{key}: {err['msg']}{shown}")
        raise ConfigError(f"{source}: " + "; ".join(problems)) from exc


def load_config(path: str | Path) -> Config:
    """Load and validate a TOML config file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise ConfigError(f"{p}: no such file") from exc
    except IsADirectoryError as exc:
        raise ConfigError(f"{p}: is a directory, not a config file") from exc
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{p}: not UTF-8 text") from exc
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read: {exc.strerror}") from exc
    return parse_config(text, str(p))


def default_config_path() -> Path:
    """config/qball.toml beside the package (the paper's mission)."""
    return Path(__file__).resolve().parent.parent / "config" / "qball.toml"
