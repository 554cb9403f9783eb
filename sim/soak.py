"""Soak: many missions in a row in one process, and what each one left behind.

``soak_batch`` flies the batch simulator (sim/batch.py) ``n`` times; ``soak_mavsdk`` flies
the real app (``fly_mission``, real mavsdk) ``n`` times on one event loop against one
stand-in (a ``companion sitl`` child process, so that its world's growing history and its
threads are not counted as the app's). After each mission a ``Snapshot`` counts the
process's resident memory, threads, open file descriptors (sockets among them) and, on the
loop, the asyncio tasks still alive. A leak shows as a count that grows from mission to
mission; the first mission's snapshot is the baseline (libraries load, caches fill, mavsdk
starts its pools).

benchmarks/soak.py prints the figures; tests/integration/test_soak.py asserts no leak over
a few missions.
"""

from __future__ import annotations

import asyncio
import contextlib
import gc
import json
import os
import signal
import socket
import sys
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
    """``n`` flights of the real app on one event loop against one stand-in (exp1's
    world), a ``companion sitl`` child process: this process then holds the app alone."""
    from companion.commands.check_config import config_toml
    from companion.mission.flight import fly_mission
    from companion.vehicle.mavsdk_logs import route_mavsdk_logs

    route_mavsdk_logs()
    log_dir.mkdir(parents=True, exist_ok=True)
    client_port = free_udp_port()
    config_path = log_dir / "sitl.toml"
    config_path.write_text(config_toml(cfg), encoding="utf-8")
    # Each flight starts where the last one landed, as a board that flies again without
    # being carried back would: the arena is placed on the vehicle ([arena] origin).
    flight_cfg = cfg.with_overrides(
        vehicle={"connection_url": f"udpin://127.0.0.1:{client_port}"},
        arena={"origin": "vehicle"},
    )
    out: list[Snapshot] = []

    async def main() -> None:
        async with SitlProcess(config_path, client_port, speed_factor) as sitl:
            mine = {asyncio.current_task(), sitl.reader}
            for i in range(n):
                await sitl.wait_on_ground()
                await sitl.inject("battery_swap")  # a full pack for every flight
                t0 = time.monotonic()
                result = await fly_mission(
                    flight_cfg, log_dir=log_dir / f"m{i:03d}", handle_signals=False
                )
                await asyncio.sleep(0.5)  # cancelled callbacks run, idle threads exit
                tasks = len(asyncio.all_tasks() - mine)
                snap = snapshot(i, str(result.summary["status"]), time.monotonic() - t0, tasks)
                out.append(snap)
                if on_snapshot is not None:
                    on_snapshot(snap)

    asyncio.run(main())
    return out


class SitlProcess:
    """``companion sitl`` as a child process (exp1), driven through its stdin control and
    read through its JSON status lines."""

    def __init__(self, config_path: Path, client_port: int, speed_factor: float) -> None:
        self._cmd = [
            sys.executable, "-m", "companion.cli", "sitl", "--config", str(config_path),
            "--scenario", "exp1", "--speed-factor", f"{speed_factor:g}", "--port", "0",
            "--client-port", str(client_port), "--gcs-port", "0", "--status-json",
            "--status-interval-s", "0.2", "--control-stdin",
        ]  # fmt: skip
        self._proc: asyncio.subprocess.Process | None = None
        self.reader: asyncio.Task[None] | None = None
        self.state: dict[str, Any] = {}
        self.lines: list[str] = []

    async def __aenter__(self) -> SitlProcess:
        self._proc = await asyncio.create_subprocess_exec(
            *self._cmd,
            stdin=asyncio.subprocess.PIPE,
            stdout=asyncio.subprocess.PIPE,
            stderr=asyncio.subprocess.DEVNULL,
        )
        self.reader = asyncio.create_task(self._read())
        await self._until(lambda: any(line.startswith("sitl: up") for line in self.lines), 60.0)
        return self

    async def __aexit__(self, *exc: object) -> None:
        proc = self._proc
        if proc is not None and proc.returncode is None:
            proc.send_signal(signal.SIGTERM)
            try:
                async with asyncio.timeout(15.0):
                    await proc.wait()
            except TimeoutError:
                proc.kill()
                await proc.wait()
        if self.reader is not None:
            self.reader.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self.reader

    async def _read(self) -> None:
        assert self._proc is not None and self._proc.stdout is not None
        while line := await self._proc.stdout.readline():
            text = line.decode("utf-8", "replace").strip()
            if text.startswith("{"):
                self.state = json.loads(text)
            else:
                self.lines.append(text)

    async def _until(self, condition: Callable[[], bool], timeout_s: float) -> None:
        async with asyncio.timeout(timeout_s):
            while not condition():
                if self._proc is not None and self._proc.returncode is not None:
                    raise RuntimeError(f"companion sitl exited ({self._proc.returncode})")
                await asyncio.sleep(0.05)

    async def inject(self, line: str) -> None:
        """One control line; waits for the stand-in's answer (RuntimeError if refused)."""
        assert self._proc is not None and self._proc.stdin is not None
        seen = len(self.lines)
        self._proc.stdin.write(line.encode() + b"\n")
        await self._proc.stdin.drain()
        await self._until(lambda: len(self.lines) > seen, 10.0)
        answer = self.lines[seen]
        if not answer.startswith("sitl: injected"):
            raise RuntimeError(answer)

    async def wait_on_ground(self, timeout_s: float = 60.0) -> None:
        """The last flight's vehicle down and disarmed (PX4's auto-disarm after landing)."""
        await self._until(
            lambda: self.state.get("landed_state") == "ON_GROUND" and not self.state["armed"],
            timeout_s,
        )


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
