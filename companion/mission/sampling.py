"""Samples for the Seeker: the newest fresh gas and wind readings at the vehicle's position.

A sample is taken whenever the gas sensor holds a reading newer than the last one used,
at most ``sensors.sample_rate_hz`` (a reading is never used twice: the map would count
one observation as two). Stale and NaN readings never get here (``latest()`` refuses
them). The Seeker's update runs on the event loop; its wall cost is measured per sample
(p50/p99/max in the summary) because the flight's setpoints and failsafes share the loop.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from companion.config import Config
from companion.samples import Sample
from companion.seeker import Seeker
from companion.sensors.base import GasSensor, WindSensor
from companion.summary import MissionMetrics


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

    def maybe_sample(self, now: float, x_m: float, y_m: float) -> Sample | None:
        """Feed one sample to the Seeker if a fresh reading is due; returns it."""
        if not (math.isfinite(x_m) and math.isfinite(y_m)):
            return None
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
        sample = Sample(now, x_m, y_m, gas.value, wind.u_mps, wind.v_mps)
        started = time.perf_counter()
        detection = self.seeker.add_sample(sample)
        self._update_s.append(time.perf_counter() - started)
        self.metrics.on_sample(sample)
        est = self.seeker.estimate()
        self.metrics.on_estimate(now, est.x_m, est.y_m)
        self._write("sample", x=x_m, y=y_m, reading=gas.value, detection=bool(detection),
                    wind_u=wind.u_mps, wind_v=wind.v_mps)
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
                "received": st.received, "accepted": st.accepted, "rejected_nan": st.rejected_nan,
                "stale": st.stale, "malformed": st.malformed, "errors": st.errors,
            }
        return rec
