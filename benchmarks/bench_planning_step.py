"""Compute per planning step of every planner: median and p99 ms on one core (issue 13).

A planning step is one ``Seeker.next_waypoint`` call (closing the leg, the planner's
``next_point``, the stop rules) in a batch-simulated mission (``sim.batch.run_mission``),
timed in CPU time of this thread (the compute on one core: ``median_ms``, ``p99_ms``,
``max_ms``) and in wall time (``wall_*``: that plus the waits for a core on a shared
machine). The samples' map updates between the calls are not counted. Each planner flies the same
missions: ``--missions`` seeds from ``--first-seed`` of every (world, wind) pair, the
random scenario with the wind direction mode ``--direction``. The flight loop needs a
p99 of at most 50 ms here (a Raspberry Pi 4 is about 3–5× slower).

    .venv/bin/python benchmarks/bench_planning_step.py --json
"""

from __future__ import annotations

import os

# One BLAS thread (set before numpy loads): one core, as on the companion computer.
BLAS_THREADS = os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", BLAS_THREADS)

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from companion.config import default_config_path, load_config  # noqa: E402
from companion.provenance import provenance  # noqa: E402
from companion.seeker import PLANNER_NAMES, Seeker  # noqa: E402
from sim.batch import run_mission  # noqa: E402
from sim.scenarios import make_scenario  # noqa: E402

DEFAULT_PLANNERS = "surge-lmls,isa-lmls,infotaxis,sai,surge-cast"


def timed_missions(
    cfg: Any, planner: str, worlds: list[str], winds: list[str], seeds: range, direction: str
) -> tuple[list[float], list[float], int]:
    """Every planning step's CPU time and wall time (ms) over the missions, and the
    missions flown. The CPU time (``time.thread_time``: this thread on one core) is the
    compute; the wall time adds the waits for a core on a busy machine."""
    cpu_ms: list[float] = []
    steps_ms: list[float] = []
    missions = 0

    def attach(seeker: Seeker) -> None:
        inner = seeker.next_waypoint

        def next_waypoint(x_m: float, y_m: float, battery_left: float | None = None) -> Any:
            c0, t0 = time.thread_time(), time.perf_counter()
            wp = inner(x_m, y_m, battery_left)
            steps_ms.append((time.perf_counter() - t0) * 1e3)
            cpu_ms.append((time.thread_time() - c0) * 1e3)
            return wp

        seeker.next_waypoint = next_waypoint  # type: ignore[method-assign]

    for world in worlds:
        wcfg = cfg.with_overrides(world={"model": world})
        for wind in winds:
            for seed in seeds:
                scenario = make_scenario(wcfg, "random", seed, wind, direction)
                run_mission(wcfg, scenario, planner, on_seeker=attach)
                missions += 1
    return cpu_ms, steps_ms, missions


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="one JSON line per planner")
    parser.add_argument("--config", default=str(default_config_path()))
    parser.add_argument("--planners", default=DEFAULT_PLANNERS, help="comma-separated")
    parser.add_argument("--worlds", default="builtin,filament")
    parser.add_argument("--winds", default="constant,variant")
    parser.add_argument("--direction", default="random", help="towards-start or random")
    parser.add_argument("--missions", type=int, default=5, help="seeds per (world, wind)")
    parser.add_argument("--first-seed", type=int, default=5000)
    args = parser.parse_args()
    cfg = load_config(args.config)
    worlds, winds = args.worlds.split(","), args.winds.split(",")
    seeds = range(args.first_seed, args.first_seed + args.missions)
    for planner in args.planners.split(","):
        if planner not in PLANNER_NAMES:
            parser.error(f"unknown planner {planner!r}")
        steps, wall, missions = timed_missions(cfg, planner, worlds, winds, seeds, args.direction)
        row = {
            "bench": "planning_step",
            "planner": planner,
            "missions": missions,
            "steps": len(steps),
            "median_ms": round(statistics.median(steps), 3),
            "p99_ms": round(float(np.quantile(steps, 0.99)), 3),
            "max_ms": round(max(steps), 3),
            "wall_median_ms": round(statistics.median(wall), 3),
            "wall_p99_ms": round(float(np.quantile(wall, 0.99)), 3),
            "load_avg_1m": round(os.getloadavg()[0], 2),
            "worlds": worlds,
            "winds": winds,
            "direction": args.direction,
            "seeds": [seeds.start, seeds.stop - 1],
            "blas_threads": BLAS_THREADS,
            **provenance(cfg),
        }
        if args.json:
            print(json.dumps(row), flush=True)
        else:
            print(
                f"{planner:>11}: {row['steps']} steps, median {row['median_ms']} ms,"
                f" p99 {row['p99_ms']} ms, max {row['max_ms']} ms CPU;"
                f" wall p99 {row['wall_p99_ms']} ms"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
