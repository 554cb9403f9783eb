"""The sensor's scale, learned in flight: its clean-air floor, its noise, a detection level.

A planner that must fly a sensor in ppm and one in volts the same way cannot use an
absolute reading level. ``ReadingScale`` keeps the last ``window`` readings and the
differences of consecutive ones, and takes

    floor  = a low quantile of the readings  (clean air: q05 by default)
    spread = median |r_t − r_{t−1}|          (the sensor's white noise: 0.97 σ for
                                              Gaussian noise, 0.40 σ clipped at 0)
    level  = floor + k · spread              (a detection)

Both are robust to readings taken in the plume: the floor while fewer than 95 % of the
samples are (q05: a start inside the plume learns clean air on its first clean leg), the
spread while fewer than half are (a plume changes slowly from one
sample to the next; noise does not). They are also equivariant: readings a · r + b
(a > 0) give a level a · level + b, so every decision made on ``level`` is the same for
any linear sensor scale (tested). A spread of 0 (a coarse sensor in clean air) falls
back to the mean difference. Before ``min_samples`` readings there is no level
(``None``): nothing is a detection yet. The statistics are recomputed every ``every``
readings (over the window), which keeps the cost per sample flat; they are numpy's
median and linear quantile, taken with one partial sort each (:func:`median`,
:func:`quantile`), which give numpy's values exactly at a third of the cost.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray


def median(values: NDArray[np.float64]) -> float:
    """``np.median(values)`` (finite values, at least one) from one partial sort."""
    n = values.shape[0]
    half = n // 2
    if n % 2:
        return float(np.partition(values, half)[half])
    part = np.partition(values, [half - 1, half])
    return float((part[half - 1] + part[half]) / 2.0)


def quantile(values: NDArray[np.float64], q: float) -> float:
    """``np.quantile(values, q)`` (its default linear method; finite values, at least one)
    from one partial sort: the order statistics around the virtual index (n − 1) q,
    interpolated as numpy's ``_lerp`` does (from the nearer end)."""
    n = values.shape[0]
    v = (n - 1) * q
    lo = math.floor(v)
    hi = min(lo + 1, n - 1)
    part = np.partition(values, [lo, hi] if hi > lo else lo)
    a, b = float(part[lo]), float(part[hi])
    t = v - lo
    diff = b - a
    return b - diff * (1.0 - t) if t >= 0.5 else a + diff * t


class ReadingScale:
    """Floor, spread and detection level of the readings seen (module docstring)."""

    def __init__(
        self, k: float, min_samples: int, floor_quantile: float = 0.05, window: int = 1200,
        every: int = 5,
    ) -> None:  # fmt: skip
        if k <= 0.0:
            raise ValueError(f"k must be > 0, got {k}")
        if min_samples < 2 or window < min_samples or every < 1:
            raise ValueError("need 2 <= min_samples <= window and every >= 1")
        if not 0.0 <= floor_quantile <= 0.5:
            raise ValueError(f"floor_quantile must be in [0, 0.5], got {floor_quantile}")
        self.k = k
        self.floor_quantile = floor_quantile
        self.min_samples = min_samples
        self._buf = np.zeros(window)
        self._diff = np.zeros(window)
        self._n = 0  # readings seen
        self._last: float | None = None
        self._every = every
        self.floor: float | None = None
        self.spread: float | None = None

    def add(self, reading: float) -> None:
        """Take one reading (finite; ValueError otherwise)."""
        if not math.isfinite(reading):
            raise ValueError(f"reading must be finite, got {reading!r}")
        size = self._buf.size
        self._buf[self._n % size] = reading
        if self._last is not None:
            self._diff[(self._n - 1) % size] = abs(reading - self._last)
        self._last = reading
        self._n += 1
        if self._n >= self.min_samples and (self._n - self.min_samples) % self._every == 0:
            seen = self._buf[: min(self._n, size)]
            diffs = self._diff[: min(self._n - 1, size)]
            spread = median(diffs)
            self.floor = quantile(seen, self.floor_quantile)
            self.spread = spread if spread > 0.0 else float(np.mean(diffs))

    @property
    def level(self) -> float | None:
        """The detection level floor + k · spread, or None before ``min_samples``."""
        if self.floor is None or self.spread is None:
            return None
        return self.floor + self.k * self.spread

    def detects(self, reading: float) -> bool:
        """Whether a reading is above the detection level (never before it is known)."""
        level = self.level
        return level is not None and reading > level
