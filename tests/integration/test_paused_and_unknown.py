"""Failsafes around what the app does not know, or while it waits: a battery charge the
autopilot stops reporting, a waypoint's deadline while the mission is paused (real
mavsdk, the stand-in at 5x)."""

from __future__ import annotations

from pathlib import Path

import pytest

from companion.config import Config
from companion.mission.phases import Phase
from companion.mission.runner import MissionRunner
from sim.sitl import SitlThread
from tests.integration.sitl_flight import fly, inject, wait_phase

pytestmark = pytest.mark.integration


def short(cfg: Config, waypoints: int, **sections: dict[str, object]) -> Config:
    return cfg.with_overrides(planner={"waypoint_budget": waypoints}, **sections)


def test_a_battery_charge_that_goes_unknown_holds_then_finishes_and_lands(
    qball: Config, tmp_path: Path
) -> None:
    async def unknown(runner: MissionRunner, sitl: SitlThread) -> None:
        await wait_phase(runner, Phase.SURVEY)
        await inject(sitl, "battery_unknown")  # battery_remaining -1 for good

    flight = fly(short(qball, 8), tmp_path, during=unknown)
    assert flight.actions("battery") == ["unknown_hold", "finish_and_land"]
    assert flight.summary["stop_reason"] == "battery_unknown"
    assert flight.summary["landing"] == "landed"
    assert flight.after.landed_state == "ON_GROUND"
    assert not flight.after.armed


def test_a_battery_charge_unknown_for_a_moment_pauses_and_the_mission_goes_on(
    qball: Config, tmp_path: Path
) -> None:
    async def blip(runner: MissionRunner, sitl: SitlThread) -> None:
        await wait_phase(runner, Phase.SURVEY)
        # BATTERY_STATUS comes at 0.5 Hz: 6 s is 3 of them, and well under sensor_timeout_s
        await inject(sitl, "battery_unknown", duration_s=6.0)

    flight = fly(short(qball, 2), tmp_path, during=blip)
    assert flight.actions("battery") == ["unknown_hold", "resume"]
    assert flight.summary["status"] == "completed"
