"""The bench on Dask: missions per minute with 1 and 2 local workers, and what the
scheduler costs per mission.

Cases, each on the same ``--missions`` missions (``--scenario``/``--planner``, seeds 0,
1, ...), one JSON line each with ``--json``:

- ``in-process``: ``sim.bench.iter_records`` with one worker (the plain bench's loop);
- ``dask-local-N`` for each N of ``--workers``: ``companion bench --dask local:N``'s
  runner (``sim.bench_dask``) on a LocalCluster of N single-threaded processes started
  first (its start-up and the workers' imports are reported apart, ``startup_s``);
- ``dask-noop``: ``--noop`` tasks that return at once, through the same scheduler with
  one worker: the scheduler's round trip per task with no mission in it.

``overhead_ms_per_mission`` (dask-local-1 only) is the wall time per mission above the
in-process run's; ``client_cpu_ms_per_mission`` the CPU this process (client and, for a
LocalCluster, the scheduler and the nannies) spent per mission, ``worker_cpu_ms_per_mission``
the workers' (the mission itself, plus unpickling it and sending its record back): on a
shared machine CPU times are steadier than wall times. ``idle_*_cpu_ms_per_s`` is what
the cluster costs doing nothing (``--idle-s`` of it measured before the missions): that
part of the overhead goes with time, not with missions. One mission flies off the clock
first in this process and in each worker (imports and first-use caches). Every case
checks that its records equal the in-process ones (``identical``). The load average is
recorded before each case: the figures are only as quiet as the machine.

    .venv/bin/python benchmarks/bench_dask.py --json
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import json
import time
from typing import Any

from companion.config import Config, default_config_path, load_config
from companion.provenance import provenance
from sim.bench import Trial, iter_records, make_trials
from sim.bench_dask import dask_client, iter_records_dask


def _timed(run: Any, n: int) -> tuple[dict[int, dict[str, Any]], float, float]:
    """The records by index, the wall and this process's CPU seconds of one run."""
    wall0, cpu0 = time.perf_counter(), time.process_time()
    records = dict(run())
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    assert len(records) == n
    return records, wall, cpu


def _row(case: str, n: int, wall_s: float, cpu_s: float, cfg: Config, **extra: Any) -> dict:
    return {
        "case": case,
        "missions": n,
        "wall_s": wall_s,
        "missions_per_min": 60.0 * n / wall_s,
        "wall_ms_per_mission": 1000.0 * wall_s / n,
        "client_cpu_ms_per_mission": 1000.0 * cpu_s / n,
        **extra,
        **provenance(cfg),
    }


def _noop(x: int) -> int:
    return x


def _cpu_s() -> float:
    """This (worker) process's CPU seconds, all threads."""
    return time.process_time()


def _workers_cpu_s(client: Any) -> float:
    return float(sum(client.run(_cpu_s).values()))


def _warm(config: str) -> None:
    """One mission off the clock (a seed the cases do not fly): the imports and first-use
    caches of a fresh process, in this one and in each worker (part of ``startup_s``)."""
    from sim.bench import Trial, run_trial

    run_trial(load_config(config), Trial("exp1", "isa-lmls", None, seed=10**6))


def _idle(client: Any, seconds: float) -> dict[str, float]:
    """CPU per second of an idle cluster: each worker's mean and this process's
    (client, scheduler, nannies): heartbeats and monitors, spent whatever the missions."""
    workers0, here0 = client.run(_cpu_s), time.process_time()
    time.sleep(seconds)
    workers1, here1 = client.run(_cpu_s), time.process_time()
    per_worker = [workers1[a] - workers0[a] for a in workers0]
    return {
        "idle_worker_cpu_ms_per_s": 1000.0 * sum(per_worker) / len(per_worker) / seconds,
        "idle_client_cpu_ms_per_s": 1000.0 * (here1 - here0) / seconds,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=str(default_config_path()))
    parser.add_argument("--scenario", default="exp1")
    parser.add_argument("--planner", default="isa-lmls")
    parser.add_argument("--missions", type=int, default=40)
    parser.add_argument("--workers", default="1,2", help="LocalCluster sizes, e.g. 1,2")
    parser.add_argument("--noop", type=int, default=400, help="no-op tasks for the round trip")
    parser.add_argument("--idle-s", type=float, default=5.0, help="idle cluster measured this long")
    parser.add_argument("--json", action="store_true", help="one JSON line per case")
    args = parser.parse_args()
    cfg = load_config(args.config)
    trials: list[Trial] = make_trials([args.scenario], [args.planner], [None], args.missions)
    n = len(trials)
    common = {"scenario": args.scenario, "planner": args.planner}

    _warm(args.config)
    load = os.getloadavg()[0]
    serial, wall, cpu = _timed(lambda: iter_records(cfg, trials, 1), n)
    base_ms = 1000.0 * wall / n
    _print(_row("in-process", n, wall, cpu, cfg, workers=1, load_1min=load, **common), args)

    for size in (int(w) for w in args.workers.split(",")):
        t0 = time.perf_counter()
        with dask_client(f"local:{size}") as client:
            client.wait_for_workers(size)
            client.run(_warm, args.config)
            startup_s = time.perf_counter() - t0
            idle = _idle(client, args.idle_s)
            load = os.getloadavg()[0]
            workers_cpu0 = _workers_cpu_s(client)
            records, wall, cpu = _timed(lambda c=client: iter_records_dask(c, cfg, trials), n)
            workers_cpu = _workers_cpu_s(client) - workers_cpu0
            extra: dict[str, Any] = {
                "workers": size,
                "startup_s": startup_s,
                "worker_cpu_ms_per_mission": 1000.0 * workers_cpu / n,
                **idle,
                "load_1min": load,
            }
            if size == 1:
                extra["overhead_ms_per_mission"] = 1000.0 * wall / n - base_ms
            row = _row(f"dask-local-{size}", n, wall, cpu, cfg, **extra, **common)
            row["identical"] = records == serial
            _print(row, args)
            if size == 1:
                load = os.getloadavg()[0]
                t1, c1 = time.perf_counter(), time.process_time()
                futures = client.map(_noop, range(args.noop), pure=False)
                assert client.gather(futures) == list(range(args.noop))
                wall, cpu = time.perf_counter() - t1, time.process_time() - c1
                noop = _row("dask-noop", args.noop, wall, cpu, cfg, workers=1, load_1min=load)
                _print(noop, args)


def _print(row: dict[str, Any], args: argparse.Namespace) -> None:
    if args.json:
        print(json.dumps(row), flush=True)
        return
    print(
        f"{row['case']:<14} {row['missions_per_min']:8.1f} /min"
        f"  {row['wall_ms_per_mission']:7.1f} ms each"
        f"  (client cpu {row['client_cpu_ms_per_mission']:.2f} ms, load {row['load_1min']:.1f})",
        flush=True,
    )


if __name__ == "__main__":
    main()
