"""Build the configured gas and wind sensors (``[sensors]`` in the mission config).

The adapters' heavy imports (mavsdk, termios) happen only for the kinds chosen.
A kind that needs something the caller did not pass (a simulated world for
``virtual``, a connected mavsdk ``System`` for ``mavlink``) is a ``ConfigError``,
so ``companion fly`` exits 2 with a message naming the key.
"""

from __future__ import annotations

from companion.config import Config, SerialPortConfig
from companion.errors import ConfigError
from companion.sensors.base import Clock, GasSensor, Position, Velocity, WindSensor
from companion.sensors.constant import ConstantWindSensor
from companion.sensors.virtual import SimulatedWorld, VirtualGasSensor, VirtualWindSensor


def _need_world(world: SimulatedWorld | None, key: str) -> SimulatedWorld:
    if world is None:
        raise ConfigError(
            f"sensors.{key} = 'virtual' needs a simulated world (a scenario), and none was given"
        )
    return world


def _need_system(system: object | None, key: str) -> object:
    if system is None:
        raise ConfigError(
            f"sensors.{key} = 'mavlink' needs a connected MAVLink system, and none was given"
        )
    return system


def _check_fields(port: SerialPortConfig, n: int, key: str) -> None:
    if len(port.fields) != n:
        what = "one field index (the gas value)" if n == 1 else "two field indices (u, v)"
        raise ConfigError(f"sensors.{key}.fields: needs {what}, got {list(port.fields)}")


def build_gas_sensor(
    cfg: Config,
    *,
    clock: Clock,
    position: Position,
    world: SimulatedWorld | None = None,
    system: object | None = None,
) -> GasSensor:
    """The gas sensor ``cfg.sensors.gas`` names."""
    s = cfg.sensors
    if s.gas == "virtual":
        return VirtualGasSensor(_need_world(world, "gas"), clock, position, s.sample_rate_hz)
    if s.gas == "mavlink":
        gas_system = _need_system(system, "gas")
        from companion.sensors.mavlink import MavlinkGasSensor

        return MavlinkGasSensor(gas_system, s.mavlink, clock)
    _check_fields(s.serial_gas, 1, "serial_gas")
    from companion.sensors.serial import SerialGasSensor

    return SerialGasSensor(s.serial_gas, clock)


def build_wind_sensor(
    cfg: Config,
    *,
    clock: Clock,
    position: Position,
    world: SimulatedWorld | None = None,
    system: object | None = None,
    velocity: Velocity | None = None,
) -> WindSensor:
    """The wind sensor ``cfg.sensors.wind`` names (arena frame). A virtual one given the
    vehicle's ``velocity`` with ``wind_frame = "body-relative"`` reads as a mast
    anemometer would (wind minus the vehicle's velocity)."""
    s = cfg.sensors
    if s.wind == "virtual":
        apparent = velocity if s.wind_body_relative else None
        world_ = _need_world(world, "wind")
        return VirtualWindSensor(world_, clock, position, s.sample_rate_hz, apparent)
    if s.wind == "constant":
        return ConstantWindSensor(s.constant_wind_u_mps, s.constant_wind_v_mps)
    if s.wind == "mavlink":
        wind_system = _need_system(system, "wind")
        from companion.sensors.mavlink import MavlinkWindSensor

        return MavlinkWindSensor(wind_system, s.mavlink, clock, cfg.arena)
    _check_fields(s.serial_wind, 2, "serial_wind")
    from companion.sensors.serial import SerialWindSensor

    return SerialWindSensor(s.serial_wind, clock, cfg.arena)


def build_sensors(
    cfg: Config,
    *,
    clock: Clock,
    position: Position,
    world: SimulatedWorld | None = None,
    system: object | None = None,
    velocity: Velocity | None = None,
) -> tuple[GasSensor, WindSensor]:
    """The (gas, wind) pair of the config; neither is started yet.

    ``clock()`` is mission time now (s); ``position()`` the vehicle's arena-frame
    (x, y) in m, or None while unknown; ``world`` the scenario's simulated world for
    ``virtual``; ``system`` the connected ``mavsdk`` System for ``mavlink``; ``velocity()``
    the vehicle's arena-frame velocity (a virtual body-relative anemometer needs it).
    """
    gas = build_gas_sensor(cfg, clock=clock, position=position, world=world, system=system)
    wind = build_wind_sensor(
        cfg, clock=clock, position=position, world=world, system=system, velocity=velocity
    )
    return gas, wind
