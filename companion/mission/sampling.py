"""Samples for the Seeker: the newest fresh gas and wind readings at the vehicle's position.

A sample is taken whenever the gas sensor holds a reading newer than the last one used,
at most ``sensors.sample_rate_hz`` (a reading is never used twice: the map would count
one observation as two). Its position is where the vehicle was when the reading was
taken (the track of recent positions, interpolated at the reading's time), not where it
is when the sample is built a tick later, and its time is the reading's (``reading_t`` in
the log), not the time it was taken from the sensor: the Seeker's release history and
the map's puffs date from when the gas was measured. Stale and NaN readings never get here
(``latest()`` refuses them). The Seeker's update runs on the event loop; its wall cost
is measured per sample (p50/p99/max in the summary) because the flight's setpoints and
failsafes share the loop.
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
from companion.sensors.base import GasSensor, WindSensor
from companion.summary import MissionMetrics


class Track:
    """The vehicle's recent positions on mission time, to place a reading where it was taken."""

    def __init__(self, max_points: int = 256) -> None:
        self._points: deque[tuple[float, float, float]] = deque(maxlen=max_points)  # (t, x, y)

    def add(self, t_s: float, x_m: float, y_m: float) -> None:
        """A position at t_s (ignored unless later than the last one)."""
        if not self._points or t_s > self._points[-1][0]:
            self._points.append((t_s, x_m, y_m))

    def at(self, t_s: float) -> tuple[float, float] | None:
        """(x, y) at t_s: linear between the two tracked positions around it, the end
        positions outside the track, None before any position."""
        points = self._points
        if not points:
            return None
        i = bisect.bisect_left([p[0] for p in points], t_s)
        if i == 0:
            return points[0][1], points[0][2]
        if i == len(points):
            return points[-1][1], points[-1][2]
        (t0, x0, y0), (t1, x1, y1) = points[i - 1], points[i]
        w = (t_s - t0) / (t1 - t0)
        return x0 + w * (x1 - x0), y0 + w * (y1 - y0)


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
        self.track = Track()

    def maybe_sample(self, now: float, x_m: float, y_m: float) -> Sample | None:
        """Track the position; feed one sample to the Seeker if a fresh reading is due."""
        if not (math.isfinite(x_m) and math.isfinite(y_m)):
            return None
        self.track.add(now, x_m, y_m)
        if now - self._last_sample_t_s < self._min_period_s:
            return None
        gas = self.gas.latest(now, self._stale_after_s)
        wind = self.wind.latest(now, self._stale_after_s)
        if gas is None or wind is None or gas.t_s <= self._last_gas_t_s:
            return None
        if not all(math.isfinite(v) for v in (gas.value, wind.u_mps, wind.v_mps)):
            return None
        self._last_gas_t_s = gas.t_s
        self._last_sample_t_s = now
        reading_t = min(gas.t_s, now)  # the sample is the reading: its time and place
        at = self.track.at(reading_t)
        if at is not None:
            x_m, y_m = at
        sample = Sample(reading_t, x_m, y_m, gas.value, wind.u_mps, wind.v_mps)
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
            wind_u=wind.u_mps,
            wind_v=wind.v_mps,
        )
        return sample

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
