"""The adapter's and preflight's pure rules: health in words, the height datum, ArduCopter's
mode names, the positioning fit, the fence's resume line, never a NaN setpoint."""

from __future__ import annotations

import asyncio
import math

import pytest

from companion.config import ArenaConfig, Config, VehicleConfig
from companion.errors import VehicleError
from companion.frames import arena_to_ned, origin_placing_start_at
from companion.mission.failsafes import FailsafeFence
from companion.mission.preflight import accuracy_needed_m, position_fit
from companion.vehicle.autopilots import arducopter_mode_name
from companion.vehicle.height import HeightDatum
from companion.vehicle.mavsdk_vehicle import MavsdkVehicle
from companion.vehicle.state import ARDUPILOT, NEEDED_MESSAGES, PX4, VehicleState


def healthy_state(autopilot: str = PX4) -> VehicleState:
    s = VehicleState(connected=True, autopilot=autopilot, local_position_ok=True, armable=True)
    s.x_m = s.y_m = s.down_m = 0.0
    s.height_m, s.ground_down_m = 0.0, 0.0
    s.seen = set(NEEDED_MESSAGES)
    return s


def test_health_problems_name_the_messages_that_never_arrived() -> None:
    s = healthy_state()
    assert s.healthy() and s.health_problems() == []
    s.seen.discard("LOCAL_POSITION_NED")
    assert s.health_problems() == [
        "no LOCAL_POSITION_NED received from the autopilot (position and mission time)"
    ]


def test_health_needs_a_height_and_on_ardupilot_a_home() -> None:
    s = healthy_state()
    s.ground_down_m = math.nan
    assert not s.healthy() and "no height above take-off yet" in s.health_problems()
    a = healthy_state(ARDUPILOT)
    assert not a.healthy() and a.health_problems() == ["no home position"]
    a.home_position_ok = True
    assert a.healthy()


def test_off_the_ground_is_in_air_or_taking_off() -> None:
    s = VehicleState()
    for landed, flying in [("ON_GROUND", False), ("TAKEOFF", True), ("IN_AIR", True)]:
        s.landed_state = landed
        assert s.off_the_ground is flying
    s.landed_state = "LANDING"
    assert not s.off_the_ground


def test_the_datum_is_the_median_of_paired_samples_and_follows_a_new_home() -> None:
    d = HeightDatum(window=5)
    assert math.isnan(d.ground_down_m)
    d.on_height(0.5, 0.0)  # no local down yet: no sample
    assert math.isnan(d.ground_down_m)
    t = 10.0
    for down, height in [(-0.2, 0.0), (-0.2, 0.01), (-0.2, -0.01), (-0.2, 0.9)]:  # one odd
        d.on_down(down, t)
        d.on_height(height, t + 0.01)
        t += 0.1
    assert d.ground_down_m == pytest.approx(-0.2, abs=0.011)
    d.on_down(-0.2, t)
    d.on_height(0.3, t + 1.0)  # a second apart: not a pair
    assert d.ground_down_m == pytest.approx(-0.2, abs=0.011)
    for _ in range(3):  # home re-set at arming: the relative altitude reads 0.5 lower
        t += 0.1
        d.on_down(-0.2, t)
        d.on_height(-0.5, t)
    assert d.ground_down_m == pytest.approx(-0.7, abs=1e-9)


def test_arducopter_modes_read_as_the_pilot_rules_need() -> None:
    assert arducopter_mode_name(4) == "OFFBOARD"  # GUIDED: the companion commands it
    assert arducopter_mode_name(17) == "HOLD"  # BRAKE: stopped, a hand-back
    assert arducopter_mode_name(5) == "LOITER"  # the pilot's stick mode (mavsdk: HOLD)
    assert arducopter_mode_name(9) == "LAND"
    assert arducopter_mode_name(99) == "ARDUCOPTER_MODE_99"


def test_positioning_fit_for_the_qball_arena() -> None:
    cfg = Config()
    assert accuracy_needed_m(cfg) == pytest.approx(0.1)  # 2 m arena: 2 / 20
    assert position_fit(cfg, 0.02, "ESTIMATOR_STATUS") is None
    assert position_fit(cfg, math.nan, "none") is None  # unknown: not judged here
    message = position_fit(cfg, 1.29, "ESTIMATOR_STATUS.pos_horiz_accuracy")  # real SIH
    assert message is not None and "1.29 m" in message and "indoor positioning" in message
    looser = cfg.with_overrides(failsafe={"position_accuracy_m": 2.0})
    assert position_fit(looser, 1.29, "x") is None


def test_the_fence_resumes_only_inside_by_the_margin_and_flies_back_past_it() -> None:
    fence = FailsafeFence.from_config(ArenaConfig(geofence_margin_m=0.05), 0.3)
    assert not fence.inside_by_margin(0.02, 1.0) and fence.inside_by_margin(0.05, 1.0)
    x, y = fence.return_point(-0.4, 1.0)
    assert (x, y) == pytest.approx((0.1, 1.0)) and fence.inside_by_margin(x, y)
    bare = FailsafeFence.from_config(ArenaConfig(), 0.3)  # no margin: back inside the arena
    assert bare.inside_by_margin(0.0, 1.0) and bare.return_point(-1.0, 1.0)[0] == 0.05


def test_origin_vehicle_puts_the_start_on_the_vehicle() -> None:
    arena = ArenaConfig(x_axis_yaw_deg=30.0)
    north, east = origin_placing_start_at(arena, 3.0, -2.0)
    placed = arena.model_copy(update={"origin_north_m": north, "origin_east_m": east})
    assert arena_to_ned(placed, placed.start_x_m, placed.start_y_m) == pytest.approx((3.0, -2.0))


@pytest.mark.parametrize(
    ("datum", "x", "height"), [(math.nan, 1.0, 0.7), (0.0, math.nan, 0.7), (0.0, 1.0, math.nan)]
)
def test_a_setpoint_with_a_nan_is_never_sent(datum: float, x: float, height: float) -> None:
    vehicle = MavsdkVehicle(VehicleConfig(), ArenaConfig())  # not connected: nothing to send to
    vehicle.state.ground_down_m = datum
    with pytest.raises(VehicleError, match="not finite"):
        asyncio.run(vehicle.set_setpoint(x, 1.0, height))
    assert vehicle.last_setpoint is None
