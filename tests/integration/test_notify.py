"""systemd's notify protocol during a real flight: READY once healthy, STATUS per phase,
WATCHDOG while flying, STOPPING at the end (a real unix datagram socket as NOTIFY_SOCKET)."""

from __future__ import annotations

import os
import socket
import threading
from pathlib import Path

import pytest

from companion.config import Config
from companion.mission.phases import Phase
from companion.mission.runner import MissionRunner
from companion.systemd import Notifier
from sim.sitl import SitlThread
from tests.integration.sitl_flight import fly, wait_phase

pytestmark = pytest.mark.integration


def test_a_flight_notifies_ready_status_watchdog_and_stopping(
    qball: Config, tmp_path: Path
) -> None:
    path = tmp_path / "notify.sock"
    messages: list[str] = []
    done = threading.Event()
    with socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM) as server:
        server.bind(str(path))
        server.settimeout(0.1)

        def receive() -> None:  # the service manager's side, reading as it arrives
            while not done.is_set():
                try:
                    messages.append(server.recv(4096).decode())
                except TimeoutError:
                    continue

        reader = threading.Thread(target=receive, daemon=True)
        reader.start()
        env = {
            "NOTIFY_SOCKET": str(path),
            "WATCHDOG_USEC": "1000000",
            "WATCHDOG_PID": str(os.getpid()),
        }
        cfg = qball.with_overrides(planner={"waypoint_budget": 1})
        with Notifier(env) as notifier:
            flight = fly(cfg, tmp_path, notifier=notifier)
        done.set()
        reader.join(2.0)
    assert flight.summary["status"] == "completed"
    lines = [line for m in messages for line in m.splitlines()]
    ready = lines.index("READY=1")
    before = lines[:ready]
    assert "STATUS=phase: preflight" in before  # READY=1 only once connected and healthy
    assert all(line.startswith(("STATUS=", "WATCHDOG=")) for line in before)
    assert "STATUS=phase: survey" in lines[ready:]
    assert lines.count("WATCHDOG=1") >= 3
    assert "STOPPING=1" in lines[-3:]


def test_a_graceful_stop_asks_systemd_for_time_while_it_lands(
    qball: Config, tmp_path: Path
) -> None:
    """The unit's TimeoutStopSec=90 is shorter than the worst landing (retries, RTL): the
    app sends STOPPING=1 and EXTEND_TIMEOUT_USEC from the stop request on, as it promises."""
    path = tmp_path / "notify.sock"
    messages: list[str] = []
    done = threading.Event()

    async def stop(runner: MissionRunner, sitl: SitlThread) -> None:
        await wait_phase(runner, Phase.SURVEY)
        runner.request_stop("sigterm")  # what the SIGTERM handler calls

    with socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM) as server:
        server.bind(str(path))
        server.settimeout(0.1)

        def receive() -> None:
            while not done.is_set():
                try:
                    messages.append(server.recv(4096).decode())
                except TimeoutError:
                    continue

        reader = threading.Thread(target=receive, daemon=True)
        reader.start()
        cfg = qball.with_overrides(planner={"waypoint_budget": 8})
        with Notifier({"NOTIFY_SOCKET": str(path)}) as notifier:
            flight = fly(cfg, tmp_path, notifier=notifier, during=stop)
        done.set()
        reader.join(2.0)
    assert flight.summary["stop_reason"] == "sigterm"
    lines = [line for m in messages for line in m.splitlines()]
    land = lines.index("STATUS=phase: land")
    before_landing = lines[:land]
    assert "STOPPING=1" in before_landing
    extends = [line for line in before_landing if line.startswith("EXTEND_TIMEOUT_USEC=")]
    assert extends
    assert int(extends[0].split("=")[1]) >= 10_000_000  # at least 10 s more each time
