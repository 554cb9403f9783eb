"""Every way out of a flight in the air ends landed (or holding), commanded and confirmed:
a background task that fails, the flight task cancelled from outside, a landing the
autopilot refuses (real mavsdk, the stand-in at 5x)."""

from __future__ import annotations

import asyncio
import contextlib
from pathlib import Path

import pytest

from companion.config import Config
from companion.flight_log import read_log
from companion.mission.flight import fly_mission
from companion.mission.loop_lag import LoopLagMonitor
from companion.mission.phases import Phase
from companion.mission.runner import MissionRunner
from companion.vehicle.mavsdk_logs import route_mavsdk_logs
from sim.scenarios import make_scenario
from sim.sitl import SitlOptions, SitlThread
from tests.integration.sitl_flight import (
    SPEED_FACTOR,
    fly,
    free_udp_port,
    inject,
    wait_for,
    wait_phase,
)

pytestmark = pytest.mark.integration


def short(cfg: Config, waypoints: int = 6) -> Config:
    return cfg.with_overrides(
        planner={"waypoint_budget": waypoints}, vehicle={"command_retry_interval_s": 0.2}
    )


class LoopLagThatBreaks(LoopLagMonitor):
    """A loop-lag probe with a bug: it raises once the mission is searching."""

    def __init__(self, runner: MissionRunner) -> None:
        super().__init__()
        self.runner = runner
        self.broke = False

    async def run(self) -> None:
        if not self.broke:
            while self.runner.phase is not Phase.SURVEY:
                await asyncio.sleep(0.02)
            self.broke = True
            raise RuntimeError("a bug in a background task")
        await super().run()  # restarted: it works this time


def test_a_background_task_that_fails_ends_the_flight_landed(qball: Config, tmp_path: Path) -> None:
    probes: list[LoopLagThatBreaks] = []

    def break_the_probe(runner: MissionRunner) -> None:
        probes.append(LoopLagThatBreaks(runner))
        runner.loop_lag = probes[0]

    flight = fly(short(qball), tmp_path, setup=break_the_probe)
    assert probes[0].broke
    assert flight.summary["status"] == "aborted"
    assert flight.summary["stop_reason"] == "loop_lag_failed"
    assert flight.summary["end_action"] == "land"
    assert [r["action"] for r in flight.failsafes("background")] == ["land"]
    events = [r["name"] for r in flight.records if r["type"] == "event"]
    assert "landed" in events
    assert flight.after.landed_state == "ON_GROUND"
    assert not flight.after.armed


def test_a_flight_cancelled_from_outside_lands_before_the_cancellation_goes_on(
    qball: Config, tmp_path: Path
) -> None:
    route_mavsdk_logs()
    cfg = short(qball)
    world = make_scenario(cfg, "exp1")
    opts = SitlOptions.from_config(
        cfg,
        port=free_udp_port(),
        client_port=free_udp_port(),
        gcs_port=None,
        speed_factor=SPEED_FACTOR,
        seed=world.seed,
    )
    runners: list[MissionRunner] = []
    with SitlThread(cfg, world, opts) as sitl:
        flight_cfg = cfg.with_overrides(vehicle={"connection_url": sitl.client_url})

        async def main() -> bool:
            task = asyncio.ensure_future(
                fly_mission(
                    flight_cfg,
                    log_dir=tmp_path,
                    scenario_name="exp1",
                    handle_signals=False,
                    on_runner=runners.append,
                )
            )
            await wait_for(lambda: bool(runners), 10.0, "the runner")
            await wait_phase(runners[0], Phase.SURVEY)
            task.cancel()  # e.g. a caller's timeout around the flight
            with contextlib.suppress(asyncio.CancelledError):
                await task
            return task.cancelled()

        cancelled = asyncio.run(main())
        after = sitl.vehicle_state()
    assert cancelled  # the cancellation still reaches the caller ...
    assert after.landed_state == "ON_GROUND"  # ... once the vehicle is down
    assert not after.armed
    logs = list(tmp_path.glob("flight-*.jsonl"))
    records = read_log(logs[0])
    summary = records[-1]
    assert summary["type"] == "summary"
    assert summary["stop_reason"] == "cancelled"
    assert summary["end_action"] == "land"
    assert "landed" in [r["name"] for r in records if r["type"] == "event"]


async def refuse_at_survey(runner: MissionRunner, sitl: SitlThread, *faults: str) -> None:
    await wait_phase(runner, Phase.SURVEY)
    for fault in faults:
        await inject(sitl, fault, n=50)


def test_a_refused_landing_escalates_to_the_autopilots_return_to_launch(
    qball: Config, tmp_path: Path
) -> None:
    async def refuse_land(runner: MissionRunner, sitl: SitlThread) -> None:
        await refuse_at_survey(runner, sitl, "reject_land")

    flight = fly(short(qball, 2), tmp_path, during=refuse_land)
    assert [r["action"] for r in flight.failsafes("landing")] == ["return_to_launch"]
    assert flight.summary["landing"] == "landed_by_rtl"
    assert flight.summary["stop_reason"].endswith("landed_by_rtl")
    assert flight.summary["status"] == "aborted"  # it ended, but not the way it should
    assert flight.after.landed_state == "ON_GROUND"
    assert not flight.after.armed


def test_land_and_rtl_refused_leave_the_vehicle_to_the_autopilot_as_the_summary_says(
    qball: Config, tmp_path: Path
) -> None:
    async def refuse_both(runner: MissionRunner, sitl: SitlThread) -> None:
        await refuse_at_survey(runner, sitl, "reject_land", "reject_rtl")

    flight = fly(short(qball, 2), tmp_path, during=refuse_both)
    actions = [r["action"] for r in flight.failsafes("landing")]
    assert actions == ["return_to_launch", "left_to_autopilot"]
    assert flight.failsafes("landing")[-1]["outcome"] == "left_to_autopilot"
    assert flight.summary["landing"] == "left_to_autopilot"
    assert flight.summary["status"] == "aborted"
    assert flight.after.armed  # still flying, in the autopilot's hands


def test_a_flight_that_never_searched_reports_no_estimate_error_or_search_time(
    qball: Config, tmp_path: Path
) -> None:
    flight = fly(short(qball, 2), tmp_path, faults="reject_arm=50")
    s = flight.summary
    assert s["stop_reason"] == "arm_refused"
    assert s["survey_start_s"] is None
    for key in ("estimate", "error_m", "success", "time_s", "credible_50", "credible_90"):
        assert s[key] is None, key
    assert s["source"] is not None  # the scenario's truth is still known
    assert not [r for r in flight.records if r["type"] in ("estimate", "map")]
