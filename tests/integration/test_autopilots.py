"""The app against the stand-in's PX4 and ArduPilot flavours and the real autopilots' habits
(shared/REAL_AUTOPILOTS.md): real mavsdk, 5x, short missions.

Truth (height, speed) comes from the stand-in's simulated vehicle, sampled while the
mission searches; the app only ever sees what the autopilot reports.
"""

from __future__ import annotations

import asyncio
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from companion.config import Config
from companion.mission import preflight
from companion.mission.phases import Phase
from companion.mission.runner import MissionRunner
from sim.sitl import SitlThread
from tests.integration.sitl_flight import (
    Flight,
    fly,
    fly_in_a_row,
    inject,
    stand_in_param,
    wait_for,
    wait_phase,
)

pytestmark = pytest.mark.integration

SEARCH = (Phase.SURVEY, Phase.SEEK)


def short(cfg: Config, waypoints: int = 3, **sections: dict[str, object]) -> Config:
    vehicle = {"command_retry_interval_s": 0.2, **sections.pop("vehicle", {})}
    return cfg.with_overrides(planner={"waypoint_budget": waypoints}, vehicle=vehicle, **sections)


def landed(flight: Flight) -> bool:
    return bool(flight.after.landed_state == "ON_GROUND" and not flight.after.armed)


def events(flight: Flight, name: str) -> list[dict[str, Any]]:
    return [r for r in flight.records if r["type"] == "event" and r["name"] == name]


class Truth:
    """The stand-in's true vehicle while the mission searches, and its parameters."""

    def __init__(self, *params: str) -> None:
        self.samples: list[Any] = []
        self.params = params
        self.param_values: list[dict[str, float]] = []

    async def __call__(self, runner: MissionRunner, sitl: SitlThread) -> None:
        await wait_phase(runner, Phase.SURVEY, 60.0)
        while runner.phase in SEARCH:
            self.samples.append(sitl.vehicle_state())
            if self.params and len(self.samples) % 10 == 1:
                self.param_values.append({p: stand_in_param(sitl, p) for p in self.params})
            await asyncio.sleep(0.1)

    def heights_m(self) -> np.ndarray:
        return np.array([-s.down_m for s in self.samples])

    def speeds_mps(self, window_s: float = 1.0) -> np.ndarray:
        """True horizontal speed over windows of ``window_s`` simulated seconds."""
        t = np.array([s.sim_time_s for s in self.samples])
        ne = np.array([(s.north_m, s.east_m) for s in self.samples])
        out = []
        j = 0
        for i in range(len(t)):
            while t[i] - t[j] > window_s:
                j += 1
            if j < i and t[i] - t[j] >= 0.5 * window_s:
                out.append(float(np.hypot(*(ne[i] - ne[j]))) / (t[i] - t[j]))
        return np.array(out)


def assert_flew_at_mission_height(truth: Truth, height_m: float) -> None:
    heights = truth.heights_m()
    assert len(heights) > 20, "too few samples of the search"
    assert np.all(np.abs(heights - height_m) <= 0.1), (heights.min(), heights.max())


# ---------------------------------------------------------------- ArduPilot out of the box


def test_ardupilot_flies_out_of_the_box_from_a_cold_start(qball: Config, tmp_path: Path) -> None:
    """ArduCopter with its default SRn_* of 0 and a 42 s cold start: the app asks for its
    telemetry, waits through the cold start, takes off by NAV_TAKEOFF, flies GUIDED, lands,
    restores WPNAV_SPEED and leaves it in STABILIZE (where the next arm works)."""
    truth = Truth("WPNAV_SPEED")
    boot_values: list[float] = []
    (flight,) = fly_in_a_row(
        short(qball),
        tmp_path,
        1,
        during=truth,
        autopilot="ardupilot",
        cold_start_s=42.0,
        xy_speed_max_mps=10.0,
        on_stand_in=lambda sitl: boot_values.append(stand_in_param(sitl, "WPNAV_SPEED")),
    )
    assert flight.summary["status"] == "completed", flight.summary["stop_reason"]
    assert not flight.summary["failsafes"]
    assert landed(flight) and flight.after.mode == "STABILIZE"
    assert flight.after.nan_setpoints == 0
    assert truth.samples[0].sim_time_s >= 42.0  # the default health wait covered it
    assert {v["WPNAV_SPEED"] for v in truth.param_values} == {20.0}  # its minimum, cm/s
    assert boot_values == [1000.0]  # restored after the mission
    assert_flew_at_mission_height(truth, qball.arena.altitude_m)


def test_offboard_takeoff_on_ardupilot_is_refused_before_arming(
    qball: Config, tmp_path: Path
) -> None:
    cfg = short(qball, vehicle={"takeoff": "offboard"})
    flight = fly(cfg, tmp_path, autopilot="ardupilot")
    assert flight.summary["status"] == "failed"
    assert flight.summary["stop_reason"].startswith("offboard_takeoff_unsupported")
    assert 'takeoff = "action"' in flight.summary["stop_reason"]
    assert "takeoff" not in flight.phases() and not flight.after.armed


def test_a_takeoff_that_never_lifts_off_ends_when_the_vehicle_disarms(
    qball: Config, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """With the refusal switched off, an offboard climb on ArduCopter never lifts off and
    ArduCopter disarms after DISARM_DELAY (10 s): the app notices at once, not after its
    60 s take-off timeout, and sends nothing to the disarmed vehicle."""
    monkeypatch.setattr(preflight, "offboard_takeoff_supported", lambda autopilot: True)
    cfg = short(qball, vehicle={"takeoff": "offboard"})
    flight = fly(cfg, tmp_path, autopilot="ardupilot")
    assert flight.summary["stop_reason"] == "disarmed_in_takeoff"
    assert "takeoff:disarmed" in flight.summary["failsafes"]
    assert flight.summary["end_action"] == "none"
    (takeoff,) = [r for r in flight.records if r["type"] == "phase" and r["phase"] == "takeoff"]
    assert flight.summary["mission_time_s"] - takeoff["t"] < 20.0
    assert "land" not in flight.phases()
    assert not flight.after.armed


def test_on_ardupilot_loiter_is_a_pilot_and_brake_a_hand_back(
    qball: Config, tmp_path: Path
) -> None:
    """mavsdk reports both LOITER and BRAKE as HOLD; LOITER is the pilot's stick mode, so
    a takeover into it is never taken for a hand-back; BRAKE (stopped) is one."""
    cfg = short(qball, 4, failsafe={"resume_after_pilot": True, "pilot_resume_timeout_s": 30.0})
    seen: list[str] = []

    async def pilot(runner: MissionRunner, sitl: SitlThread) -> None:
        await wait_phase(runner, Phase.SURVEY, 60.0)
        await inject(sitl, "pilot_takeover", mode="LOITER")
        await wait_for(lambda: "pilot" in runner.paused, 10.0, "the pause")
        await asyncio.sleep(2.0)  # 10 s simulated in LOITER: still paused
        seen.append(runner.state.flight_mode)
        assert "pilot" in runner.paused
        await inject(sitl, "pilot_takeover", mode="BRAKE")

    flight = fly(cfg, tmp_path, during=pilot, autopilot="ardupilot")
    assert seen == ["LOITER"]
    assert flight.actions("mode") == ["stop_commanding_wait", "resume"]
    assert flight.summary["status"] == "completed"
    assert landed(flight)


# ---------------------------------------------------------------- PX4's habits


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_two_missions_in_a_row(qball: Config, tmp_path: Path, autopilot: str) -> None:
    """PX4 keeps OFFBOARD as its intended mode after landing (sticky, as the real one) and
    ArduCopter stays in LAND: the app leaves each where the next mission can arm. The
    second starts where the first landed (the arena placed there)."""
    cfg = short(qball, 2, arena={"origin": "vehicle"})
    flights = fly_in_a_row(cfg, tmp_path, 2, autopilot=autopilot)
    for flight in flights:
        assert flight.summary["status"] == "completed", flight.summary["stop_reason"]
        assert landed(flight)
    assert flights[0].after.mode == ("HOLD" if autopilot == "px4" else "STABILIZE")


def test_a_stale_px4_takeoff_altitude_is_held_at_the_mission_height(
    qball: Config, tmp_path: Path
) -> None:
    """Real PX4 SIH once took off to its default MIS_TAKEOFF_ALT (2.5 m) although the app's
    0.7 m had been acknowledged, and said it flew (EXTENDED_SYS_STATE, 1 Hz) only at
    1.75 m. The stand-in's navigator keeps the stale 2.5 m and climbs at 1 m/s (SIH's
    MPC_TKO_SPEED 1.5): the app must stop the climb at the mission height itself."""
    heights: list[float] = []

    async def climb(runner: MissionRunner, sitl: SitlThread) -> None:
        await wait_phase(runner, Phase.TAKEOFF, 60.0)
        while runner.phase in (Phase.TAKEOFF, *SEARCH):
            heights.append(-sitl.vehicle_state().down_m)
            await asyncio.sleep(0.02)

    flight = fly(
        short(qball), tmp_path, during=climb, stale_takeoff_alt_m=2.5, vertical_speed_mps=1.0
    )
    assert flight.summary["status"] == "completed", flight.summary["stop_reason"]
    assert len(heights) > 50
    assert max(heights) <= qball.arena.altitude_m + 0.25, max(heights)
    (airborne,) = events(flight, "airborne")
    assert abs(airborne["height_m"] - qball.arena.altitude_m) <= 0.25
    assert landed(flight)


@pytest.mark.parametrize("bias_m", [-0.5, 0.5])
def test_a_boot_height_bias_does_not_change_the_flight_height(
    qball: Config, tmp_path: Path, bias_m: float
) -> None:
    """PX4's local z on the ground drifts boot to boot (-0.6 to +0.76 m measured); the
    height above take-off comes from the relative altitude and stays right."""
    truth = Truth()
    flight = fly(short(qball), tmp_path, during=truth, height_bias_m=bias_m)
    assert flight.summary["status"] == "completed", flight.summary["stop_reason"]
    (airborne,) = events(flight, "airborne")
    assert abs(airborne["height_m"] - qball.arena.altitude_m) <= 0.1
    assert_flew_at_mission_height(truth, qball.arena.altitude_m)
    assert landed(flight)


def test_the_autopilot_speed_limit_holds_for_the_mission_and_is_restored(
    qball: Config, tmp_path: Path
) -> None:
    truth = Truth("MPC_XY_VEL_MAX")
    after: list[float] = []
    (flight,) = fly_in_a_row(
        short(qball, 4),
        tmp_path,
        1,
        during=truth,
        xy_speed_max_mps=12.0,  # PX4's default
        on_stand_in=lambda sitl: after.append(stand_in_param(sitl, "MPC_XY_VEL_MAX")),
    )
    assert flight.summary["status"] == "completed", flight.summary["stop_reason"]
    assert {round(v["MPC_XY_VEL_MAX"], 4) for v in truth.param_values} == {0.15}
    assert after == [12.0]
    speeds = truth.speeds_mps()
    assert len(speeds) > 20
    assert float(np.percentile(speeds, 95)) <= 0.18, np.percentile(speeds, [50, 95, 100])
    (done,) = events(flight, "after_flight")
    assert done["restored"][0] == "MPC_XY_VEL_MAX" and done["mode"] == "HOLD"


class Trail:
    """How far the true vehicle trails the setpoint the app last sent, while the carrot
    moves (the setpoint changed since the last look), and the feed-forwards sent."""

    def __init__(self) -> None:
        self.lags_m: list[float] = []
        self.feed_forwards: set[float] = set()

    async def __call__(self, runner: MissionRunner, sitl: SitlThread) -> None:
        await wait_phase(runner, Phase.SURVEY, 60.0)
        last = None
        while runner.phase in SEARCH:
            sent, ff = runner.vehicle.last_setpoint, runner.vehicle.last_velocity_xy
            s = sitl.vehicle_state()
            moving = sent is not None and last is not None and sent != last
            if moving and sent is not None and not runner.control.paused:
                self.lags_m.append(math.hypot(s.x_m - sent[0], s.y_m - sent[1]))
                self.feed_forwards.add(round(math.hypot(*ff), 3))
            last = sent
            await asyncio.sleep(0.1)

    def median_lag_m(self) -> float:
        assert len(self.lags_m) > 20, len(self.lags_m)
        return float(np.median(self.lags_m))


def test_with_the_carrots_velocity_the_vehicle_trails_the_carrot_less(
    qball: Config, tmp_path: Path
) -> None:
    """Real PX4 SIH on positions alone flew only once it had fallen behind the carrot, then
    caught up (true speed p95 0.20-0.25 m/s against 0.15). On positions alone the
    stand-in's position loop (gain 1.5 /s) trails a carrot at 0.15 m/s by v / K = 0.1 m;
    with the carrot's velocity as feed-forward the vehicle keeps up (what lag is left comes
    from the leg's start: the 0.15 m/s limit leaves no speed to close it)."""
    trails = {}
    for feed_forward in (False, True):
        trail = Trail()
        cfg = short(qball, 4, vehicle={"velocity_feed_forward": feed_forward})
        flight = fly(cfg, tmp_path / str(feed_forward), during=trail)
        assert flight.summary["status"] == "completed", flight.summary["stop_reason"]
        trails[feed_forward] = trail
    assert trails[False].feed_forwards == {0.0}
    assert 0.15 in trails[True].feed_forwards
    assert trails[False].median_lag_m() == pytest.approx(0.1, abs=0.03)
    # measured 0.66-0.71 of it: the legs are short (2 s), so much of the lag left is the
    # legs' starts, and the samples are taken at wall time, so a busy machine adds its own
    assert trails[True].median_lag_m() < 0.85 * trails[False].median_lag_m()


# ---------------------------------------------------------------- positioning and the arena


def test_gps_grade_positioning_is_refused_naming_what_to_do(qball: Config, tmp_path: Path) -> None:
    flight = fly(short(qball), tmp_path, positioning="gps", gps_error_m=0.5)
    reason = flight.summary["stop_reason"]
    assert flight.summary["status"] == "failed"
    assert reason.startswith("position_accuracy"), reason
    assert "indoor positioning" in reason and "larger arena" in reason
    assert "takeoff" not in flight.phases() and not flight.after.armed


def _stand_in_elsewhere(cfg: Config) -> Config:
    """The stand-in's arena 1 m south-west in NED: the vehicle stands at the app's (0, 0)."""
    return cfg.with_overrides(arena={"origin_north_m": -1.0, "origin_east_m": -1.0})


def test_a_vehicle_away_from_the_start_is_refused(qball: Config, tmp_path: Path) -> None:
    flight = fly(short(qball), tmp_path, sitl_cfg=_stand_in_elsewhere(qball))
    reason = flight.summary["stop_reason"]
    assert flight.summary["status"] == "failed" and reason.startswith("not_at_start"), reason
    assert 'origin = "vehicle"' in reason
    assert "takeoff" not in flight.phases() and not flight.after.armed


def test_arena_origin_vehicle_places_the_start_where_the_vehicle_stands(
    qball: Config, tmp_path: Path
) -> None:
    cfg = short(qball, arena={"origin": "vehicle"})
    flight = fly(cfg, tmp_path, sitl_cfg=_stand_in_elsewhere(qball))
    assert flight.summary["status"] == "completed", flight.summary["stop_reason"]
    (placed,) = events(flight, "arena_placed")
    assert math.hypot(placed["origin_north_m"] + 1.0, placed["origin_east_m"] + 1.0) < 0.05
    assert landed(flight)


def test_after_a_fence_excursion_the_mission_resumes_only_inside_by_the_margin(
    qball: Config, tmp_path: Path
) -> None:
    async def glitch(runner: MissionRunner, sitl: SitlThread) -> None:
        await wait_phase(runner, Phase.SURVEY)
        await inject(sitl, "glitch", north_m=-1.6)  # the estimate jumps out past x = 0

    flight = fly(short(qball), tmp_path, during=glitch)
    fence = flight.failsafes("geofence")
    assert [f["action"] for f in fence][:2] == ["return_inside", "resume"]
    margin = qball.arena.geofence_margin_m
    assert fence[0]["target_x"] >= 2 * margin - 1e-9  # flies back deeper than the line
    assert fence[1]["x"] >= margin  # and goes on only once past it
    assert flight.summary["status"] == "completed"


def test_a_health_wait_that_times_out_names_what_never_arrived(
    qball: Config, tmp_path: Path
) -> None:
    """ArduCopter still in its cold start sends no position at all: the error says so in
    words, not as mavsdk's flag names."""
    cfg = short(qball, vehicle={"health_timeout_s": 3.0})
    flight = fly(cfg, tmp_path, autopilot="ardupilot", cold_start_s=600.0)
    reason = flight.summary["stop_reason"]
    assert flight.summary["status"] == "failed"
    assert reason.startswith("preflight: not healthy after 3 s"), reason
    assert "no LOCAL_POSITION_NED received from the autopilot" in reason
    assert "no GLOBAL_POSITION_INT received from the autopilot" in reason
    assert "no HEARTBEAT" not in reason and "no SYS_STATUS" not in reason  # those came
    assert not flight.after.armed


def test_the_vertical_fence_brings_a_sunk_vehicle_back_to_mission_height(
    qball: Config, tmp_path: Path
) -> None:
    """Setpoints dropped for a moment: PX4 falls back to POSCTL and, with no stick input,
    sinks; once OFFBOARD is back the vertical fence holds the search until the vehicle is
    at mission height again."""

    async def drop(runner: MissionRunner, sitl: SitlThread) -> None:
        await wait_phase(runner, Phase.SURVEY)
        await inject(sitl, "drop_setpoints", duration_s=10.0)  # POSCTL after 1 s, 9 s

    cfg = short(qball, 3, failsafe={"resume_after_pilot": True})
    # sinks 0.05 m/s in POSCTL (0.45 m) and climbs back as slowly, so the 1 Hz heartbeat
    # (5 s simulated at 5x) shows OFFBOARD again before it is back at mission height
    sitl_cfg = cfg.with_overrides(sitl={"failsafe_sink_mps": 0.05, "vertical_speed_mps": 0.05})
    flight = fly(cfg, tmp_path, during=drop, sitl_cfg=sitl_cfg)
    height = flight.failsafes("height")
    assert [f["action"] for f in height] == ["return_to_height", "resume"], height
    assert height[0]["height_m"] < qball.arena.altitude_m - cfg.failsafe.height_tolerance_m
    assert flight.summary["status"] == "completed"
    assert landed(flight)
