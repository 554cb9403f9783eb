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
        # BATTERY_STATUS comes at 0.5 Hz: 6 s is 3 of them
        await inject(sitl, "battery_unknown", duration_s=6.0)

    # a blip far under the hold's timeout: with the default 10 s a loaded machine (CI with
    # every core busy) delivered the next known charge 10.02 s after the hold began, and
    # the mission ended; how fast the machine is must not decide what this test sees
    cfg = short(qball, 2, failsafe={"sensor_timeout_s": 30.0})
    flight = fly(cfg, tmp_path, during=blip)
    assert flight.actions("battery") == ["unknown_hold", "resume"]
    assert flight.summary["status"] == "completed"


def test_a_waypoints_deadline_does_not_run_while_the_mission_is_paused(
    qball: Config, tmp_path: Path
) -> None:
    async def drop(runner: MissionRunner, sitl: SitlThread) -> None:
        await wait_phase(runner, Phase.SURVEY)
        await inject(sitl, "gas_dropout", duration_s=20.0)  # a hold longer than the deadline

    cfg = short(
        qball,
        2,
        sensors={"gas": "mavlink"},
        vehicle={"waypoint_timeout_s": 12.0},  # the first leg flies in about 3 s
        failsafe={"sensor_timeout_s": 40.0},
    )
    flight = fly(cfg, tmp_path, during=drop)
    holds = flight.failsafes("sensor")
    assert [r["action"] for r in holds] == ["hold", "resume"]
    assert holds[1]["t"] - holds[0]["t"] > cfg.vehicle.waypoint_timeout_s
    events = [r["name"] for r in flight.records if r["type"] == "event"]
    assert "waypoint_timeout" not in events
    assert events.count("waypoint_reached") == 2
    assert flight.summary["status"] == "completed"
