"""Helpers for flying the real app through real mavsdk against the SITL stand-in (UDP on 127.0.0.1).

``fly(...)`` starts a ``SitlThread`` on free ports at speed factor 5, runs
``fly_mission`` on this thread's event loop and, beside it, an optional ``during``
coroutine that waits for a phase and injects faults into the stand-in live. It returns
the flight's result, its log records and the stand-in's state after the flight.
"""

from __future__ import annotations

import asyncio
import contextlib
import socket
import time
from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from companion.config import Config
from companion.flight_log import read_log
from companion.mission.flight import FlightResult, fly_mission
from companion.mission.phases import Phase
from companion.mission.runner import MissionRunner
from companion.vehicle.mavsdk_logs import route_mavsdk_logs
from sim.scenarios import make_scenario
from sim.sitl import FaultSpec, SitlOptions, SitlThread

SPEED_FACTOR = 5.0

During = Callable[[MissionRunner, SitlThread], Awaitable[None]]


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


@dataclass
class Flight:
    result: FlightResult
    records: list[dict[str, Any]]
    after: Any  # sim.sitl.VehicleState once the flight is over
    wall_s: float

    @property
    def summary(self) -> dict[str, Any]:
        return self.result.summary

    def failsafes(self, name: str | None = None) -> list[dict[str, Any]]:
        return [
            r
            for r in self.records
            if r["type"] == "failsafe" and (name is None or r["name"] == name)
        ]

    def actions(self, name: str) -> list[str]:
        return [r["action"] for r in self.failsafes(name)]

    def assert_ended_at_the_reserve(self, tolerated: tuple[str, ...] = ()) -> None:
        """The mission ran to the battery reserve, the Seeker's own stop (a patchy plume or
        a swinging wind can take that long): the runner finished and landed, the vehicle
        is down and disarmed, and no failsafe fired but the battery's (and ``tolerated``)."""
        s = self.summary
        assert s["stop_reason"] == "low_battery" and s["status"] == "aborted", s["status"]
        assert self.actions("battery") == ["finish_and_land"], self.failsafes()
        others = {r["name"] for r in self.failsafes()} - {"battery", *tolerated}
        assert not others, self.failsafes()
        assert self.after.landed_state == "ON_GROUND" and not self.after.armed

    def phases(self) -> list[str]:
        return [r["phase"] for r in self.records if r["type"] == "phase"]


async def wait_for(predicate: Callable[[], bool], timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        await asyncio.sleep(0.02)


async def wait_phase(runner: MissionRunner, phase: Phase, timeout_s: float = 30.0) -> None:
    await wait_for(lambda: runner.phase is phase, timeout_s, f"phase {phase.value}")


async def inject(sitl: SitlThread, fault: str, **kw: Any) -> None:
    await asyncio.to_thread(sitl.inject, fault, **kw)


def fly(
    cfg: Config,
    log_dir: Path,
    *,
    scenario: str = "exp1",
    faults: str = "",
    during: During | None = None,
    handle_signals: bool = False,
    notifier: Any = None,
    setup: Callable[[MissionRunner], None] | None = None,
    sitl_cfg: Config | None = None,
    **sitl_options: Any,
) -> Flight:
    """One whole flight against a fresh stand-in; see the module docstring. ``setup``
    sees the runner before it starts (e.g. to swap in a broken background task).

    ``sitl_options`` go to ``SitlOptions`` (``autopilot="ardupilot"``, ``height_bias_m``,
    ...); ``sitl_cfg`` is the stand-in's own config when it differs from the app's (e.g. an
    arena placed elsewhere in NED: the vehicle then stands elsewhere)."""
    (flight,) = fly_in_a_row(
        cfg,
        log_dir,
        1,
        scenario=scenario,
        faults=faults,
        during=during,
        handle_signals=handle_signals,
        notifier=notifier,
        setup=setup,
        sitl_cfg=sitl_cfg,
        **sitl_options,
    )
    return flight


def fly_in_a_row(
    cfg: Config,
    log_dir: Path,
    missions: int,
    *,
    scenario: str = "exp1",
    faults: str = "",
    during: During | None = None,
    handle_signals: bool = False,
    notifier: Any = None,
    setup: Callable[[MissionRunner], None] | None = None,
    sitl_cfg: Config | None = None,
    on_stand_in: Callable[[SitlThread], None] | None = None,
    **sitl_options: Any,
) -> list[Flight]:
    """``missions`` flights one after the other against one stand-in (as ``fly``);
    ``on_stand_in`` sees the stand-in after each flight, before it stops."""
    route_mavsdk_logs()  # mavsdk's C++ lines into logging, not onto stderr
    world = make_scenario(cfg, scenario)
    stand_in_cfg = cfg if sitl_cfg is None else sitl_cfg
    opts = SitlOptions.from_config(
        stand_in_cfg,
        port=free_udp_port(),
        client_port=free_udp_port(),
        gcs_port=None,
        speed_factor=SPEED_FACTOR,
        seed=world.seed,
        faults=FaultSpec.parse(faults),
        **sitl_options,
    )
    flights: list[Flight] = []
    with SitlThread(stand_in_cfg, world, opts) as sitl:
        flight_cfg = cfg.with_overrides(vehicle={"connection_url": sitl.client_url})
        for _ in range(missions):

            async def main() -> FlightResult:
                runners: list[MissionRunner] = []

                def on_runner(runner: MissionRunner) -> None:
                    if setup is not None:
                        setup(runner)
                    runners.append(runner)

                flight = asyncio.ensure_future(
                    fly_mission(
                        flight_cfg,
                        log_dir=log_dir,
                        scenario_name=scenario,
                        handle_signals=handle_signals,
                        on_runner=on_runner,
                        notifier=notifier,
                    )
                )
                helper = None
                if during is not None:
                    await wait_for(lambda: bool(runners), 10.0, "the runner")
                    helper = asyncio.ensure_future(during(runners[0], sitl))
                try:
                    return await flight
                finally:
                    if helper is not None:
                        if not helper.done():
                            helper.cancel()
                        with contextlib.suppress(asyncio.CancelledError):
                            await helper

            t0 = time.monotonic()
            result = asyncio.run(main())
            wall_s = time.monotonic() - t0
            after = sitl.vehicle_state()
            if on_stand_in is not None:
                on_stand_in(sitl)
            flights.append(Flight(result, read_log(result.log_path), after, wall_s))
    return flights


def stand_in_param(sitl: SitlThread, name: str) -> float:
    """A parameter of the stand-in, read on its own loop."""
    return float(sitl._call(lambda: sitl.autopilot.params.get(name)))
