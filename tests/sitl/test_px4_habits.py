"""The PX4 flavour's options against what real PX4 SIH did (shared/REAL_AUTOPILOTS.md,
"PX4"), flown by an unmodified mavsdk 4.1 client over real UDP."""

from __future__ import annotations

import asyncio
import math
from typing import Any

import numpy as np
import pytest
from mavsdk.asyncio.plugins.action import ActionError
from mavsdk.asyncio.plugins.offboard import PositionNedYaw
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import FlightMode, LandedState


async def _offboard_flight_landed_from_offboard(c: Any, k: float) -> None:
    """What the app does: takeoff, offboard, then land() straight from OFFBOARD."""
    t = c.telemetry
    await c.hover_in_offboard(k)
    await c.action.land()
    await c.wait_until(t.landed_state, lambda s: s == LandedState.ON_GROUND, 10.0 / k + 5.0)
    await c.wait_until(t.armed, lambda a: not a, 4.0 / k + 3.0)


@pytest.mark.parametrize("sticky", [True, False])
def test_after_landing_from_offboard_px4_is_in_offboard_and_not_armable_until_hold(
    cfg: Any, make_opts: Any, sitl_env: Any, sticky: bool
) -> None:
    """Real PX4: "After the app lands, PX4 keeps OFFBOARD as its intended mode and is not
    armable: a second companion fly ... fails ('not healthy: armable') until PX4 is put in
    HOLD" (UserModeIntention: on disarm PX4 returns to the last user mode that does not
    prevent arming). The second mission is a second client (the first one's setpoint stream
    ended with it). ``sticky_offboard=False`` gives the old stand-in (HOLD after landing)."""
    k = 5.0

    async def main() -> dict[str, Any]:
        opts = make_opts(cfg, speed_factor=k, vertical_speed_mps=0.3, sticky_offboard=sticky)
        async with sitl_env.running(cfg, opts) as sitl:
            async with sitl_env.client(sitl.client_url) as first:
                await _offboard_flight_landed_from_offboard(first, k)
            return await second_mission(sitl)

    async def second_mission(sitl: Any) -> dict[str, Any]:
        async with sitl_env.client(sitl.client_url) as c:
            await c.wait_until(c.telemetry.health, lambda h: h.is_home_position_ok, 5.0)
            await asyncio.sleep(1.2)  # a heartbeat and SYS_STATUS from now
            out: dict[str, Any] = {
                "mode": await c.telemetry.flight_mode(),
                "armable": (await c.telemetry.health()).is_armable,
            }
            try:
                await c.action.arm()
                out["arm"] = "ok"
                await c.action.disarm()
            except ActionError as exc:
                out["arm"] = exc.result.name
            await c.action.hold()
            await c.wait_until(c.telemetry.health, lambda h: h.is_armable, 3.0)
            await c.action.arm()
            out["armed_after_hold"] = await c.wait_until(c.telemetry.armed, bool, 3.0)
            return out

    r = asyncio.run(main())
    if sticky:
        assert r["mode"] == FlightMode.OFFBOARD and not r["armable"]
        assert r["arm"] == "COMMAND_DENIED"
    else:
        assert r["mode"] == FlightMode.HOLD and r["armable"] and r["arm"] == "ok"
    assert r["armed_after_hold"]


def test_height_bias_moves_local_z_on_the_ground_and_not_the_relative_altitude(
    cfg: Any, make_opts: Any, sitl_env: Any
) -> None:
    """Real PX4 SIH (GPS/baro height): local NED z on the ground was between -0.6 and +0.76 m
    from boot to boot, so a mission flown on local z flew at 5.6 cm true height; the
    relative altitude (above home) stayed right, and so did PX4's own takeoff height."""
    k = 5.0

    async def main() -> dict[str, Any]:
        opts = make_opts(cfg, speed_factor=k, vertical_speed_mps=0.3, height_bias_m=-0.35)
        async with sitl_env.running(cfg, opts) as sitl, sitl_env.client(sitl.client_url) as c:
            t = c.telemetry
            await c.wait_until(t.health_all_ok, bool, 10.0)
            ground_z = (await c.position_ned())[2]
            ground_rel = (await t.position()).relative_altitude_m
            await c.action.set_takeoff_altitude(0.5)
            await c.action.arm()
            await c.take_off(10.0 / k + 5.0)
            await asyncio.sleep(0.5)
            return {
                "ground_z": ground_z,
                "ground_rel": ground_rel,
                "air_z": (await c.position_ned())[2],
                "air_rel": (await t.position()).relative_altitude_m,
                "true_height": -sitl.vehicle_state().down_m,
            }

    r = asyncio.run(main())
    assert r["ground_z"] == pytest.approx(-0.35, abs=0.02)
    assert r["ground_rel"] == pytest.approx(0.0, abs=0.02)
    assert r["true_height"] == pytest.approx(0.5, abs=0.04)
    assert r["air_rel"] == pytest.approx(0.5, abs=0.04)
    assert r["air_z"] == pytest.approx(-0.85, abs=0.04)  # 0.5 m up from a -0.35 m ground


def test_gps_grade_error_wanders_half_a_metre_and_eph_says_so(
    cfg: Any, make_opts: Any, sitl_env: Any
) -> None:
    """Real PX4 SIH's simulated GPS: position errors of 0.3-0.8 m (no mission held the
    2 m arena's fence). ``gps_error_m`` = 0.4 per axis: the error wanders slowly (an EKF
    error, not white noise), and GPS_RAW_INT h_acc / ESTIMATOR_STATUS pos_horiz_accuracy
    report it (sqrt(2) x 0.4 = 0.57 m)."""
    k = 10.0

    async def main() -> dict[str, Any]:
        opts = make_opts(cfg, speed_factor=k, positioning="gps", gps_error_m=0.4)
        async with sitl_env.running(cfg, opts) as sitl, sitl_env.client(sitl.client_url) as c:
            rec = sitl_env.Recorder(c, ["GPS_RAW_INT", "ESTIMATOR_STATUS"])
            errors = []
            for _ in range(120):  # 120 samples, 1 simulated s apart
                s = sitl.vehicle_state()
                errors.append((s.est_north_m - s.north_m, s.est_east_m - s.east_m))
                await asyncio.sleep(1.0 / k)
            await rec.close()
            raw = await c.telemetry.raw_gps()
            return {"errors": np.array(errors), "rec": rec, "raw": raw}

    r = asyncio.run(main())
    radial = np.hypot(r["errors"][:, 0], r["errors"][:, 1])
    assert 0.2 < float(np.median(radial)) < 0.9
    steps = np.hypot(*np.diff(r["errors"], axis=0).T)
    assert float(np.median(steps)) < 0.25 * float(np.median(radial))  # slow, not white
    gps = r["rec"].of("GPS_RAW_INT")[-1]
    est = r["rec"].of("ESTIMATOR_STATUS")[-1]
    assert gps["h_acc"] == pytest.approx(566, abs=2) and gps["fix_type"] == 3
    assert est["pos_horiz_accuracy"] == pytest.approx(0.566, abs=0.002)
    assert r["raw"].horizontal_uncertainty_m == pytest.approx(0.566, abs=0.002)


def test_mpc_xy_vel_max_caps_the_true_horizontal_speed(
    cfg: Any, make_opts: Any, sitl_env: Any
) -> None:
    """Real PX4 flew up to 0.47 m/s against the app's 0.15 m/s because MPC_XY_VEL_MAX was
    PX4's 12 m/s. With ``xy_speed_max_mps=12`` the stand-in does the same on a 1 m diagonal
    step, and once the client sets MPC_XY_VEL_MAX = 0.15 that caps the true speed (the
    horizontal norm, as PX4's limit is)."""
    k = 5.0

    async def peak_speed(set_param: bool) -> float:
        opts = make_opts(
            cfg,
            speed_factor=k,
            vertical_speed_mps=0.3,
            xy_speed_max_mps=12.0,
            tracking_jitter_mps=0.0,
        )
        async with sitl_env.running(cfg, opts) as sitl, sitl_env.client(sitl.client_url) as c:
            if set_param:
                await ParamAsync(c.system).set_param_float("MPC_XY_VEL_MAX", 0.15)
            await c.wait_until(c.telemetry.health_all_ok, bool, 10.0)
            await c.action.set_takeoff_altitude(0.4)
            await c.action.arm()
            await c.take_off(10.0 / k + 5.0)
            n, e, d = await c.position_ned()
            await c.offboard.set_position_ned(PositionNedYaw(n + 0.7, e + 0.7, d, 0.0))
            await c.offboard.start()
            peak = 0.0
            for _ in range(int(8.0 * 20 / k)):  # 8 simulated seconds
                vn, ve = (float(v) for v in sitl.dyn.velocity[:2])
                peak = max(peak, math.hypot(vn, ve))
                await asyncio.sleep(0.05)
            return peak

    assert asyncio.run(peak_speed(False)) > 0.5
    assert asyncio.run(peak_speed(True)) == pytest.approx(0.15, abs=0.005)


def test_indoors_px4_accuracy_is_the_estimators_and_never_the_gps_receivers(
    cfg: Any, make_opts: Any, sitl_env: Any
) -> None:
    """Real PX4 SIH with the indoor feed: GPS_RAW_INT kept a 3D fix of eph 0.9 m at 8 Hz
    while ESTIMATOR_STATUS (1 Hz) gave the feed's accuracy; a second ``companion fly`` read
    the receiver's first and refused the arena (0.90 m, GPS_RAW_INT.eph). The app's adapter,
    over real mavsdk, must take the estimator's only, from the first message on."""
    from companion.vehicle.mavsdk_vehicle import MavsdkVehicle

    async def main() -> tuple[set[str], float]:
        opts = make_opts(cfg, receiver_eph_m=0.9)
        async with sitl_env.running(cfg, opts) as sitl:
            vehicle_cfg = cfg.vehicle.model_copy(update={"connection_url": sitl.client_url})
            async with MavsdkVehicle(vehicle_cfg, cfg.arena) as vehicle:
                await vehicle.connect()
                sources: set[str] = set()
                async with asyncio.TaskGroup() as tg:
                    telemetry = tg.create_task(vehicle.run_telemetry())
                    async with asyncio.timeout(30.0):
                        # 2 s of ESTIMATOR_STATUS and 16 of GPS_RAW_INT once both arrive
                        while not {"GLOBAL_POSITION_INT", "LOCAL_POSITION_NED"} <= set(
                            vehicle.state.seen
                        ) or not math.isfinite(vehicle.state.h_accuracy_m):
                            sources.add(vehicle.state.h_accuracy_source)
                            await asyncio.sleep(0.01)
                        for _ in range(200):
                            sources.add(vehicle.state.h_accuracy_source)
                            await asyncio.sleep(0.01)
                    telemetry.cancel()
                return sources, vehicle.state.h_accuracy_m

    sources, accuracy_m = asyncio.run(main())
    assert sources <= {"none", "ESTIMATOR_STATUS.pos_horiz_accuracy"}
    assert accuracy_m == pytest.approx(0.02)  # the vision feed's, not the receiver's 0.9 m
