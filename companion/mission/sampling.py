"""Samples for the Seeker: the newest fresh gas and wind readings at the vehicle's position.

A sample is taken whenever the gas sensor holds a reading newer than the last one used,
at most ``sensors.sample_rate_hz`` (a reading is never used twice: the map would count
one observation as two). Its position is where the vehicle was when the reading was
taken (the track of recent positions, interpolated at the reading's time), not where it
is when the sample is built a tick later, and its time is the reading's (``reading_t`` in
the log), not the time it was taken from the sensor: the Seeker's release history and
the map's puffs date from when the gas was measured. Stale and NaN readings never get here
(``latest()`` refuses them).

A mast anemometer rides the vehicle: it measures the wind minus the vehicle's velocity
(``sensors.wind_frame = "body-relative"``, the default for a serial anemometer). Its
reading gets the vehicle's velocity at the reading's time added back (the track keeps
the velocities too), so the map and the planner see the wind over the ground; at the
field config's 1 m/s the apparent wind is off by the whole flight speed.

The Seeker's update runs on the event loop; its wall cost is measured per sample
(p50/p99/max in the summary) because the flight's setpoints and failsafes share the loop.
"""

from __future__ import annotations

import bisect
import math
import time
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np

from companion.config import Config
from companion.samples import Sample
from companion.seeker import Seeker
from companion.sensors.base import GasSensor, WindReading, WindSensor
from companion.summary import MissionMetrics


class Track:
    """The vehicle's recent positions and velocities on mission time, to place a reading
    where it was taken and to know how fast the vehicle moved then."""

    def __init__(self, max_points: int = 256) -> None:
        # (t, x, y, vx, vy): arena frame; the velocity NaN when unknown
        self._points: deque[tuple[float, float, float, float, float]] = deque(maxlen=max_points)

    def add(
        self, t_s: float, x_m: float, y_m: float, vx_mps: float = math.nan, vy_mps: float = math.nan
    ) -> None:
        """A position (and velocity) at t_s (ignored unless later than the last one)."""
        if not self._points or t_s > self._points[-1][0]:
            self._points.append((t_s, x_m, y_m, vx_mps, vy_mps))

    def _interpolate(self, t_s: float, a: int, b: int) -> tuple[float, float] | None:
        """Columns a, b at t_s: linear between the two tracked points around it, the end
        points outside the track, None before any point."""
        points = self._points
        if not points:
            return None
        i = bisect.bisect_left([p[0] for p in points], t_s)
        if i == 0:
            return points[0][a], points[0][b]
        if i == len(points):
            return points[-1][a], points[-1][b]
        p0, p1 = points[i - 1], points[i]
        w = (t_s - p0[0]) / (p1[0] - p0[0])
        return p0[a] + w * (p1[a] - p0[a]), p0[b] + w * (p1[b] - p0[b])

    def at(self, t_s: float) -> tuple[float, float] | None:
        """(x, y) at t_s."""
        return self._interpolate(t_s, 1, 2)

    def velocity_at(self, t_s: float) -> tuple[float, float] | None:
        """(vx, vy) at t_s, None if unknown then."""
        v = self._interpolate(t_s, 3, 4)
        if v is None or not (math.isfinite(v[0]) and math.isfinite(v[1])):
            return None
        return v


class Sampler:
    def __init__(
        self,
        cfg: Config,
        seeker: Seeker,
        metrics: MissionMetrics,
        gas: GasSensor,
        wind: WindSensor,
        write: Callable[..., None],
    ) -> None:
        self._min_period_s = 0.9 / cfg.sensors.sample_rate_hz
        self._stale_after_s = cfg.sensors.stale_after_s
        self.seeker = seeker
        self.metrics = metrics
        self.gas = gas
        self.wind = wind
        self._write = write  # write(record_type, **fields) into the flight log
        self._last_gas_t_s = -math.inf
        self._last_sample_t_s = -math.inf
        self._update_s: list[float] = []
        self._wind_body_relative = cfg.sensors.wind_body_relative
        self.no_velocity = 0  # body-relative wind readings dropped: velocity unknown
        self.track = Track()

    def maybe_sample(
        self,
        now: float,
        x_m: float,
        y_m: float,
        velocity: tuple[float, float] = (math.nan, math.nan),
    ) -> Sample | None:
        """Track the position and velocity (arena frame); feed one sample to the Seeker if
        a fresh reading is due."""
        if not (math.isfinite(x_m) and math.isfinite(y_m)):
            return None
        self.track.add(now, x_m, y_m, *velocity)
        if now - self._last_sample_t_s < self._min_period_s:
            return None
        gas = self.gas.latest(now, self._stale_after_s)
        wind = self.wind.latest(now, self._stale_after_s)
        if gas is None or wind is None or gas.t_s <= self._last_gas_t_s:
            return None
        if not all(math.isfinite(v) for v in (gas.value, wind.u_mps, wind.v_mps)):
            return None
        true_wind = self._true_wind(wind, now)
        if true_wind is None:
            return None
        self._last_gas_t_s = gas.t_s
        self._last_sample_t_s = now
        reading_t = min(gas.t_s, now)  # the sample is the reading: its time and place
        at = self.track.at(reading_t)
        if at is not None:
            x_m, y_m = at
        sample = Sample(reading_t, x_m, y_m, gas.value, *true_wind)
        started = time.perf_counter()
        detection = self.seeker.add_sample(sample)
        self._update_s.append(time.perf_counter() - started)
        self.metrics.on_sample(sample)
        est = self.seeker.estimate()
        self.metrics.on_estimate(reading_t, est.x_m, est.y_m)
        self._write(
            "sample",
            reading_t=reading_t,
            x=x_m,
            y=y_m,
            reading=gas.value,
            detection=bool(detection),
            wind_u=sample.wind_u_mps,
            wind_v=sample.wind_v_mps,
        )
        return sample

    def _true_wind(self, wind: WindReading, now: float) -> tuple[float, float] | None:
        """The wind over the ground: a body-relative (apparent) reading plus the vehicle's
        velocity at the reading's time; None while that velocity is unknown."""
        if not self._wind_body_relative:
            return wind.u_mps, wind.v_mps
        velocity = self.track.velocity_at(min(wind.t_s, now))
        if velocity is None:
            self.no_velocity += 1
            return None
        return wind.u_mps + velocity[0], wind.v_mps + velocity[1]

    def summary_fields(self) -> dict[str, Any]:
        """The Seeker's update cost on the loop, and both sensors' counters."""
        rec: dict[str, Any] = {}
        if self._update_s:
            update_ms = np.asarray(self._update_s) * 1000.0
            rec["seeker_update_p50_ms"] = float(np.percentile(update_ms, 50.0))
            rec["seeker_update_p99_ms"] = float(np.percentile(update_ms, 99.0))
            rec["seeker_update_max_ms"] = float(update_ms.max())
        for name, sensor in (("gas", self.gas), ("wind", self.wind)):
            st = sensor.stats
            rec[f"{name}_sensor"] = {
                "received": st.received,
                "accepted": st.accepted,
                "rejected_nan": st.rejected_nan,
                "stale": st.stale,
                "malformed": st.malformed,
                "errors": st.errors,
            }
        return rec
