"""Soak: many missions in a row in one process, and what each one left behind.

``soak_batch`` flies the batch simulator (sim/batch.py) ``n`` times; ``soak_mavsdk`` flies
the real app (``fly_mission``, real mavsdk) ``n`` times on one event loop against one
in-process stand-in. After each mission a ``Snapshot`` counts the process's resident
memory, threads, open file descriptors (sockets among them) and, on the loop, the asyncio
tasks still alive. A leak shows as a count that grows from mission to mission; the first
mission's snapshot is the baseline (libraries load, caches fill, mavsdk starts its pools).

benchmarks/soak.py prints the figures; tests/integration/test_soak.py asserts no leak over
a few missions.
"""

from __future__ import annotations

import asyncio
import gc
import os
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from companion.config import Config
from companion.mission.flight import MAVSDK_EXECUTOR_THREADS

#: fly_mission's executor for mavsdk's blocking calls (companion/mission/flight.py): up to
#: MAVSDK_EXECUTOR_THREADS workers, started on demand, idle ones kept until the next
#: flight replaces it. Counted apart: how many there are depends on timing, not on a leak.
POOL_PREFIX = "mavsdk_"
POOL_MAX = MAVSDK_EXECUTOR_THREADS


@dataclass(frozen=True)
class Snapshot:
    """What the process holds after one mission."""

    mission: int
    rss_kib: int
    threads: int  # besides the app's mavsdk pool
    pool_threads: int  # fly_mission's executor (idle workers stay until it is replaced)
    fds: int
    sockets: int
    tasks: int  # asyncio tasks alive besides the soak's own (0 for the batch path)
    status: str
    wall_s: float

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def rss_kib() -> int:
    """Resident set size of this process (VmRSS, KiB)."""
    with open("/proc/self/status", encoding="ascii") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError("no VmRSS in /proc/self/status")


def open_fds() -> tuple[int, int]:
    """(open file descriptors, of which sockets) of this process."""
    fds = sockets = 0
    for name in os.listdir("/proc/self/fd"):
        try:
            target = os.readlink(f"/proc/self/fd/{name}")
        except OSError:  # the listing's own descriptor, closed by now
            continue
        fds += 1
        sockets += target.startswith("socket:")
    return fds, sockets


def _threads() -> tuple[int, int]:
    pool = sum(t.name.startswith(POOL_PREFIX) for t in threading.enumerate())
    return threading.active_count() - pool, pool


def snapshot(mission: int, status: str, wall_s: float, tasks: int = 0) -> Snapshot:
    """The counts after a mission; threads the least of a few looks 0.1 s apart (a
    worker thread that is finishing is not a leak)."""
    gc.collect()
    threads, pool = _threads()
    for _ in range(4):
        time.sleep(0.1)
        now, now_pool = _threads()
        threads, pool = min(threads, now), min(pool, now_pool)
    fds, sockets = open_fds()
    return Snapshot(mission, rss_kib(), threads, pool, fds, sockets, tasks, status, wall_s)


def soak_batch(
    cfg: Config, n: int, on_snapshot: Callable[[Snapshot], None] | None = None
) -> list[Snapshot]:
    """``n`` batch missions (exp1, exp2, exp3 in turn, seeds 1..n) in this process."""
    from sim.batch import run_mission
    from sim.scenarios import make_scenario

    out = []
    for i in range(n):
        t0 = time.monotonic()
        scenario = make_scenario(cfg, ("exp1", "exp2", "exp3")[i % 3], i + 1)
        summary = run_mission(cfg, scenario)
        snap = snapshot(i, str(summary["status"]), time.monotonic() - t0)
        out.append(snap)
        if on_snapshot is not None:
            on_snapshot(snap)
    return out


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def soak_mavsdk(
    cfg: Config,
    n: int,
    log_dir: Path,
    *,
    speed_factor: float = 5.0,
    on_snapshot: Callable[[Snapshot], None] | None = None,
) -> list[Snapshot]:
    """``n`` flights of the real app, one event loop, one stand-in (exp1's world)."""
    from companion.mission.flight import fly_mission
    from companion.vehicle.mavsdk_logs import route_mavsdk_logs
    from sim.scenarios import make_scenario
    from sim.sitl import SitlOptions, SitlThread

    route_mavsdk_logs()
    world = make_scenario(cfg, "exp1")
    opts = SitlOptions.from_config(
        cfg,
        port=free_udp_port(),
        client_port=free_udp_port(),
        gcs_port=None,
        speed_factor=speed_factor,
        seed=world.seed,
    )
    out: list[Snapshot] = []
    with SitlThread(cfg, world, opts) as sitl:
        flight_cfg = cfg.with_overrides(vehicle={"connection_url": sitl.client_url})

        async def main() -> None:
            me = asyncio.current_task()
            for i in range(n):
                await _wait_on_ground(sitl)
                await asyncio.to_thread(sitl.inject, "battery_swap")  # a full pack each time
                t0 = time.monotonic()
                result = await fly_mission(
                    flight_cfg, log_dir=log_dir / f"m{i:03d}", handle_signals=False
                )
                await asyncio.sleep(0.5)  # cancelled callbacks run, idle threads exit
                tasks = len([t for t in asyncio.all_tasks() if t is not me])
                snap = snapshot(i, str(result.summary["status"]), time.monotonic() - t0, tasks)
                out.append(snap)
                if on_snapshot is not None:
                    on_snapshot(snap)

        asyncio.run(main())
    return out


async def _wait_on_ground(sitl: Any, timeout_s: float = 60.0) -> None:
    """The last flight's vehicle down and disarmed (PX4's auto-disarm after landing)."""
    async with asyncio.timeout(timeout_s):
        while True:
            state = await asyncio.to_thread(sitl.vehicle_state)
            if state.landed_state == "ON_GROUND" and not state.armed:
                return
            await asyncio.sleep(0.1)


def growth(snaps: list[Snapshot]) -> dict[str, Any]:
    """Memory growth after the first mission and the counts that changed since it."""
    first, last = snaps[0], snaps[-1]
    return {
        "missions": len(snaps),
        "rss_first_kib": first.rss_kib,
        "rss_last_kib": last.rss_kib,
        "rss_max_kib": max(s.rss_kib for s in snaps),
        "rss_growth_percent": round(100.0 * (last.rss_kib - first.rss_kib) / first.rss_kib, 2),
        "threads": [first.threads, max(s.threads for s in snaps)],
        "pool_threads_max": max(s.pool_threads for s in snaps),
        "fds": [first.fds, max(s.fds for s in snaps)],
        "sockets": [first.sockets, max(s.sockets for s in snaps)],
        "tasks": [first.tasks, max(s.tasks for s in snaps)],
        "leaked": leaks(snaps),
        "statuses": sorted({s.status for s in snaps}),
        "wall_s_per_mission": round(sum(s.wall_s for s in snaps) / len(snaps), 2),
    }


def leaks(snaps: list[Snapshot]) -> list[str]:
    """The resources that grew after the first mission ("threads +16 by mission 3", ...)."""
    first = snaps[0]
    out = [
        f"pool_threads {s.pool_threads} > {POOL_MAX} by mission {s.mission + 1}"
        for s in snaps
        if s.pool_threads > POOL_MAX
    ][:1]
    for name in ("threads", "fds", "sockets", "tasks"):
        for s in snaps[1:]:
            if getattr(s, name) > getattr(first, name):
                extra = getattr(s, name) - getattr(first, name)
                out.append(f"{name} +{extra} by mission {s.mission + 1}")
                break
    return out
