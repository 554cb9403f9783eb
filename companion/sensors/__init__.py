"""Gas and wind sensors behind two small protocols (``base.py``), chosen in config.

Adapters: ``virtual`` (a simulated plume at the real position), ``mavlink``
(NAMED_VALUE_FLOAT / DEBUG_VECT gas, WIND_COV wind), ``serial`` (line-oriented ASCII
instruments) and ``constant`` (wind from config). ``factory.build_sensors`` builds
the configured pair.
"""

from companion.sensors.base import (
    GasReading,
    GasSensor,
    SensorStats,
    WindReading,
    WindSensor,
)

__all__ = ["GasReading", "GasSensor", "SensorStats", "WindReading", "WindSensor"]
