"""PX4's offboard rules: setpoint loss -> POSCTL failsafe and back; disarm refused in air."""

from __future__ import annotations

import asyncio
from typing import Any

import pytest
from mavsdk.asyncio.plugins.action import ActionError
from mavsdk.asyncio.plugins.offboard import OffboardError, PositionNedYaw
from mavsdk.asyncio.plugins.telemetry import FlightMode

PREARM_CHECK = 0x10000000
POSCTL_CUSTOM_MODE = 3 << 16
OFFBOARD_CUSTOM_MODE = 6 << 16


@pytest.mark.parametrize("speed_factor", [1.0, 5.0])
def test_setpoint_loss_falls_back_to_posctl_like_px4_and_returns_to_offboard(
    cfg: Any, make_opts: Any, sitl_env: Any, speed_factor: float
) -> None:
    gap_sim_s = 2.0 if speed_factor == 1.0 else 3.0

    async def main() -> dict[str, Any]:
        opts = make_opts(cfg, speed_factor=speed_factor, vertical_speed_mps=0.3)
        async with sitl_env.running(cfg, opts) as sitl, sitl_env.client(sitl.client_url) as c:
            await c.hover_in_offboard(speed_factor)
            rec = sitl_env.Recorder(c, ["HEARTBEAT", "SYS_STATUS", "STATUSTEXT"])
            await asyncio.sleep(0.3)
            sitl.inject("drop_setpoints", duration_s=gap_sim_s)
            await asyncio.sleep(gap_sim_s / speed_factor + 1.5)
            active_after = await c.offboard.is_active()
            mode_after = await c.telemetry.flight_mode()
            in_air = await c.telemetry.in_air()
            with pytest.raises(ActionError) as refused:
                await c.action.disarm()
            state = sitl.vehicle_state()
            await rec.close()
            return {
                "rec": rec,
                "active": active_after,
                "mode": mode_after,
                "in_air": in_air,
                "refused": refused.value,
                "state": state,
            }

    r = asyncio.run(main())
    beats = r["rec"].of("HEARTBEAT")
    modes = [(b["base_mode"], b["custom_mode"], b["system_status"]) for b in beats]
    assert (209, POSCTL_CUSTOM_MODE, 5) in modes  # armed | manual input | stabilize | custom
    first_fallback = modes.index((209, POSCTL_CUSTOM_MODE, 5))
    assert (145, OFFBOARD_CUSTOM_MODE, 4) in modes[first_fallback:]  # back by itself
    health = [s["onboard_control_sensors_health"] for s in r["rec"].of("SYS_STATUS")]
    assert any(not h & PREARM_CHECK for h in health)
    assert health[-1] & PREARM_CHECK
    texts = [s["text"] for s in r["rec"].of("STATUSTEXT")]
    assert any("Failsafe" in t for t in texts)
    assert r["active"] and r["mode"] == FlightMode.OFFBOARD and r["in_air"]
    assert "COMMAND_DENIED" in str(r["refused"])
    assert r["state"].armed


def test_offboard_start_is_refused_when_no_setpoint_reached_the_autopilot(
    cfg: Any, make_opts: Any, sitl_env: Any
) -> None:
    async def main() -> tuple[Any, Any]:
        async with (
            sitl_env.running(cfg, make_opts(cfg, speed_factor=5.0)) as sitl,
            sitl_env.client(sitl.client_url) as c,
        ):
            await c.wait_until(c.telemetry.health_all_ok, bool, 10.0)
            await c.action.arm()
            sitl.inject("drop_setpoints", duration_s=1e6)
            await c.offboard.set_position_ned(PositionNedYaw(1.0, 1.0, -0.5, 0.0))
            await asyncio.sleep(0.2)
            with pytest.raises(OffboardError) as err:
                await c.offboard.start()
            return err.value, sitl.vehicle_state()

    err, state = asyncio.run(main())
    assert "COMMAND_DENIED" in str(err)
    assert state.mode == "HOLD"


@pytest.mark.parametrize(
    ("action", "mode", "ends_on_ground"), [(4, "LAND", True), (5, "HOLD", False)]
)
def test_offboard_loss_switches_to_the_mode_com_obl_rc_act_names(
    cfg: Any, make_opts: Any, sitl_env: Any, action: int, mode: str, ends_on_ground: bool
) -> None:
    """The companion gone for good (no setpoint ever again): PX4's offboard-loss failsafe
    flies the vehicle per COM_OBL_RC_ACT; 4 lands it and auto-disarm follows."""
    k = 5.0

    async def main() -> Any:
        opts = make_opts(
            cfg, speed_factor=k, vertical_speed_mps=0.3, params=(("COM_OBL_RC_ACT", action),)
        )
        async with sitl_env.running(cfg, opts) as sitl, sitl_env.client(sitl.client_url) as c:
            await c.hover_in_offboard(k)
            sitl.inject("drop_setpoints")  # for good
            await c.wait_until(c.telemetry.flight_mode, lambda m: m.name != "OFFBOARD", 5.0)
            texts = sitl_env.Recorder(c, ["STATUSTEXT"])
            if ends_on_ground:
                await c.wait_until(c.telemetry.armed, lambda armed: not armed, 20.0)
            else:
                await asyncio.sleep(2.0)
            await texts.close()
            return sitl.vehicle_state(), await c.telemetry.flight_mode()

    state, seen_mode = asyncio.run(main())
    assert state.failsafe is not ends_on_ground  # a landing's disarm ends the failsafe
    if ends_on_ground:
        assert state.landed_state == "ON_GROUND" and not state.armed
    else:
        assert state.mode == mode and seen_mode == FlightMode.HOLD
        assert state.armed and state.landed_state == "IN_AIR"
        assert state.intended_mode == "OFFBOARD"  # PX4 keeps the user's intention


def test_a_parameter_option_outside_its_range_or_unknown_is_refused(cfg: Any) -> None:
    from sim.sitl import SitlAutopilot, SitlOptions

    for params, words in (
        ((("COM_OBL_RC_ACT", 7),), "outside 0..5"),
        ((("COM_OBL_RC_ACT", 2.5),), "integer"),
        ((("NO_SUCH_PARAM", 1),), "unknown parameter 'NO_SUCH_PARAM'"),
    ):
        with pytest.raises(ValueError, match=words):
            SitlAutopilot(cfg, opts=SitlOptions(params=params))
