"""The mavsdk adapter's edge: mavsdk errors become ours; no autopilot is ConnectionLost."""

from __future__ import annotations

import asyncio
import socket
from collections.abc import Coroutine
from typing import Any

import pytest
from mavsdk.asyncio.plugins.action import ActionError, ActionResult
from mavsdk.asyncio.plugins.offboard import OffboardError, OffboardResult

from companion.config import ArenaConfig, VehicleConfig
from companion.errors import CommandRejected, CommandTimeout, ConnectionLost, VehicleError
from companion.mission.commanding import with_retries
from companion.mission.phases import EndAction, Ending, Status
from companion.vehicle.mavsdk_vehicle import MavsdkVehicle, translate_error


@pytest.mark.parametrize(
    ("exc", "expected"),
    [
        (ActionError(ActionResult.COMMAND_DENIED, "arm()"), CommandRejected),
        (ActionError(ActionResult.BUSY, "arm()"), CommandRejected),
        (OffboardError(OffboardResult.BUSY, "start()"), CommandRejected),
        (ActionError(ActionResult.TIMEOUT, "takeoff()"), CommandTimeout),
        (ActionError(ActionResult.NO_SYSTEM, "land()"), ConnectionLost),
        (ActionError(ActionResult.PARAMETER_ERROR, "set_takeoff_altitude()"), VehicleError),
        (OffboardError(OffboardResult.COMMAND_DENIED, "start()"), CommandRejected),
        (OffboardError(OffboardResult.NO_SETPOINT_SET, "start()"), CommandRejected),
        (OffboardError(OffboardResult.TIMEOUT, "start()"), CommandTimeout),
    ],
)
def test_mavsdk_errors_become_the_projects_exceptions(
    exc: Exception, expected: type[VehicleError]
) -> None:
    ours = translate_error(exc, "what")  # type: ignore[arg-type]
    assert type(ours) is expected
    assert ours.args[0].startswith("what")


def test_a_busy_answer_is_retried_like_a_temporary_rejection() -> None:
    """mavsdk answers BUSY while the same command is still in flight; the next try is fine."""
    answers: list[Exception | None] = [ActionError(ActionResult.BUSY, "arm()"), None]
    reports: list[tuple[str, str]] = []

    async def arm() -> str:
        answer = answers.pop(0)
        if answer is not None:
            raise translate_error(answer, "arm")  # type: ignore[arg-type]
        return "armed"

    async def direct(aw: Coroutine[Any, Any, Any]) -> Any:
        return await aw

    async def run() -> str:
        fail = Ending(Status.ABORTED, "arm_refused", EndAction.DISARM)
        return await with_retries(
            "arm",
            arm,
            fail,
            retries=2,
            interval_s=0.0,
            run=direct,
            report=lambda name, action, **_: reports.append((name, action)),
        )

    assert asyncio.run(run()) == "armed"
    assert reports == [("command", "retry")]


def test_no_autopilot_on_the_link_is_connection_lost_after_the_timeout() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:  # a port nobody serves
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    cfg = VehicleConfig(connection_url=f"udpin://127.0.0.1:{port}", connect_timeout_s=0.5)

    async def connect() -> None:
        async with MavsdkVehicle(cfg, ArenaConfig()) as vehicle:
            await vehicle.connect()

    with pytest.raises(ConnectionLost, match="no autopilot heartbeat"):
        asyncio.run(connect())


def test_a_bad_connection_url_is_a_vehicle_error() -> None:
    cfg = VehicleConfig(connection_url="udpin://not-an-address:99999", connect_timeout_s=0.5)

    async def connect() -> None:
        async with MavsdkVehicle(cfg, ArenaConfig()) as vehicle:
            await vehicle.connect()

    with pytest.raises(VehicleError, match="cannot open"):
        asyncio.run(connect())
