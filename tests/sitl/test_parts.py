"""The stand-in's pure parts: fault spec, frames, PX4 modes, parameters, dynamics,
setpoints, the commander's rules."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import development as mavlink

from companion.config import ArenaConfig
from companion.frames import arena_to_ned, arena_vector_to_ned, ned_to_arena, ned_vector_to_arena
from sim.sitl import FaultSpec
from sim.sitl.battery import Battery
from sim.sitl.commander import (
    MAV_RESULT_ACCEPTED,
    MAV_RESULT_TEMPORARILY_REJECTED,
    Commander,
    LandedState,
)
from sim.sitl.dynamics import DynamicsParams, Limits, QballDynamics, Target
from sim.sitl.faults import FaultState, Window
from sim.sitl.modes import Px4Mode, base_mode
from sim.sitl.params import int32_to_wire, px4_params, wire_to_int32
from sim.sitl.protocol import local_target


# ------------------------------------------------------------------ fault spec
def test_fault_spec_parses_every_item_and_prints_back_the_same_spec() -> None:
    text = (
        "loss=10,latency_ms=50,cut=30:5,cut=60,drop_setpoints=12:1.5,glitch=40:1.5:-0.5,"
        "gas_nan=20:5,gas_stuck=21:2,gas_dropout=22:3,wind_missing,drain=3,"
        "reject_offboard=2,reject_arm=1,low_battery=60"
    )
    spec = FaultSpec.parse(text)
    assert spec.loss_percent == 10 and spec.latency_ms == 50 and spec.drain == 3
    assert spec.cut == (Window(30, 5), Window(60, math.inf))
    assert spec.glitch[0].north_m == 1.5 and spec.glitch[0].east_m == -0.5
    assert spec.wind_missing == (Window(0.0),)
    assert (spec.reject_offboard, spec.reject_arm, spec.low_battery) == (2, 1, (60.0,))
    assert FaultSpec.parse(str(spec)) == spec
    assert FaultSpec.parse("") == FaultSpec() and str(FaultSpec()) == ""


@pytest.mark.parametrize(
    "bad",
    [
        "loss=abc",
        "loss=150",
        "bogus=1",
        "cut=5:0",
        "glitch=3",
        "reject_arm=-1",
        "drain=0",
        "latency_ms=nan",
        "cut=inf:2",
        "glitch=1:1e9",
    ],
)
def test_fault_spec_refuses_bad_items_naming_them(bad: str) -> None:
    with pytest.raises(ValueError, match=bad.split("=")[0]):
        FaultSpec.parse(f"loss=1,{bad}")


def test_window_holds_its_start_and_not_its_end() -> None:
    w = Window(2.0, 3.0)
    assert [w.contains(t) for t in (1.99, 2.0, 4.99, 5.0)] == [False, True, True, False]


# ------------------------------------------------------------------ frames
def test_arena_frame_maps_to_ned_by_origin_and_yaw_and_back() -> None:
    rng = np.random.default_rng(3)
    for _ in range(50):
        yaw, on, oe = rng.uniform(-360, 360), rng.uniform(-50, 50), rng.uniform(-50, 50)
        arena = ArenaConfig(x_axis_yaw_deg=yaw, origin_north_m=on, origin_east_m=oe)
        x, y = rng.uniform(0, 2, 2)
        n, e = arena_to_ned(arena, x, y)
        # distances are kept, the x axis points along the heading yaw (clockwise from north)
        assert math.hypot(n - on, e - oe) == pytest.approx(math.hypot(x, y))
        ux = arena_vector_to_ned(arena, 1.0, 0.0)
        assert math.degrees(math.atan2(ux[1], ux[0])) % 360 == pytest.approx(yaw % 360)
        uy = arena_vector_to_ned(arena, 0.0, 1.0)  # y is 90 deg clockwise of x
        assert math.degrees(math.atan2(uy[1], uy[0])) % 360 == pytest.approx((yaw + 90) % 360)
        assert ned_to_arena(arena, n, e) == pytest.approx((x, y))
        assert ned_vector_to_arena(arena, *arena_vector_to_ned(arena, x, y)) == pytest.approx(
            (x, y)
        )
    assert arena_to_ned(ArenaConfig(), 1.5, 0.5) == pytest.approx((1.5, 0.5))  # x=N, y=E


# ------------------------------------------------------------------ modes
def test_px4_custom_mode_puts_main_in_byte_2_and_sub_in_byte_3() -> None:
    for mode in Px4Mode:
        cm = mode.custom_mode
        assert (cm >> 16) & 0xFF == mode.main and (cm >> 24) & 0xFF == mode.sub
        assert cm & 0xFFFF == 0
        assert Px4Mode.from_custom_mode(cm) is mode
        assert Px4Mode.from_main_sub(mode.main, mode.sub) is mode
    assert Px4Mode.from_main_sub(4, 99) is None and Px4Mode.from_main_sub(42, 0) is None
    assert Px4Mode.from_main_sub(6, 7) is Px4Mode.OFFBOARD  # sub ignored outside AUTO


def test_base_mode_bits_follow_the_mode_family_and_arming() -> None:
    for mode in Px4Mode:
        for armed in (False, True):
            bits = base_mode(mode, armed)
            assert bits & 1  # CUSTOM_MODE_ENABLED always
            assert bool(bits & 128) == armed
            assert bool(bits & 4) == bool(bits & 8) == mode.is_auto
            assert bool(bits & 64) == mode.is_pilot_mode
    assert base_mode(Px4Mode.OFFBOARD, True) & (4 | 8 | 64) == 0


# ------------------------------------------------------------------ parameters
def test_int32_parameters_travel_bytewise_in_the_float_field() -> None:
    for value in (0, 1, -1, 10040, 2**31 - 1, -(2**31)):
        assert wire_to_int32(int32_to_wire(value)) == value
    assert int32_to_wire(1) < 1e-40  # a denormal, as PX4 sends it, not 1.0


def test_parameter_set_keeps_type_and_refuses_out_of_range_values() -> None:
    table = px4_params(
        takeoff_alt_m=0.7,
        xy_speed_mps=0.15,
        z_speed_mps=0.15,
        yaw_rate_degps=15.0,
        offboard_loss_s=1.0,
        disarm_land_s=2.0,
        disarm_preflight_s=10.0,
        battery_low=0.15,
        battery_critical=0.07,
    )
    assert table.get("MIS_TAKEOFF_ALT") == pytest.approx(0.7)
    p = table.set_from_wire("MIS_TAKEOFF_ALT", 2.0)
    assert p is not None and p.param_type == 9 and table.get("MIS_TAKEOFF_ALT") == 2.0
    table.set_from_wire("MIS_TAKEOFF_ALT", float("nan"))
    table.set_from_wire("MIS_TAKEOFF_ALT", -5.0)
    assert table.get("MIS_TAKEOFF_ALT") == 2.0
    assert table.set_from_wire("NO_SUCH_PARAM", 1.0) is None
    table.set_from_wire("NAV_DLL_ACT", int32_to_wire(2))
    assert table.get("NAV_DLL_ACT") == 2


# ------------------------------------------------------------------ dynamics
def _dynamics(jitter: float = 0.0, noise: float = 0.0) -> QballDynamics:
    params = DynamicsParams(
        response_time_s=0.3,
        position_gain_per_s=1.5,
        position_noise_m=noise,
        tracking_jitter_mps=jitter,
        jitter_tau_s=2.0,
    )
    return QballDynamics(params, np.random.default_rng(1), (0.0, 0.0, -1.0))


def test_horizontal_speed_is_limited_in_norm_and_heading_rate_to_15_deg_per_s() -> None:
    """PX4's MPC_XY_VEL_MAX (and ArduPilot's WPNAV_SPEED) cap the horizontal speed, not
    each axis: on a diagonal the vehicle flies 0.15 m/s, not 0.21."""
    dyn = _dynamics()
    limits = Limits(0.15, 0.15, 0.15, math.radians(15.0))
    target = Target(position_ned=(10.0, -10.0, -3.0), yaw_rad=3.0)  # 172 deg: > 10 s away
    yaw_before = dyn.yaw_rad
    peak = np.zeros(3)
    for _ in range(500):
        dyn.step(0.02, target, limits, motors_on=True)
        peak = np.maximum(peak, [math.hypot(*dyn.velocity[:2]), abs(dyn.velocity[2]), 0.0])
        assert abs(dyn.yaw_rate_radps) <= math.radians(15.0) + 1e-12
    assert np.all(peak[:2] <= 0.15 + 1e-9) and np.all(peak[:2] > 0.149)
    assert dyn.yaw_rad - yaw_before == pytest.approx(math.radians(15.0) * 10.0, rel=0.02)


def test_velocity_follows_a_step_with_the_first_order_time_constant() -> None:
    dyn = _dynamics()
    limits = Limits(0.15, 0.15, 0.15, 1.0)
    target = Target(velocity_ned=(0.1, 0.0, 0.0))
    for _ in range(15):  # 0.3 s = one time constant
        dyn.step(0.02, target, limits, motors_on=True)
    assert dyn.velocity[0] == pytest.approx(0.1 * (1 - math.exp(-1.0)), rel=0.01)


def test_tracking_jitter_makes_the_path_wander_and_noise_only_the_report() -> None:
    dyn = _dynamics(jitter=0.02, noise=0.01)
    limits = Limits(0.15, 0.15, 0.15, 1.0)
    hold = Target(position_ned=(0.0, 0.0, -1.0))
    offsets, report_err = [], []
    for _ in range(3000):
        dyn.step(0.02, hold, limits, motors_on=True)
        offsets.append(math.hypot(dyn.position[0], dyn.position[1]))
        report_err.append(dyn.estimate[0] - dyn.position[0])
    assert 0.002 < float(np.std(offsets)) < 0.05
    assert float(np.std(report_err)) == pytest.approx(0.01, rel=0.1)


def test_the_ground_stops_a_descent_and_a_disarmed_vehicle_falls() -> None:
    dyn = _dynamics()
    limits = Limits(0.15, 0.15, 0.15, 1.0)
    for _ in range(100):
        dyn.step(0.02, None, limits, motors_on=False)
    assert dyn.on_ground and dyn.position[2] == 0.0 and dyn.velocity[2] == 0.0


# ------------------------------------------------------------------ setpoints
def _setpoint(mask: int, frame: int = 1, x: float = 1.0, vx: float = 0.0) -> object:
    return mavlink.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, frame, mask, x, 2.0, -0.7, vx, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.0
    )


def test_mavsdk_position_setpoint_becomes_a_position_and_yaw_target() -> None:
    target = local_target(_setpoint(2552), yaw_rad=0.0)  # MAVSDK's set_position_ned mask
    assert target is not None
    assert target.position_ned == (1.0, 2.0, -0.7) and target.velocity_ned is None
    assert target.yaw_rad == 0.5 and target.yaw_rate_radps is None


def test_body_velocity_setpoint_is_rotated_by_the_heading() -> None:
    target = local_target(_setpoint(1479, frame=8, vx=0.1), yaw_rad=math.pi / 2)
    assert target is not None and target.position_ned is None
    assert target.velocity_ned == pytest.approx((0.0, 0.1, 0.0))


@pytest.mark.parametrize(
    ("mask", "frame", "x"),
    [
        (2552, 1, math.nan),
        (2552, 1, 1e9),
        (2552, 1, math.inf),
        (2552, 6, 1.0),
        (0b111111111, 1, 1.0),
    ],
)
def test_unusable_setpoints_are_dropped(mask: int, frame: int, x: float) -> None:
    assert local_target(_setpoint(mask, frame=frame, x=x), yaw_rad=0.0) is None


# ------------------------------------------------------------------ commander
def _commander() -> tuple[Commander, list[str]]:
    texts: list[str] = []
    params = px4_params(
        takeoff_alt_m=0.7,
        xy_speed_mps=0.15,
        z_speed_mps=0.15,
        yaw_rate_degps=15.0,
        offboard_loss_s=1.0,
        disarm_land_s=2.0,
        disarm_preflight_s=10.0,
        battery_low=0.15,
        battery_critical=0.07,
    )
    dyn = QballDynamics(
        DynamicsParams(0.3, 1.5, 0.0, 0.0, 2.0), np.random.default_rng(0), (1.0, 1.0, 0.0)
    )
    battery = Battery(0.004, 0.0004, 3, 2500.0)
    c = Commander(
        params,
        dyn,
        battery,
        FaultState(),
        (1.0, 1.0, 0.0),
        lambda sev, text: texts.append(text),
        offboard_loss_min_wall_s=0.0,
    )
    return c, texts


def _fly(c: Commander, t0: float, seconds: float) -> float:
    t = t0
    for _ in range(int(seconds / 0.02)):
        t += 0.02
        c.dyn.step(0.02, c.control_target(), c.limits, motors_on=c.armed)
        c.update(t, t)
    return t


def test_commander_answers_like_px4_and_repeats_are_accepted() -> None:
    c, texts = _commander()
    assert c.request_takeoff(None) == MAV_RESULT_TEMPORARILY_REJECTED  # disarmed
    for mode in (Px4Mode.POSCTL, Px4Mode.MANUAL, Px4Mode.MISSION):
        assert c.request_mode(mode, 0.0, 0.0) == MAV_RESULT_TEMPORARILY_REJECTED
    assert c.request_mode(Px4Mode.OFFBOARD, 0.0, 0.0) == MAV_RESULT_TEMPORARILY_REJECTED
    assert texts[-1] == "Switching to Offboard is currently not available"
    assert c.request_arm(0.0, 0.0) == c.request_arm(0.0, 0.0) == MAV_RESULT_ACCEPTED
    assert c.request_takeoff(None) == c.request_takeoff(None) == MAV_RESULT_ACCEPTED
    t = _fly(c, 0.0, 8.0)  # 0.7 m at 0.15 m/s
    assert c.mode is Px4Mode.HOLD and c.landed_state is LandedState.IN_AIR
    assert c.dyn.altitude_m == pytest.approx(0.7, abs=0.03)
    assert c.request_disarm(force=False) == MAV_RESULT_TEMPORARILY_REJECTED
    assert texts[-1] == "Disarming denied: not landed"
    assert c.request_land() == c.request_land() == MAV_RESULT_ACCEPTED
    assert c.landed_state is LandedState.LANDING
    t = _fly(c, t, 6.0)
    assert c.landed_state is LandedState.ON_GROUND and c.armed  # 2 s still to go
    _fly(c, t, 2.1)
    assert not c.armed and c.mode is Px4Mode.HOLD and "Disarmed by landing" in texts


def test_commander_disarms_two_seconds_after_a_land_request_on_the_ground() -> None:
    c, _ = _commander()
    assert c.request_arm(0.0, 0.0) == MAV_RESULT_ACCEPTED
    assert c.request_land() == MAV_RESULT_ACCEPTED
    t = _fly(c, 0.0, 1.9)
    assert c.armed
    _fly(c, t, 0.2)
    assert not c.armed


def test_commander_refuses_to_arm_in_offboard_without_signal() -> None:
    c, _ = _commander()
    c.on_setpoint(Target(position_ned=(1.0, 1.0, -0.5)), 0.0, 0.0)
    assert c.request_mode(Px4Mode.OFFBOARD, 0.5, 0.5) == MAV_RESULT_ACCEPTED
    assert c.request_arm(3.0, 3.0) == MAV_RESULT_TEMPORARILY_REJECTED  # signal 3 s old
    c.on_setpoint(Target(position_ned=(1.0, 1.0, -0.5)), 3.0, 3.0)
    assert c.request_arm(3.1, 3.1) == MAV_RESULT_ACCEPTED
