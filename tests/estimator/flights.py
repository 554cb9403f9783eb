"""Seeded synthetic flights for the estimator tests (tests only).

``random_flight`` wanders with random detections (any data must keep the map sane);
``model_flight`` draws each detection from the LMLS model itself for a true source,
P(detect) = 1 − Π_l (1 − μ S) with S of eq. 25, so the data are what the map expects.
"""

from __future__ import annotations

import math

import numpy as np

from companion.config import EstimatorConfig

Step = tuple[float, float, float, float, float, bool]  # (t, x, y, u, v, detection)


def random_flight(
    n: int,
    bounds: tuple[float, float, float, float],
    rng: np.random.Generator,
    *,
    dt_s: tuple[float, float] = (0.1, 1.0),
    wind_mps: tuple[float, float] = (0.03, 0.0),
    wind_std_mps: float = 0.03,
    detect_share: float = 0.3,
    repeat_time_share: float = 0.05,
) -> list[Step]:
    """A random walk inside ``bounds`` with noisy wind; some samples share a time stamp."""
    x_min, x_max, y_min, y_max = bounds
    x = rng.uniform(x_min, x_max)
    y = rng.uniform(y_min, y_max)
    t = 0.0
    out: list[Step] = []
    for _ in range(n):
        if rng.random() >= repeat_time_share:
            t += rng.uniform(*dt_s)
        x = float(np.clip(x + rng.normal(0.0, 0.06), x_min, x_max))
        y = float(np.clip(y + rng.normal(0.0, 0.06), y_min, y_max))
        u = wind_mps[0] + rng.normal(0.0, wind_std_mps)
        v = wind_mps[1] + rng.normal(0.0, wind_std_mps)
        out.append((t, x, y, float(u), float(v), bool(rng.random() < detect_share)))
    return out


def model_flight(
    n: int,
    extent_m: float,
    source: tuple[float, float],
    cfg: EstimatorConfig,
    rng: np.random.Generator,
    *,
    rate_hz: float = 2.0,
    speed_mps: float = 0.15,
    wind_mps: tuple[float, float] = (0.05, 0.0),
    wind_std_mps: float = 0.02,
    wind_tau_s: float = 10.0,
) -> list[Step]:
    """Straight legs between random waypoints in a square arena, detections from the model."""
    dt = 1.0 / rate_hz
    a = math.exp(-dt / wind_tau_s)
    mean = np.array(wind_mps)
    wind = mean.copy()
    pos = np.array([extent_m / 2, extent_m / 2])
    goal = rng.uniform(0.1 * extent_m, 0.9 * extent_m, 2)
    w_now = np.zeros(2)
    rel_t = np.empty(n)  # release times and W there (eq. 26), the truth keeps them all
    rel_w = np.empty((n, 2))
    out: list[Step] = []
    last: tuple[float, np.ndarray] | None = None
    src = np.asarray(source, dtype=float)
    for k in range(n):
        t = k * dt
        step = goal - pos
        dist = float(np.hypot(*step))
        if dist < speed_mps * dt:
            goal = rng.uniform(0.1 * extent_m, 0.9 * extent_m, 2)
        else:
            pos = pos + step / dist * speed_mps * dt
        if last is not None:
            w_now = w_now + last[1] * (t - last[0])
        var = cfg.sigma2_m2ps * (t - rel_t[:k])
        d = pos - src - (w_now - rel_w[:k])
        s = np.exp(-(d * d).sum(axis=1) / (2 * var)) * cfg.cell_m**2 / (2 * math.pi * var)
        p_miss = float(np.prod(1.0 - cfg.mu * np.minimum(s, 1.0)))
        detection = bool(rng.random() < 1.0 - p_miss)
        out.append((t, float(pos[0]), float(pos[1]), float(wind[0]), float(wind[1]), detection))
        rel_t[k] = t
        rel_w[k] = w_now
        last = (t, wind.copy())
        wind = mean + a * (wind - mean) + math.sqrt(1 - a * a) * wind_std_mps * rng.normal(size=2)
    return out
