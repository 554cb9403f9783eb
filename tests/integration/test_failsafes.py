"""Each companion-side failsafe against the stand-in's fault injection (real mavsdk, 5x).

The missions are short (a few waypoints of the survey) so that the faults, injected live
once the mission reaches a phase, decide how the flight ends.
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from companion.config import Config
from companion.mission.phases import Phase
from companion.mission.runner import MissionRunner
from sim.sitl import SitlThread
from tests.integration.sitl_flight import fly, inject, wait_for, wait_phase

pytestmark = pytest.mark.integration


def short(cfg: Config, waypoints: int = 3, **sections: dict[str, object]) -> Config:
    """A mission of a few waypoints; refused commands retried 0.2 s apart (saves time)."""
    vehicle = {"command_retry_interval_s": 0.2, **sections.pop("vehicle", {})}
    return cfg.with_overrides(planner={"waypoint_budget": waypoints}, vehicle=vehicle, **sections)


def landed(flight: object) -> bool:
    after = flight.after  # type: ignore[attr-defined]
    return bool(after.landed_state == "ON_GROUND" and not after.armed)


def test_a_cut_link_pauses_the_mission_and_it_resumes_when_the_link_is_back(
    qball: Config, tmp_path: Path
) -> None:
    async def cut(runner: MissionRunner, sitl: SitlThread) -> None:
        await wait_phase(runner, Phase.SURVEY)
        await inject(sitl, "cut", duration_s=25.0)  # 5 s of wall time at 5x

    flight = fly(short(qball, 3), tmp_path, during=cut)
    assert flight.actions("link")[:2] == ["pause", "resume"]
    assert flight.summary["status"] == "completed"
    assert flight.summary["waypoints"] == 3
    assert landed(flight)


def test_the_autopilot_dropping_out_of_offboard_on_a_short_gap_is_flown_through(
    qball: Config, tmp_path: Path
) -> None:
    texts: list[str] = []

    async def gap(runner: MissionRunner, sitl: SitlThread) -> None:
        await wait_phase(runner, Phase.SURVEY)
        await inject(sitl, "cut", duration_s=7.5)  # 1.5 s wall: under telemetry_loss_s
        await wait_for(lambda: sitl.vehicle_state().failsafe, 10.0, "the offboard failsafe")
        texts.append("failsafe seen")

    flight = fly(short(qball, 3), tmp_path, during=gap)
    assert texts == ["failsafe seen"]  # the autopilot did leave OFFBOARD (POSCTL)
    assert "stop_commanding" not in flight.actions("mode")
    assert flight.summary["status"] == "completed"
    assert landed(flight)


def test_offboard_lost_by_the_autopilot_itself_stops_commanding(
    qball: Config, tmp_path: Path
) -> None:
    async def drop(runner: MissionRunner, sitl: SitlThread) -> None:
        await wait_phase(runner, Phase.SURVEY)
        await inject(sitl, "drop_setpoints", duration_s=10.0)  # PX4: OFFBOARD -> POSCTL

    flight = fly(short(qball, 8), tmp_path, during=drop)
    assert flight.actions("mode") == ["stop_commanding"]
    assert flight.summary["stop_reason"] == "left_offboard"
    assert flight.summary["end_action"] == "none"
    assert flight.after.armed  # in the autopilot's hands, not landed by us


def test_offboard_lost_and_regained_by_the_autopilot_resumes_when_allowed(
    qball: Config, tmp_path: Path
) -> None:
    async def drop(runner: MissionRunner, sitl: SitlThread) -> None:
        await wait_phase(runner, Phase.SURVEY)
        await inject(sitl, "drop_setpoints", duration_s=5.0)

    cfg = short(qball, 3, failsafe={"resume_after_pilot": True})
    flight = fly(cfg, tmp_path, during=drop)
    assert flight.actions("mode") == ["stop_commanding_wait", "resume"]
    assert flight.summary["status"] == "completed"
    assert landed(flight)


def test_a_cut_link_lands_when_the_config_says_land(qball: Config, tmp_path: Path) -> None:
    async def cut(runner: MissionRunner, sitl: SitlThread) -> None:
        await wait_phase(runner, Phase.SURVEY)
        await inject(sitl, "cut", duration_s=25.0)

    cfg = short(qball, 6, failsafe={"telemetry_loss_action": "land"})
    flight = fly(cfg, tmp_path, during=cut)
    assert flight.actions("link") == ["pause", "land"]
    assert flight.summary["status"] == "aborted"
    assert flight.summary["stop_reason"] == "link_lost"
    assert landed(flight)


def test_a_link_that_stays_down_past_the_resume_timeout_lands_once_it_answers(
    qball: Config, tmp_path: Path
) -> None:
    async def cut(runner: MissionRunner, sitl: SitlThread) -> None:
        await wait_phase(runner, Phase.SURVEY)
        await inject(sitl, "cut", duration_s=40.0)  # 8 s of wall time at 5x

    cfg = short(qball, 6, failsafe={"telemetry_resume_timeout_s": 1.0})
    flight = fly(cfg, tmp_path, during=cut)
    assert flight.actions("link") == ["pause", "land"]
    assert flight.summary["stop_reason"] == "link_lost"
    assert landed(flight)


def test_offboard_refused_a_few_times_is_retried_and_the_mission_flies(
    qball: Config, tmp_path: Path
) -> None:
    flight = fly(short(qball, 1), tmp_path, faults="reject_offboard=2,reject_arm=1")
    commands = flight.failsafes("command")
    assert [(r["command"], r["action"]) for r in commands] == [
        ("arm", "retry"),
        ("offboard start", "retry"),
        ("offboard start", "retry"),
    ]
    assert flight.summary["status"] == "completed"
    assert landed(flight)


def test_offboard_refused_for_good_aborts_cleanly_and_lands(qball: Config, tmp_path: Path) -> None:
    flight = fly(short(qball, 3), tmp_path, faults="reject_offboard=50")
    retries = qball.vehicle.command_retries
    assert flight.actions("command") == ["retry"] * retries + ["abort"]
    assert flight.summary["status"] == "aborted"
    assert flight.summary["stop_reason"] == "offboard_refused"
    assert "survey" not in flight.phases()
    assert landed(flight)


def test_arm_refused_for_good_aborts_on_the_ground(qball: Config, tmp_path: Path) -> None:
    flight = fly(short(qball, 3), tmp_path, faults="reject_arm=50")
    assert flight.actions("command")[-1] == "abort"
    assert flight.summary["stop_reason"] == "arm_refused"
    assert "survey" not in flight.phases()
    assert flight.after.landed_state == "ON_GROUND" and not flight.after.armed
    assert flight.result.exit_code == 1


def test_low_battery_finishes_the_mission_and_lands(qball: Config, tmp_path: Path) -> None:
    async def drain(runner: MissionRunner, sitl: SitlThread) -> None:
        await wait_phase(runner, Phase.SURVEY)
        await inject(sitl, "battery_low")

    flight = fly(short(qball, 8), tmp_path, during=drain)
    assert flight.actions("battery") == ["finish_and_land"]
    assert flight.summary["stop_reason"] == "low_battery"
    assert flight.summary["waypoints"] < 8
    assert flight.phases()[-2:] == ["finish", "land"]
    assert flight.summary["estimate"]["x"] is not None
    assert landed(flight)


def test_a_pilot_taking_over_is_never_fought(qball: Config, tmp_path: Path) -> None:
    async def take_over(runner: MissionRunner, sitl: SitlThread) -> None:
        await wait_phase(runner, Phase.SURVEY)
        await inject(sitl, "pilot_takeover", mode="POSCTL")

    flight = fly(short(qball, 8), tmp_path, during=take_over)
    assert flight.actions("mode") == ["stop_commanding"]
    assert flight.summary["status"] == "aborted"
    assert flight.summary["end_action"] == "none"
    assert flight.after.mode == "POSCTL"  # still the pilot's mode: no HOLD, no LAND from us
    assert flight.after.armed


def test_a_pilot_handing_back_lets_the_mission_resume_when_allowed(
    qball: Config, tmp_path: Path
) -> None:
    async def take_over_and_back(runner: MissionRunner, sitl: SitlThread) -> None:
        await wait_phase(runner, Phase.SURVEY)
        await inject(sitl, "pilot_takeover", mode="POSCTL")
        await wait_for(lambda: "pilot" in runner.paused, 10.0, "the pause for the pilot")
        await inject(sitl, "pilot_takeover", mode="HOLD")

    cfg = short(qball, 3, failsafe={"resume_after_pilot": True})
    flight = fly(cfg, tmp_path, during=take_over_and_back)
    assert flight.actions("mode") == ["stop_commanding_wait", "resume"]
    assert flight.summary["status"] == "completed"
    assert landed(flight)


def test_gas_dropout_holds_then_finishes_and_lands_after_the_timeout(
    qball: Config, tmp_path: Path
) -> None:
    async def drop(runner: MissionRunner, sitl: SitlThread) -> None:
        await wait_phase(runner, Phase.SURVEY)
        await inject(sitl, "gas_dropout")  # for good

    cfg = short(qball, 8, sensors={"gas": "mavlink"})
    flight = fly(cfg, tmp_path, during=drop)
    assert flight.actions("sensor") == ["hold", "finish_and_land"]
    assert flight.summary["stop_reason"] == "sensor_timeout"
    assert landed(flight)


def test_nan_gas_readings_hold_the_vehicle_until_they_are_valid_again(
    qball: Config, tmp_path: Path
) -> None:
    async def nan(runner: MissionRunner, sitl: SitlThread) -> None:
        await wait_phase(runner, Phase.SURVEY)
        await inject(sitl, "gas_nan", duration_s=6.0)  # > stale_after_s, < sensor_timeout_s

    # far under the hold's timeout, so that a loaded machine cannot stretch the hold past
    # it (the battery blip in test_paused_and_unknown.py did, with the default 10 s)
    cfg = short(qball, 2, sensors={"gas": "mavlink"}, failsafe={"sensor_timeout_s": 30.0})
    flight = fly(cfg, tmp_path, during=nan)
    # hold, then resume; on a starved machine a telemetry stall may hold it once more,
    # but every hold is resumed and none ends the mission
    actions = flight.actions("sensor")
    assert actions[:2] == ["hold", "resume"]
    assert actions == ["hold", "resume"] * (len(actions) // 2)
    assert flight.summary["gas_sensor"]["rejected_nan"] > 0
    assert all(r["reading"] is not None for r in flight.records if r["type"] == "sample")
    assert flight.summary["status"] == "completed"


def test_a_position_outside_the_fence_brings_the_vehicle_back_inside(
    qball: Config, tmp_path: Path
) -> None:
    async def glitch(runner: MissionRunner, sitl: SitlThread) -> None:
        await wait_phase(runner, Phase.SURVEY)
        await inject(sitl, "glitch", north_m=-1.6)  # the estimate jumps out past x = 0

    flight = fly(short(qball, 3), tmp_path, during=glitch)
    assert flight.actions("geofence")[:2] == ["return_inside", "resume"]
    assert flight.summary["status"] == "completed"


def test_sigusr1_is_an_emergency_stop_that_lands(qball: Config, tmp_path: Path) -> None:
    async def emergency(runner: MissionRunner, sitl: SitlThread) -> None:
        await wait_phase(runner, Phase.SURVEY)
        os.kill(os.getpid(), signal.SIGUSR1)

    flight = fly(short(qball, 8), tmp_path, during=emergency, handle_signals=True)
    assert flight.actions("signal") == ["emergency_stop"]
    assert flight.summary["stop_reason"] == "sigusr1"
    assert flight.phases()[-2:] == ["finish", "land"]
    assert landed(flight)


def test_sigterm_with_on_signal_hold_leaves_the_vehicle_hovering_in_hold(
    qball: Config, tmp_path: Path
) -> None:
    async def stop(runner: MissionRunner, sitl: SitlThread) -> None:
        await wait_phase(runner, Phase.SURVEY)
        os.kill(os.getpid(), signal.SIGTERM)

    cfg = short(qball, 8, failsafe={"on_signal": "hold"})
    flight = fly(cfg, tmp_path, during=stop, handle_signals=True)
    assert flight.actions("signal") == ["graceful_stop"]
    assert flight.summary["stop_reason"] == "sigterm"
    assert flight.phases()[-2:] == ["finish", "hold"]
    assert flight.after.mode == "HOLD" and flight.after.armed


def test_a_slow_link_between_arming_and_takeoff_does_not_let_px4_disarm_first(
    qball: Config, tmp_path: Path
) -> None:
    """600 ms each way: the takeoff altitude (a parameter write, a round trip or more) is
    set before arming, so the takeoff command reaches the autopilot well within
    COM_DISARM_PRFLT (10 s, 2 s of wall time at 5x) of the arming; set after it, PX4 had
    auto-disarmed and refused the takeoff."""
    flight = fly(short(qball, 1), tmp_path, faults="latency_ms=600")
    assert flight.summary["status"] == "completed", flight.summary["stop_reason"]
    assert "takeoff" not in [r["command"] for r in flight.failsafes("command")]
    assert landed(flight)
