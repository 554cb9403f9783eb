"""``SitlOptions``: everything about one stand-in run, usually from ``cfg.sitl`` (SitlConfig)."""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from typing import Any

from companion.config import Config
from sim.sitl.faults import FaultSpec


@dataclass(frozen=True)
class SitlOptions:
    """One run's link, timing, vehicle and fault settings (units in the names).

    ``SitlOptions.from_config(cfg, port=..., ...)`` takes the ``[sitl]`` section and
    overrides; the bare constructor gives the same defaults as SitlConfig. ``params`` (not
    in the config: ``companion sitl --param NAME=VALUE``) sets PX4 parameters at start.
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
    #: PX4 parameters set at start, e.g. (("COM_OBL_RC_ACT", 4),): offboard loss lands
    params: tuple[tuple[str, float], ...] = ()

    def __post_init__(self) -> None:
        if not 0.0 < self.speed_factor <= 20.0:
            raise ValueError(f"speed_factor must be in (0, 20], got {self.speed_factor}")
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
