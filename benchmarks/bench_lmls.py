"""LMLS update cost against grid size and flight length (issue 3's estimator targets).

A seeded synthetic flight: the UAV flies straight legs between random waypoints at
0.15 m/s (the Qball's speed) inside the arena, sampled at 2 Hz (config's sample rate);
the wind is 0.05 m/s towards +x with Ornstein-Uhlenbeck jitter (0.02 m/s std per axis,
10 s correlation time), a weak wind so that puffs stay in the arena and most releases
in the 60 s window count; one sample in ten is a detection. Cells are 0.10 m, so the
grids 20×20, 100×100 and 200×200 are arenas of 2, 10 and 20 m.

For each case the whole flight is fed to one ``LikelihoodMap``; the timings are the
updates of the last 500 samples (the cost at that flight length). Memory: the release
history's bytes and the tracemalloc peak of 20 more updates.

    .venv/bin/python benchmarks/bench_lmls.py --json
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
import tracemalloc

import numpy as np

from companion.config import EstimatorConfig, default_config_path, load_config
from companion.estimator import LikelihoodMap

SPEED_MPS = 0.15
RATE_HZ = 2.0
WIND_MEAN_MPS = (0.05, 0.0)
WIND_STD_MPS = 0.02
WIND_TAU_S = 10.0
DETECT_SHARE = 0.1


def synthetic_flight(
    n: int, extent_m: float, rng: np.random.Generator
) -> list[tuple[float, float, float, float, float, bool]]:
    """(t, x, y, u, v, detection) for ``n`` samples; see the module docstring."""
    dt = 1.0 / RATE_HZ
    out = []
    pos = np.array([extent_m / 2, extent_m / 2])
    goal = rng.uniform(0.1 * extent_m, 0.9 * extent_m, 2)
    wind = np.array(WIND_MEAN_MPS, dtype=float)
    a = np.exp(-dt / WIND_TAU_S)
    for k in range(n):
        step = goal - pos
        dist = float(np.hypot(*step))
        if dist < SPEED_MPS * dt:
            goal = rng.uniform(0.1 * extent_m, 0.9 * extent_m, 2)
        else:
            pos = pos + step / dist * SPEED_MPS * dt
        wind = (
            WIND_MEAN_MPS
            + a * (wind - WIND_MEAN_MPS)
            + np.sqrt(1 - a * a) * WIND_STD_MPS * rng.standard_normal(2)
        )
        out.append(
            (
                k * dt,
                float(pos[0]),
                float(pos[1]),
                float(wind[0]),
                float(wind[1]),
                bool(rng.random() < DETECT_SHARE),
            )
        )
    return out


def run_case(cfg: EstimatorConfig, cells: int, samples: int, seed: int) -> dict[str, object]:
    extent = cells * cfg.cell_m
    rng = np.random.default_rng(seed)
    flight = synthetic_flight(samples + 20, extent, rng)
    lmap = LikelihoodMap(cfg, (0.0, extent, 0.0, extent))
    timed_from = max(0, samples - 500)
    all_ms: list[float] = []
    det_ms: list[float] = []
    non_ms: list[float] = []
    for k, (t, x, y, u, v, d) in enumerate(flight[:samples]):
        t0 = time.perf_counter()
        lmap.update(t, x, y, u, v, d)
        ms = (time.perf_counter() - t0) * 1e3
        if k >= timed_from:
            all_ms.append(ms)
            (det_ms if d else non_ms).append(ms)
    tracemalloc.start()
    for t, x, y, u, v, d in flight[samples:]:
        lmap.update(t, x, y, u, v, d)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return {
        "grid": [cells, cells],
        "samples": samples,
        "median_update_ms": round(statistics.median(all_ms), 4),
        "p95_update_ms": round(float(np.percentile(all_ms, 95)), 4),
        "median_nondetection_ms": round(statistics.median(non_ms), 4),
        "median_detection_ms": round(statistics.median(det_ms), 4) if det_ms else None,
        "history_entries": lmap.history_len,
        "history_bytes": lmap.history_bytes,
        "tracemalloc_peak_bytes": peak,
        "map_sum": float(lmap.p.sum()),
        "rate_hz": RATE_HZ,
        "wind_mean_mps": list(WIND_MEAN_MPS),
        "window_s": cfg.history_window_s,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="one JSON line per case")
    parser.add_argument("--grids", default="20,100,200", help="cells per side, comma-separated")
    parser.add_argument("--samples", default="1000,3000,10000", help="flight lengths")
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args()
    cfg = load_config(default_config_path()).estimator
    for cells in (int(c) for c in args.grids.split(",")):
        for samples in (int(s) for s in args.samples.split(",")):
            row = run_case(cfg, cells, samples, args.seed)
            if args.json:
                print(json.dumps(row), flush=True)
            else:
                print(
                    f"{cells:>4}x{cells:<4} {samples:>6} samples  "
                    f"median {row['median_update_ms']:.3f} ms  p95 {row['p95_update_ms']:.3f} ms  "
                    f"non-det {row['median_nondetection_ms']:.3f} ms  "
                    f"history {row['history_bytes']} B  peak {row['tracemalloc_peak_bytes']} B",
                    flush=True,
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
