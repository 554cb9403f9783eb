"""Where the strong readings' puffs came from: lines up their recent wind (our addition).

A puff read at p_i was carried there by the wind of the last moments, so the source lies
on the line through p_i along the wind's mean direction ŵ_i over the ``window_s`` before
the reading (upwind of p_i, but the side is left to the prior). In a steady wind all
such lines are parallel and say only where the plume's axis is; in a swinging wind they
cross, and their crossing marks the source along the wind as well as across it, where
the best readings, taken where the swinging thread happened to cross the UAV, lie
5-25 cm downwind and to one side of it (docs/benchmarks/seeker-wild.md, step 25).

The estimate is the least-squares point nearest to every line, held to a prior x₀ (the
plume-end estimate) with weight λ:

    x = (λ I + Σ_i P_i)⁻¹ (λ x₀ + Σ_i P_i p_i),     P_i = I − ŵ_i ŵ_iᵀ

P_i projects across line i, so each line pulls x only across itself; with parallel lines
the along-wind coordinate is x₀'s. The lines are those of readings of at least
``fraction`` × the highest so far (a scale-free bar: readings a · r draw the same
lines); a new highest drops the lines below the new bar, so the sums are rebuilt then
and kept running otherwise.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from numpy.typing import NDArray

Vec = NDArray[np.float64]


class WindLines:
    """The strong readings' lines along their recent wind, and the point nearest to them."""

    def __init__(self, window_s: float, fraction: float) -> None:
        if window_s <= 0.0:
            raise ValueError(f"window_s must be > 0, got {window_s}")
        if not 0.0 < fraction <= 1.0:
            raise ValueError(f"fraction must lie in (0, 1], got {fraction}")
        self.window_s = window_s
        self.fraction = fraction
        self.highest = -math.inf
        self._wind: deque[tuple[float, float, float]] = deque()  # (t_s, u, v), last window
        self._wind_sum = [0.0, 0.0]
        self._lines: list[tuple[float, float, float, float, float]] = []  # r, x, y, ŵx, ŵy
        self._a = np.zeros((2, 2))  # Σ P_i
        self._b = np.zeros(2)  # Σ P_i p_i

    def __len__(self) -> int:
        return len(self._lines)

    def add(self, t_s: float, x_m: float, y_m: float, reading: float, u: float, v: float) -> None:
        """Take one sample: its wind into the window, and its line if the reading is strong."""
        if math.isfinite(u) and math.isfinite(v):  # a sample without wind adds none
            self._wind.append((t_s, u, v))
            self._wind_sum[0] += u
            self._wind_sum[1] += v
        while self._wind and self._wind[0][0] < t_s - self.window_s:
            _, u0, v0 = self._wind.popleft()
            self._wind_sum[0] -= u0
            self._wind_sum[1] -= v0
        if reading > self.highest:
            self.highest = reading
            bar = self.fraction * reading
            if any(line[0] < bar for line in self._lines):
                self._lines = [line for line in self._lines if line[0] >= bar]
                self._rebuild()
        if reading < self.fraction * self.highest:
            return
        wx, wy = self._wind_sum
        norm = math.hypot(wx, wy)
        if norm == 0.0:
            return  # no wind, no direction: no line
        line = (reading, x_m, y_m, wx / norm, wy / norm)
        self._lines.append(line)
        self._accumulate(line)

    def nearest_point(self, prior: Vec, prior_weight: float) -> Vec:
        """x: the point nearest to the lines, held to ``prior`` with ``prior_weight``."""
        if prior_weight <= 0.0:
            raise ValueError(f"prior_weight must be > 0, got {prior_weight}")
        a = self._a + prior_weight * np.eye(2)
        b = self._b + prior_weight * np.asarray(prior, dtype=np.float64)
        return np.asarray(np.linalg.solve(a, b), dtype=np.float64)

    def _accumulate(self, line: tuple[float, float, float, float, float]) -> None:
        _, x, y, wx, wy = line
        p = np.eye(2) - np.outer((wx, wy), (wx, wy))
        self._a += p
        self._b += p @ np.array((x, y))

    def _rebuild(self) -> None:
        self._a = np.zeros((2, 2))
        self._b = np.zeros(2)
        for line in self._lines:
            self._accumulate(line)
