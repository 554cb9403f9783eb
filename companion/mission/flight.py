"""One flight, assembled: config → vehicle, clock, seeker, sensors, log → ``MissionRunner``.

``fly_mission`` is what ``companion fly``, ``companion demo`` and the integration tests
call. It owns the signal handlers while it runs (SIGUSR1 emergency stop, SIGTERM /
SIGINT graceful stop) and always leaves a flight log with a summary behind.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import signal
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from companion.config import Config
from companion.flight_log import FlightLogWriter
from companion.frames import ned_vector_to_arena
from companion.mission.clock import MissionClock
from companion.mission.loop_lag import LoopLagMonitor
from companion.mission.runner import MissionRunner, Notifier
from companion.seeker import Seeker, SeekerSettings, seeker_rng
from companion.sensors.base import GasSensor, WindSensor
from companion.sensors.factory import build_sensors
from companion.summary import MissionMetrics, success_radius_m

log = logging.getLogger(__name__)

MAVSDK_EXECUTOR_THREADS = 16  # each blocking mavsdk call holds one until it returns


@dataclass(frozen=True)
class FlightResult:
    summary: dict[str, Any]
    log_path: Path

    @property
    def exit_code(self) -> int:
        """0 when the mission completed (and found the source, if the truth is known)."""
        ok = self.summary.get("status") == "completed" and self.summary.get("success") is not False
        return 0 if ok else 1


def flight_log_path(log_dir: Path, scenario: str | None) -> Path:
    """``<log_dir>/flight-YYYYmmddTHHMMSSZ[-scenario].jsonl``, never an existing file."""
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    suffix = f"-{scenario}" if scenario else ""
    path = log_dir / f"flight-{stamp}{suffix}.jsonl"
    n = 1
    while path.exists():
        n += 1
        path = log_dir / f"flight-{stamp}{suffix}-{n}.jsonl"
    return path


def _needs_world(cfg: Config) -> bool:
    return cfg.sensors.gas == "virtual" or cfg.sensors.wind == "virtual"


@contextlib.contextmanager
def _signal_handlers(runner: MissionRunner) -> Iterator[None]:
    """SIGUSR1 → emergency stop; SIGTERM, SIGINT → graceful stop (main thread only)."""
    loop = asyncio.get_running_loop()
    installed: list[signal.Signals] = []
    handlers = {
        signal.SIGUSR1: lambda: runner.request_stop("sigusr1", emergency=True),
        signal.SIGTERM: lambda: runner.request_stop("sigterm"),
        signal.SIGINT: lambda: runner.request_stop("sigint"),
    }
    try:
        for sig, handler in handlers.items():
            try:
                loop.add_signal_handler(sig, handler)
                installed.append(sig)
            except (RuntimeError, ValueError):  # not the main thread
                log.debug("cannot handle %s here", sig.name)
        yield
    finally:
        for sig in installed:
            loop.remove_signal_handler(sig)


async def fly_mission(
    cfg: Config,
    *,
    log_dir: Path,
    scenario_name: str | None = None,
    notifier: Notifier | None = None,
    handle_signals: bool = True,
    on_runner: Callable[[MissionRunner], None] | None = None,
) -> FlightResult:
    """Fly one mission with ``cfg`` and return its summary and log path.

    A simulated world (and the truth for ``error_m``) comes from the scenario: the one
    named, or the config's when a sensor is ``virtual``. ``on_runner`` sees the runner
    before it starts (tests use it to watch the phases).
    """
    from companion.vehicle.mavsdk_vehicle import MavsdkVehicle  # loads libmavsdk

    loop = asyncio.get_running_loop()
    loop.set_default_executor(
        ThreadPoolExecutor(MAVSDK_EXECUTOR_THREADS, thread_name_prefix="mavsdk")
    )
    scenario = None
    world = None
    if scenario_name is not None or _needs_world(cfg):
        from sim.scenarios import make_scenario
        from sim.world import build_world

        scenario = make_scenario(cfg, scenario_name)
        if _needs_world(cfg):
            world = await asyncio.to_thread(build_world, cfg, scenario)
    seed = scenario.seed if scenario is not None else cfg.scenario.seed
    seeker = Seeker(SeekerSettings.from_config(cfg), seeker_rng(seed))
    metrics = MissionMetrics(
        scenario.source_xy if scenario is not None else None,
        success_radius_m(cfg.arena.bounds),
    )
    clock = MissionClock()
    path = flight_log_path(log_dir, scenario.name if scenario is not None else None)
    runner_box: list[MissionRunner] = []

    def on_text(text: str) -> None:
        if runner_box:
            runner_box[0].on_status_text(text)

    vehicle = MavsdkVehicle(
        cfg.vehicle, cfg.arena, on_boot_time=clock.observe, on_status_text=on_text
    )

    def position() -> tuple[float, float] | None:
        s = vehicle.state
        return (float(s.x_m), float(s.y_m)) if s.has_position else None

    def velocity() -> tuple[float, float]:
        s = vehicle.state
        return ned_vector_to_arena(cfg.arena, s.vn_mps, s.ve_mps)

    def sensors(system: object) -> tuple[GasSensor, WindSensor]:
        return build_sensors(
            cfg, clock=clock.now_s, position=position, world=world, system=system, velocity=velocity
        )

    with FlightLogWriter(path, cfg.logging.fsync_interval_s) as flight_log:
        runner = MissionRunner(
            cfg,
            vehicle,
            clock,
            seeker,
            metrics,
            flight_log,
            sensors,
            notifier=notifier,
            loop_lag=LoopLagMonitor(),
        )
        runner_box.append(runner)
        if scenario is not None:
            runner.scenario_record = scenario.to_record()
        if on_runner is not None:
            on_runner(runner)
        try:
            if handle_signals:
                with _signal_handlers(runner):
                    summary = await runner.run()
            else:
                summary = await runner.run()
        finally:
            await vehicle.close()
    return FlightResult(summary, path)
