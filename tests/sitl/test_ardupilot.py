"""The ArduPilot flavour against what real ArduCopter 4.6.2 SITL did (shared/
REAL_AUTOPILOTS.md, "ArduPilot"), over real UDP: a raw pymavlink peer for the wire, an
unmodified mavsdk 4.1 client for the flight rules."""

from __future__ import annotations

import asyncio
import math
import time
from collections import defaultdict
from typing import Any

import pytest
from mavsdk.asyncio.plugins.action import ActionError
from mavsdk.asyncio.plugins.offboard import PositionNedYaw
from mavsdk.asyncio.plugins.telemetry import FlightMode, LandedState
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as apm

from companion.frames import arena_vector_to_ned

#: The SR0_* set with which real ArduCopter gave mavsdk health all true (REAL_AUTOPILOTS.md).
MEASURED_SR0 = {
    "RAW_SENS": 2,
    "EXT_STAT": 2,
    "RC_CHAN": 2,
    "POSITION": 10,
    "EXTRA1": 10,
    "EXTRA2": 10,
    "EXTRA3": 2,
}
ACM = {name: number for number, name in mavutil.mode_mapping_acm.items()}


class RawPeer(asyncio.DatagramProtocol):
    """A pymavlink peer on the client port: records what arrives, sends to the stand-in."""

    def __init__(self) -> None:
        self.mav = apm.MAVLink(None, srcSystem=255, srcComponent=190)
        self.mav.robust_parsing = True
        self.received: list[tuple[float, Any]] = []
        self.transport: asyncio.DatagramTransport | None = None
        self.autopilot: tuple[str, int] | None = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport  # type: ignore[assignment]

    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        self.autopilot = addr
        for msg in self.mav.parse_buffer(data) or []:
            self.received.append((time.monotonic(), msg))

    def send(self, msg: Any) -> None:
        assert self.transport is not None and self.autopilot is not None
        self.transport.sendto(msg.pack(self.mav), self.autopilot)

    def command(self, command: int, *params: float) -> None:
        p = [*params, *[0.0] * (7 - len(params))]
        self.send(apm.MAVLink_command_long_message(1, 1, command, 0, *p))

    def since(self, t0: float) -> dict[str, list[Any]]:
        out: dict[str, list[Any]] = defaultdict(list)
        for t, msg in self.received:
            if t >= t0:
                out[msg.get_type()].append(msg)
        return out


async def _raw_peer(client_port: int) -> tuple[RawPeer, asyncio.DatagramTransport]:
    loop = asyncio.get_running_loop()
    peer = RawPeer()
    transport, _ = await loop.create_datagram_endpoint(
        lambda: peer, local_addr=("127.0.0.1", client_port)
    )
    async with asyncio.timeout(5.0):
        while peer.autopilot is None:
            await asyncio.sleep(0.02)
    return peer, transport


async def _window(peer: RawPeer, seconds: float) -> dict[str, list[Any]]:
    t0 = time.monotonic()
    await asyncio.sleep(seconds)
    return peer.since(t0)


def _ardupilot(make_opts: Any, cfg: Any, **kw: Any) -> Any:
    kw.setdefault("vertical_speed_mps", 0.3)
    return make_opts(cfg, autopilot="ardupilot", **kw)


def test_heartbeat_and_modes_are_arducopters(cfg: Any, make_opts: Any, sitl_env: Any) -> None:
    """Real ArduCopter: MAV_AUTOPILOT_ARDUPILOTMEGA, QUADROTOR, custom_mode = the mode number
    (boots in STABILIZE); mavsdk saw "autopilot ARDUPILOT, MULTICOPTER", reported GUIDED as
    OFFBOARD and BRAKE (what offboard.stop() selects) as HOLD."""

    async def main() -> dict[str, Any]:
        opts = _ardupilot(make_opts, cfg, stream_rates_hz=MEASURED_SR0, speed_factor=2.0)
        async with sitl_env.running(cfg, opts) as sitl, sitl_env.client(sitl.client_url) as c:
            t = c.telemetry
            await c.wait_until(t.health_all_ok, bool, 10.0)
            boot = await t.flight_mode()
            await c.action.set_takeoff_altitude(0.5)
            await c.action.arm()
            await c.action.takeoff()
            takeoff = sitl.vehicle_state().mode
            await c.wait_until(c.position_ned, lambda p: p[2] < -0.45, 10.0)
            n, e, d = await c.position_ned()
            await c.offboard.set_position_ned(PositionNedYaw(n, e, d, 0.0))
            await c.offboard.start()
            guided = await c.wait_until(t.flight_mode, lambda m: m == FlightMode.OFFBOARD, 3.0)
            guided_mode = sitl.vehicle_state().mode
            await c.offboard.stop()
            hold = await c.wait_until(t.flight_mode, lambda m: m == FlightMode.HOLD, 3.0)
            return {
                "boot": boot,
                "takeoff": takeoff,
                "guided": (guided, guided_mode),
                "hold": (hold, sitl.vehicle_state().mode),
            }

    async def wire() -> list[Any]:
        client_port = sitl_env.free_udp_port()
        opts = _ardupilot(make_opts, cfg, client_port=client_port)
        async with sitl_env.running(cfg, opts):
            peer, transport = await _raw_peer(client_port)
            try:
                msgs = await _window(peer, 1.5)
                peer.command(176, 1, ACM["LAND"])  # DO_SET_MODE custom LAND (9)
                await asyncio.sleep(0.5)
                msgs2 = peer.since(time.monotonic() - 0.4)
            finally:
                transport.close()
        return [*msgs["HEARTBEAT"], *msgs2["HEARTBEAT"]]

    beats = asyncio.run(wire())
    assert {(b.type, b.autopilot) for b in beats} == {(2, 3)}  # QUADROTOR, ARDUPILOTMEGA
    assert beats[0].custom_mode == ACM["STABILIZE"] and beats[0].base_mode & 1
    assert beats[-1].custom_mode == ACM["LAND"]
    r = asyncio.run(main())
    assert r["boot"] == FlightMode.STABILIZED
    assert r["takeoff"] == "GUIDED"  # mavsdk's takeoff() selects GUIDED, then NAV_TAKEOFF
    assert r["guided"] == (FlightMode.OFFBOARD, "GUIDED")
    assert r["hold"] == (FlightMode.HOLD, "BRAKE")


def test_almost_no_telemetry_until_the_client_asks(cfg: Any, make_opts: Any, sitl_env: Any) -> None:
    """Real ArduCopter with SRn_* = 0 sent almost nothing: mavsdk's position stayed NaN and
    only the home position became ok. ArduPilot's rule: a message streams when its group's
    SRn_* is set (PARAM_SET or REQUEST_DATA_STREAM, which stores the rate in SRn_*) or when
    MAV_CMD_SET_MESSAGE_INTERVAL asks for it; WIND (#168) is in EXTRA3."""
    client_port = sitl_env.free_udp_port()

    async def main() -> dict[str, Any]:
        opts = _ardupilot(make_opts, cfg, client_port=client_port)
        async with sitl_env.running(cfg, opts) as sitl:
            peer, transport = await _raw_peer(client_port)
            try:
                quiet = await _window(peer, 2.0)
                # REQUEST_DATA_STREAM(POSITION = 6, 5 Hz, start)
                peer.send(apm.MAVLink_request_data_stream_message(1, 1, 6, 5, 1))
                await asyncio.sleep(0.3)
                position = await _window(peer, 2.0)
                t_params = time.monotonic()
                peer.send(apm.MAVLink_param_request_read_message(1, 1, b"SR0_POSITION", -1))
                peer.send(apm.MAVLink_param_set_message(1, 1, b"SR0_EXTRA3", 4.0, 4))
                peer.command(511, 30, 100_000)  # SET_MESSAGE_INTERVAL ATTITUDE 10 Hz
                await asyncio.sleep(0.5)
                extra3 = await _window(peer, 2.0)
                params = {p.param_id: p.param_value for p in peer.since(t_params)["PARAM_VALUE"]}
                peer.command(511, 33, -1)  # stop GLOBAL_POSITION_INT alone
                peer.send(apm.MAVLink_request_data_stream_message(1, 1, 12, 0, 0))  # EXTRA3 off
                await asyncio.sleep(0.5)
                after = await _window(peer, 1.5)
                wind_ned = sitl.feed.last_wind_ned
            finally:
                transport.close()
        return {
            "quiet": quiet,
            "position": position,
            "extra3": extra3,
            "params": params,
            "after": after,
            "wind": wind_ned,
        }

    r = asyncio.run(main())
    # NAMED_VALUE_FLOAT: the simulated gas sensor, not an autopilot stream
    assert set(r["quiet"]) <= {"HEARTBEAT", "STATUSTEXT", "GPS_GLOBAL_ORIGIN", "NAMED_VALUE_FLOAT"}
    assert 1 <= len(r["quiet"]["HEARTBEAT"]) <= 4
    pos = r["position"]
    assert 6 <= len(pos["GLOBAL_POSITION_INT"]) <= 14 and 6 <= len(pos["LOCAL_POSITION_NED"]) <= 14
    assert "SYS_STATUS" not in pos and "ATTITUDE" not in pos
    ex = r["extra3"]
    assert r["params"] == {"SR0_POSITION": 5.0, "SR0_EXTRA3": 4.0}  # cast, not bytewise
    assert 14 <= len(ex["ATTITUDE"]) <= 26  # its own interval, whatever EXTRA1 says
    assert 5 <= len(ex["WIND"]) <= 11 and 5 <= len(ex["SYSTEM_TIME"]) <= 11
    wind = ex["WIND"][-1]
    wn, we = arena_vector_to_ned(cfg.arena, 0.1, -0.05)  # LinearWorld's wind
    assert wind.speed == pytest.approx(math.hypot(wn, we), abs=1e-4)
    assert wind.direction == pytest.approx(math.degrees(math.atan2(-we, -wn)) % 360, abs=0.1)
    assert r["wind"] == pytest.approx((wn, we))
    af = r["after"]
    assert "GLOBAL_POSITION_INT" not in af and "WIND" not in af
    assert len(af["LOCAL_POSITION_NED"]) >= 5 and len(af["ATTITUDE"]) >= 10


def test_mavsdk_health_needs_the_stream_rates(cfg: Any, make_opts: Any, sitl_env: Any) -> None:
    """Real ArduCopter: with its default rates mavsdk's health never became all true (only
    the home position did) and position read NaN; with the measured SR0_* set it did."""

    async def health(rates: dict[str, float]) -> tuple[Any, Any, bool]:
        opts = _ardupilot(make_opts, cfg, stream_rates_hz=rates)
        async with sitl_env.running(cfg, opts) as sitl, sitl_env.client(sitl.client_url) as c:
            try:
                await c.wait_until(c.telemetry.health_all_ok, bool, 4.0)
                ok = True
            except TimeoutError:
                ok = False
            return await c.telemetry.health(), await c.position_ned(), ok

    h, pos, ok = asyncio.run(health({}))
    assert not ok and h.is_home_position_ok and not h.is_armable
    assert all(math.isnan(v) for v in pos)
    h, pos, ok = asyncio.run(health(MEASURED_SR0))
    assert ok and all(math.isfinite(v) for v in pos)


def test_guided_takeoff_setpoints_brake_land_and_disarm(
    cfg: Any, make_opts: Any, sitl_env: Any
) -> None:
    """Real ArduCopter under mavsdk: set_takeoff_altitude + takeoff() climbed to the height
    with the mode staying GUIDED; set_position_ned then reached its corners (< 0.2 m);
    offboard.stop() -> BRAKE; land() disarmed a few seconds later. After LAND, mavsdk's arm()
    selects BRAKE first, and ArduCopter does not arm in BRAKE (ModeBrake::allows_arming)."""
    k = 4.0

    async def main() -> dict[str, Any]:
        opts = _ardupilot(make_opts, cfg, stream_rates_hz=MEASURED_SR0, speed_factor=k)
        async with sitl_env.running(cfg, opts) as sitl, sitl_env.client(sitl.client_url) as c:
            t = c.telemetry
            await c.wait_until(t.health_all_ok, bool, 10.0)
            await c.action.set_takeoff_altitude(0.6)
            await c.action.arm()
            await c.action.takeoff()
            await c.wait_until(t.landed_state, lambda s: s == LandedState.IN_AIR, 10.0)
            async with asyncio.timeout(20.0):  # IN_AIR comes early in the climb: let it end
                while -(await c.position_ned())[2] < 0.56:
                    await asyncio.sleep(0.05)
            await asyncio.sleep(1.0)  # settled: a climb past the height would show now
            height = -(await c.position_ned())[2]
            mode_after_takeoff = sitl.vehicle_state().mode
            _, _, d = await c.position_ned()
            await c.offboard.set_position_ned(PositionNedYaw(*(await c.position_ned())[:2], d, 0))
            await c.offboard.start()
            corners = await c.fly_square(0.3, d, 0.15, 0.05, 20.0)
            await c.offboard.stop()
            braked = sitl.vehicle_state().mode
            at_stop = await c.position_ned()
            # BRAKE stops the vehicle where it is and holds it there. How far it moves
            # between stop() and the first sample after it depends on how busy the machine
            # is, so wait until it is at rest (two samples 0.25 s apart within 5 mm), then
            # ask that the rest lies near the stop and that it holds for 1 s.
            rest = at_stop
            async with asyncio.timeout(10.0):
                while True:
                    await asyncio.sleep(0.25)
                    now = await c.position_ned()
                    if math.dist(rest[:2], now[:2]) < 0.005:
                        break
                    rest = now
            stop_to_rest = math.dist(at_stop[:2], rest[:2])
            await asyncio.sleep(1.0)
            drift = math.dist(rest[:2], (await c.position_ned())[:2])
            await c.action.land()
            t_land = time.monotonic()
            await c.wait_until(t.armed, lambda a: not a, 20.0)
            land_to_disarm_sim_s = (time.monotonic() - t_land) * k
            after = sitl.vehicle_state()
            with pytest.raises(ActionError) as second_arm:
                await c.action.arm()
            texts = [text for _, _, text in sitl.statustexts]
            return {
                "height": height,
                "mode_after_takeoff": mode_after_takeoff,
                "corners": corners,
                "braked": braked,
                "stop_to_rest": stop_to_rest,
                "drift": drift,
                "land_to_disarm_sim_s": land_to_disarm_sim_s,
                "after": after,
                "second_arm": second_arm.value.result.name,
                "texts": texts,
            }

    r = asyncio.run(main())
    assert r["height"] == pytest.approx(0.6, abs=0.04) and r["mode_after_takeoff"] == "GUIDED"
    assert len(r["corners"]) == 4 and r["braked"] == "BRAKE"
    assert r["stop_to_rest"] < 0.1 and r["drift"] < 0.03, (r["stop_to_rest"], r["drift"])
    assert 1.0 < r["land_to_disarm_sim_s"] < 8.0  # real: about 5 s from 1 m
    assert r["after"].mode == "LAND" and r["after"].landed_state == "ON_GROUND"
    assert r["second_arm"] == "FAILED" and "Arm: Mode not armable" in r["texts"]


def test_a_climb_by_setpoint_from_the_ground_never_lifts_off_and_auto_disarms(
    cfg: Any, make_opts: Any, sitl_env: Any
) -> None:
    """Real ArduCopter: "a climb through offboard from the ground never lifts off and the
    vehicle auto-disarms after 10 s" (10.9 s in the app's run): DISARM_DELAY = 10."""
    k = 5.0

    async def main() -> dict[str, Any]:
        opts = _ardupilot(make_opts, cfg, stream_rates_hz=MEASURED_SR0, speed_factor=k)
        async with sitl_env.running(cfg, opts) as sitl, sitl_env.client(sitl.client_url) as c:
            t = c.telemetry
            await c.wait_until(t.health_all_ok, bool, 10.0)
            n, e, _ = await c.position_ned()
            await c.action.arm()
            armed_at = sitl.sim_time_s
            await c.offboard.set_position_ned(PositionNedYaw(n, e, -0.7, 0.0))
            await c.offboard.start()
            mode = sitl.vehicle_state().mode
            peak = 0.0
            async with asyncio.timeout(20.0):
                while sitl.vehicle_state().armed:
                    peak = max(peak, -sitl.vehicle_state().down_m)
                    await asyncio.sleep(0.05)
            return {"mode": mode, "peak": peak, "disarm_after_s": sitl.sim_time_s - armed_at}

    r = asyncio.run(main())
    assert r["mode"] == "GUIDED" and r["peak"] < 0.01
    assert 9.5 < r["disarm_after_s"] < 12.0


def test_nan_setpoint_is_rejected_counted_and_announced(
    cfg: Any, make_opts: Any, sitl_env: Any
) -> None:
    """Real ArduCopter SITL died of a NaN position setpoint (SIGFPE in GUIDED's
    set_destination). The stand-in refuses it, counts it and says so, so that a test can
    assert that the app never sends one; a finite setpoint after it still works."""
    client_port = sitl_env.free_udp_port()

    async def main() -> Any:
        opts = _ardupilot(make_opts, cfg, client_port=client_port)
        async with sitl_env.running(cfg, opts) as sitl:
            peer, transport = await _raw_peer(client_port)
            try:
                peer.command(176, 1, ACM["GUIDED"])
                await asyncio.sleep(0.2)
                nan = math.nan
                for x in (nan, 0.5):
                    peer.send(
                        apm.MAVLink_set_position_target_local_ned_message(
                            0, 1, 1, 1, 2552, x, 0.0, -0.5, 0, 0, 0, 0, 0, 0, 0.0, 0
                        )
                    )
                await asyncio.sleep(0.3)
                texts = [m.text for m in peer.since(0.0)["STATUSTEXT"]]
                return sitl.vehicle_state(), texts, sitl.commander.last_setpoint
            finally:
                transport.close()

    state, texts, last = asyncio.run(main())
    assert state.nan_setpoints == 1 and state.mode == "GUIDED"
    assert any("NaN setpoint" in text for text in texts)
    assert last is not None and last.target.position_ned == (0.5, 0.0, -0.5)


def test_cold_start_no_position_and_no_guided_arming_until_the_estimator_is_ready(
    cfg: Any, make_opts: Any, sitl_env: Any
) -> None:
    """Real ArduCopter SITL: armable after about 42 s (EKF using GPS); arming too early gave
    ActionError FAILED with a STATUSTEXT "Arm: ..."; arming could succeed before a takeoff
    was possible. ``cold_start_s`` scales that down (here 12 s at 4x)."""
    k = 4.0

    async def main() -> dict[str, Any]:
        opts = _ardupilot(
            make_opts, cfg, stream_rates_hz=MEASURED_SR0, speed_factor=k, cold_start_s=12.0
        )
        async with sitl_env.running(cfg, opts) as sitl, sitl_env.client(sitl.client_url) as c:
            t = c.telemetry
            with pytest.raises(ActionError) as early:
                await c.action.arm()
            early_text = sitl.statustexts[-1][2]
            early_pos = await c.position_ned()
            await c.wait_until(t.health, lambda h: h.is_armable, 10.0)
            armable_at = sitl.sim_time_s
            global_ok_then = (await t.health()).is_global_position_ok
            await c.wait_until(t.health_all_ok, bool, 10.0)
            ready_at = sitl.sim_time_s
            return {
                "early": early.value.result.name,
                "early_text": early_text,
                "early_pos": early_pos,
                "armable_at": armable_at,
                "global_ok_then": global_ok_then,
                "ready_at": ready_at,
            }

    r = asyncio.run(main())
    assert r["early"] == "FAILED" and r["early_text"].startswith("Arm: ")
    assert all(math.isnan(v) for v in r["early_pos"])
    assert 8.0 < r["armable_at"] < r["ready_at"] and not r["global_ok_then"]
    assert 12.0 <= r["ready_at"] < 12.0 + 3 * k  # mavsdk's health moves with the 1 Hz beat
