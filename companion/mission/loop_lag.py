"""Event-loop lag: how late the loop runs a timer that asked to wake at a known time.

A task sleeps ``interval_s`` over and over; each wake-up's lateness
``lag = t_woken - (t_asked + interval_s)`` is one sample. p50 and p99 of the samples go
into the flight's summary (``loop_lag_p50_ms``, ``loop_lag_p99_ms``): a high p99 means
something blocked the loop (a slow map update, a blocking call) and setpoints or
failsafe checks ran late.
"""

from __future__ import annotations

import asyncio
from collections import deque

import numpy as np


class LoopLagMonitor:
    """Collects lag samples while ``run()`` runs; keeps the last ``max_samples``."""

    def __init__(self, interval_s: float = 0.02, max_samples: int = 100_000) -> None:
        if interval_s <= 0.0:
            raise ValueError("interval_s must be > 0")
        self.interval_s = interval_s
        self._lags_s: deque[float] = deque(maxlen=max_samples)

    async def run(self) -> None:
        """Sample until cancelled."""
        loop = asyncio.get_running_loop()
        while True:
            asked = loop.time()
            await asyncio.sleep(self.interval_s)
            self._lags_s.append(max(0.0, loop.time() - asked - self.interval_s))

    @property
    def count(self) -> int:
        return len(self._lags_s)

    def percentile_ms(self, q: float) -> float | None:
        """The q-th percentile (0–100) of the lag in milliseconds, None without samples."""
        if not self._lags_s:
            return None
        return float(np.percentile(np.fromiter(self._lags_s, dtype=float), q) * 1000.0)

    def summary_fields(self) -> dict[str, float | None]:
        """``loop_lag_p50_ms`` and ``loop_lag_p99_ms`` for the flight's summary."""
        return {
            "loop_lag_p50_ms": self.percentile_ms(50.0),
            "loop_lag_p99_ms": self.percentile_ms(99.0),
        }
