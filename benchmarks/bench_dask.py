"""The bench on Dask: missions per minute with 1 and 2 local workers, and what the
scheduler costs per mission.

Cases, each flying the same ``--missions`` missions (``--scenario``/``--planner``, seeds
0, 1, ...), one JSON line each with ``--json``:

- ``in-process``: ``sim.bench.iter_records`` with one worker (the plain bench's loop);
- ``dask-local-N`` for each N of ``--workers``: ``companion bench --dask local:N``'s
  runner (``sim.bench_dask``) on a LocalCluster of N single-threaded processes, started
  before any case (``startup_s``: the cluster, the workers' imports, one mission);
- ``dask-noop``: ``--noop`` tasks that return at once, through the 1-worker cluster: the
  scheduler's round trip per task with no mission in it.

The cases run in ``--rounds`` interleaved rounds (in-process, local 1, local 2, no-op,
again), so a burst of load from other jobs on a shared machine hits every case alike;
each line reports the best round (``best_*``: the least disturbed) and the median.
``client_cpu_ms_per_mission`` is the CPU this process spent per mission (client and, for
a LocalCluster, the scheduler and the nannies), ``worker_cpu_ms_per_mission`` the
workers' (the mission itself, plus receiving it and sending its record back): CPU times
are steadier than wall times on a shared machine. ``idle_*_cpu_ms_per_s`` is what a
cluster costs doing nothing (heartbeats, monitors; ``--idle-s`` measured before the
rounds): that part of the overhead goes with time, not with missions. Every case checks
that its records equal the in-process ones (``identical``); the load average before each
round is listed.

    .venv/bin/python benchmarks/bench_dask.py --json
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import contextlib
import functools
import json
import statistics
import time
from collections.abc import Callable, Iterator
from typing import Any

from companion.config import Config, default_config_path, load_config
from companion.provenance import provenance
from sim.bench import Trial, iter_records, make_trials, run_trial
from sim.bench_dask import dask_client, iter_records_dask

Records = dict[int, dict[str, Any]]


def _cpu_s() -> float:
    """This process's CPU seconds, all threads (run on a worker by client.run)."""
    return time.process_time()


def _noop(x: int) -> int:
    return x


def _warm(config: str) -> None:
    """One mission off the clock (a seed the cases do not fly): a fresh process's imports
    and first-use caches."""
    run_trial(load_config(config), Trial("exp1", "isa-lmls", None, seed=10**6))


def _idle(client: Any, seconds: float) -> dict[str, float]:
    """CPU per second of an idle cluster: a worker's (mean) and this process's."""
    workers0, here0 = client.run(_cpu_s), time.process_time()
    time.sleep(seconds)
    workers1, here1 = client.run(_cpu_s), time.process_time()
    per_worker = [workers1[a] - workers0[a] for a in workers0]
    return {
        "idle_worker_cpu_ms_per_s": 1000.0 * statistics.fmean(per_worker) / seconds,
        "idle_client_cpu_ms_per_s": 1000.0 * (here1 - here0) / seconds,
    }


class Case:
    """One case's rounds: wall, this process's CPU and the workers' CPU of each."""

    def __init__(self, name: str, n: int, client: Any = None) -> None:
        self.name, self.n, self.client = name, n, client
        self.walls: list[float] = []
        self.cpus: list[float] = []
        self.worker_cpus: list[float] = []
        self.loads: list[float] = []
        self.identical = True

    def _workers_cpu(self) -> float:
        return float(sum(self.client.run(_cpu_s).values())) if self.client else 0.0

    def measure(self, run: Callable[[], Any]) -> Any:
        self.loads.append(os.getloadavg()[0])
        w0 = self._workers_cpu()
        wall0, cpu0 = time.perf_counter(), time.process_time()
        result = run()
        self.walls.append(time.perf_counter() - wall0)
        self.cpus.append(time.process_time() - cpu0)
        self.worker_cpus.append(self._workers_cpu() - w0)
        return result

    def row(self, cfg: Config, **extra: Any) -> dict[str, Any]:
        best = min(range(len(self.walls)), key=self.walls.__getitem__)
        med_wall = statistics.median(self.walls)
        return {
            "case": self.name,
            "missions": self.n,
            "rounds": len(self.walls),
            "best_missions_per_min": 60.0 * self.n / self.walls[best],
            "median_missions_per_min": 60.0 * self.n / med_wall,
            "best_wall_ms_per_mission": 1000.0 * self.walls[best] / self.n,
            "median_wall_ms_per_mission": 1000.0 * med_wall / self.n,
            "client_cpu_ms_per_mission": 1000.0 * statistics.median(self.cpus) / self.n,
            "worker_cpu_ms_per_mission": 1000.0 * statistics.median(self.worker_cpus) / self.n,
            "load_1min": [round(x, 2) for x in self.loads],
            **extra,
            **provenance(cfg),
        }


@contextlib.contextmanager
def _clusters(sizes: list[int], config: str) -> Iterator[dict[int, tuple[Any, float]]]:
    """A warmed LocalCluster per size and its start-up time, all up for every round."""
    with contextlib.ExitStack() as stack:
        clusters = {}
        for size in sizes:
            t0 = time.perf_counter()
            client = stack.enter_context(dask_client(f"local:{size}"))
            client.wait_for_workers(size)
            client.run(_warm, config)
            clusters[size] = (client, time.perf_counter() - t0)
        yield clusters


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=str(default_config_path()))
    parser.add_argument("--scenario", default="exp1")
    parser.add_argument("--planner", default="isa-lmls")
    parser.add_argument("--missions", type=int, default=20, help="missions per case and round")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--workers", default="1,2", help="LocalCluster sizes, e.g. 1,2")
    parser.add_argument("--noop", type=int, default=400, help="no-op tasks per round")
    parser.add_argument("--idle-s", type=float, default=5.0, help="idle cluster measured this long")
    parser.add_argument("--json", action="store_true", help="one JSON line per case")
    args = parser.parse_args()
    cfg = load_config(args.config)
    trials = make_trials([args.scenario], [args.planner], [None], args.missions)
    n = len(trials)
    sizes = [int(w) for w in args.workers.split(",")]
    common = {"scenario": args.scenario, "planner": args.planner}
    _warm(args.config)
    with _clusters(sizes, args.config) as clusters:
        idle = {size: _idle(client, args.idle_s) for size, (client, _) in clusters.items()}
        serial = Case("in-process", n)
        cases = {size: Case(f"dask-local-{size}", n, c) for size, (c, _) in clusters.items()}
        noop = Case("dask-noop", args.noop, clusters[min(sizes)][0])
        tasks = list(range(args.noop))

        def in_process() -> Records:
            return dict(iter_records(cfg, trials, 1))

        def on_dask(client: Any) -> Records:
            return dict(iter_records_dask(client, cfg, trials))

        def noops() -> list[int]:
            done: list[int] = noop.client.gather(noop.client.map(_noop, tasks, pure=False))
            return done

        for _ in range(args.rounds):
            reference = serial.measure(in_process)
            for case in cases.values():
                case.identical &= case.measure(functools.partial(on_dask, case.client)) == reference
            noop.identical &= noop.measure(noops) == tasks
        base = serial.row(cfg, workers=1, **common)
        _print(base, args)
        for size, case in cases.items():
            extra: dict[str, Any] = {"workers": size, "startup_s": clusters[size][1], **idle[size]}
            row = case.row(cfg, **extra, **common, identical=case.identical)
            # what the cluster adds per mission: all CPU (here + workers) over the in-process
            # run's, and (one worker) the wall time over it
            row["cpu_overhead_ms_per_mission"] = (
                row["client_cpu_ms_per_mission"] + row["worker_cpu_ms_per_mission"]
                - base["client_cpu_ms_per_mission"]
            )  # fmt: skip
            if size == 1:
                row["wall_overhead_ms_per_mission"] = (
                    row["best_wall_ms_per_mission"] - base["best_wall_ms_per_mission"]
                )
            _print(row, args)
        _print(noop.row(cfg, workers=min(sizes), identical=noop.identical), args)


def _print(row: dict[str, Any], args: argparse.Namespace) -> None:
    if args.json:
        print(json.dumps(row), flush=True)
        return
    print(
        f"{row['case']:<14} best {row['best_missions_per_min']:8.1f} /min"
        f" median {row['median_missions_per_min']:8.1f} /min"
        f"  cpu here {row['client_cpu_ms_per_mission']:.1f} ms,"
        f" workers {row['worker_cpu_ms_per_mission']:.1f} ms per mission"
        f"  (load {row['load_1min']})",
        flush=True,
    )


if __name__ == "__main__":
    main()
