"""Each injected fault has its effect, as an unmodified mavsdk client sees it."""

from __future__ import annotations

import asyncio
import math
import socket
import time
from typing import Any

import pytest
from mavsdk.asyncio.plugins.action import ActionError
from mavsdk.asyncio.plugins.offboard import OffboardError, PositionNedYaw
from mavsdk.asyncio.plugins.telemetry import FlightMode
from pymavlink.dialects.v20 import development as mavlink

from sim.sitl import FaultSpec, SitlThread

K = 5.0  # speed factor of these tests


class TimeWorld:
    """concentration = x + 10 y + t (arena frame, t in s); wind (u, v) = (0.1, -0.05) m/s."""

    def concentration(self, x_m: float, y_m: float, t_s: float) -> float:
        return x_m + 10.0 * y_m + t_s

    def wind(self, x_m: float, y_m: float, t_s: float) -> tuple[float, float]:
        return (0.1, -0.05)


async def _count_positions(c: Any, seconds: float) -> int:
    n = 0

    async def count() -> None:
        nonlocal n
        async for _ in c.telemetry.subscribe_position_velocity_ned():
            n += 1

    task = asyncio.create_task(count())
    await asyncio.sleep(seconds)
    task.cancel()
    await asyncio.gather(task, return_exceptions=True)
    return n


class GroundStation:
    """A raw UDP peer on the stand-in's ground-station port: counts what arrives and what
    the sequence numbers say was sent (one message per datagram, this link's own counter),
    so the fraction delivered does not depend on how fast a busy machine sends."""

    def __init__(self, port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.sock.setblocking(False)
        self.parser = mavlink.MAVLink(None)
        self.parser.robust_parsing = True
        self.received = 0
        self.sent = 0  # by the sequence numbers, from the first message on
        self._last_seq: int | None = None

    def reset(self) -> None:
        self.received, self.sent, self._last_seq = 0, 0, None

    async def listen(self) -> None:
        loop = asyncio.get_running_loop()
        while True:
            data, _ = await loop.sock_recvfrom(self.sock, 4096)
            for msg in self.parser.parse_buffer(data) or []:
                if msg.get_type() == "BAD_DATA":
                    continue
                seq = msg.get_seq()
                if self._last_seq is not None:
                    self.received += 1
                    self.sent += (seq - self._last_seq) % 256 or 256
                self._last_seq = seq

    @property
    def delivered(self) -> float:
        return self.received / self.sent if self.sent else math.nan


def test_link_faults_loss_latency_and_cut(cfg: Any, make_opts: Any, sitl_env: Any) -> None:
    gcs_port = sitl_env.free_udp_port()

    async def main() -> dict[str, Any]:
        gcs = GroundStation(gcs_port)
        async with (
            sitl_env.running(cfg, make_opts(cfg, speed_factor=K, gcs_port=gcs_port)) as sitl,
            sitl_env.client(sitl.client_url) as c,
            asyncio.TaskGroup() as tg,
        ):
            listener = tg.create_task(gcs.listen())
            await c.wait_until(c.telemetry.health_all_ok, bool, 10.0)
            gcs.reset()
            clean = await _count_positions(c, 1.5)
            clean_delivered, clean_sent = gcs.delivered, gcs.sent
            sitl.inject("loss", percent=50.0)
            gcs.reset()
            lossy = await _count_positions(c, 1.5)
            lossy_delivered, lossy_sent = gcs.delivered, gcs.sent
            sitl.inject("loss", percent=0.0)
            sitl.inject("latency", ms=150.0)
            t0 = time.monotonic()
            await c.action.arm()
            arm_rtt = time.monotonic() - t0
            sitl.inject("latency", ms=0.0)
            sitl.inject("cut", duration_s=4.0 * K)  # 4 s of wall time
            lost = await c.wait_until(c.system.is_connected, lambda x: not x, 3.9)
            back = await c.wait_until(c.system.is_connected, bool, 4.0)
            listener.cancel()
        gcs.sock.close()
        return {
            "clean": clean, "lossy": lossy, "arm_rtt": arm_rtt, "lost": lost, "back": back,
            "clean_delivered": clean_delivered, "lossy_delivered": lossy_delivered,
            "clean_sent": clean_sent, "lossy_sent": lossy_sent,
        }  # fmt: skip

    r = asyncio.run(main())
    # 50 % loss drops half the datagrams, counted by their sequence numbers (at least 40
    # sent in each window, so the binomial spread is within the bounds)
    assert r["clean_sent"] >= 40 and r["lossy_sent"] >= 40, r
    assert r["clean_delivered"] > 0.95, r
    assert 0.3 < r["lossy_delivered"] < 0.7, r
    assert r["lossy"] < r["clean"], r  # and the mavsdk client sees fewer positions
    assert r["arm_rtt"] >= 0.3  # 150 ms each way
    assert r["lost"] is False and r["back"] is True


def _stamp_s(message: tuple[float, str, dict[str, Any]]) -> float:
    """The simulated time a recorded NAMED_VALUE_FLOAT or WIND_COV was sent at (s)."""
    _, name, fields = message
    if name == "NAMED_VALUE_FLOAT":
        return float(fields["time_boot_ms"]) / 1e3
    return float(fields["time_usec"]) / 1e6


def test_gas_and_wind_faults_and_the_arena_frame(cfg: Any, make_opts: Any, sitl_env: Any) -> None:
    # Arena x axis points east, (0, 0) at NED (2, -3): arena (1, 1) is NED (1, -2).
    cfg = cfg.with_overrides(
        arena={"x_axis_yaw_deg": 90.0, "origin_north_m": 2.0, "origin_east_m": -3.0}
    )
    # The NaN fault starts at sim 10 s: the recorder starts once health_all_ok holds, which
    # on a loaded machine can be several simulated seconds in (at 4 s it once was too late).
    opts = make_opts(cfg, speed_factor=K, faults=FaultSpec.parse("gas_nan=10:3"))

    async def main() -> dict[str, Any]:
        async with (
            sitl_env.running(cfg, opts, world=TimeWorld()) as sitl,
            sitl_env.client(sitl.client_url) as c,
        ):
            await c.wait_until(c.telemetry.health_all_ok, bool, 10.0)
            rec = sitl_env.Recorder(c, ["NAMED_VALUE_FLOAT", "WIND_COV"])
            await asyncio.sleep(3.0)  # 15 sim s more: clean, then NaN at sim 10..13 s
            windows = {}  # fault -> its span in simulated time (s)
            for fault in ("gas_stuck", "gas_dropout", "wind_missing"):
                t0_s = sitl.sim_time_s
                sitl.inject(fault, duration_s=0.8 * K)
                await asyncio.sleep(0.8)
                windows[fault] = (t0_s, t0_s + 0.8 * K)
            await asyncio.sleep(0.5)
            position = await c.position_ned()
            await rec.close()
            # A message belongs to a fault by its own time stamp, not by when it arrived: on
            # a busy machine one sent just before a fault can arrive after it started.
            phases = {
                fault: [m for m in rec.messages if t0_s + 0.2 < _stamp_s(m) < t1_s - 0.2]
                for fault, (t0_s, t1_s) in windows.items()
            }
            return {"rec": rec, "phases": phases, "position": position}

    r = asyncio.run(main())
    gas = r["rec"].of("NAMED_VALUE_FLOAT")
    assert all(g["name"] == cfg.sensors.mavlink.gas_name for g in gas)
    clean = [g for g in gas if g["time_boot_ms"] < 9500]
    assert len(clean) >= 10, f"only {len(clean)} gas messages before the NaN fault"
    # the reading is the world at the vehicle's arena position (1, 1) at simulated time t
    for g in clean:
        assert g["value"] == pytest.approx(11.0 + g["time_boot_ms"] / 1000.0, abs=0.02)
    span_s = (clean[-1]["time_boot_ms"] - clean[0]["time_boot_ms"]) / 1000.0
    assert (len(clean) - 1) / span_s == pytest.approx(opts.gas_rate_hz, rel=0.2)  # per sim. s
    nan_window = [g for g in gas if 10100 <= g["time_boot_ms"] < 12900]
    assert nan_window and all(g["value"] is None for g in nan_window)  # NaN -> JSON null
    stuck = [f["value"] for _, n, f in r["phases"]["gas_stuck"] if n == "NAMED_VALUE_FLOAT"]
    assert len(stuck) >= 3 and len(set(stuck)) == 1
    assert not [m for m in r["phases"]["gas_dropout"] if m[1] == "NAMED_VALUE_FLOAT"]
    assert [m for m in r["phases"]["gas_dropout"] if m[1] == "WIND_COV"]
    assert not [m for m in r["phases"]["wind_missing"] if m[1] == "WIND_COV"]
    # wind (u, v) = (0.1, -0.05) along arena (x = east, y = south) is N 0.05, E 0.1
    wind = r["rec"].of("WIND_COV")[-1]
    assert (wind["wind_x"], wind["wind_y"]) == pytest.approx((0.05, 0.1), abs=1e-6)
    north, east, _ = r["position"]
    assert (north, east) == pytest.approx((1.0, -2.0), abs=0.02)


def test_battery_faults_and_arm_rejection(cfg: Any, make_opts: Any, sitl_env: Any) -> None:
    async def main() -> dict[str, Any]:
        async with (
            sitl_env.running(cfg, make_opts(cfg, speed_factor=K)) as sitl,
            sitl_env.client(sitl.client_url) as c,
        ):
            t = c.telemetry
            await c.wait_until(t.health_all_ok, bool, 10.0)
            rec = sitl_env.Recorder(c, ["STATUSTEXT"])
            sitl.inject("reject_arm", n=1)
            with pytest.raises(ActionError) as refused:
                await c.action.arm()
            await c.action.arm()  # the next one goes through
            await c.action.disarm()
            full = (await t.battery()).remaining_percent
            sitl.inject("drain", factor=300.0)
            # BATTERY_STATUS is a 0.5 Hz (wall) stream: wait for the drained value to show,
            # rather than sleeping a fixed time that may fall between two messages.
            drained = (
                await c.wait_until(t.battery, lambda b: b.remaining_percent < full - 50.0, 6.0)
            ).remaining_percent
            sitl.inject("drain", factor=1.0)
            sitl.inject("battery_low")
            low = await c.wait_until(t.battery, lambda b: b.remaining_percent <= 15.0, 3.0)
            await asyncio.sleep(0.3)
            await rec.close()
            return {
                "refused": refused.value,
                "full": full,
                "drained": drained,
                "low": low.remaining_percent,
                "texts": [m["text"] for m in rec.of("STATUSTEXT")],
            }

    r = asyncio.run(main())
    assert "COMMAND_DENIED" in str(r["refused"])
    assert any(t.startswith("Arming denied") for t in r["texts"])
    # platform drain 0.0004/s x 300: more than half gone within a few simulated seconds
    assert r["full"] > 95.0 and r["drained"] < r["full"] - 50.0
    assert r["low"] <= 15.0
    assert any("Low battery" in t for t in r["texts"])


def test_flight_faults_offboard_rejection_glitch_and_pilot_takeover(
    cfg: Any, make_opts: Any, sitl_env: Any
) -> None:
    """Also runs the stand-in as SitlThread: its own thread and loop, as the app does."""
    opts = make_opts(
        cfg, speed_factor=K, vertical_speed_mps=0.3, position_noise_m=0.0, tracking_jitter_mps=0.0
    )

    async def fly(sitl: SitlThread, client: Any) -> dict[str, Any]:
        async with client(sitl.client_url) as c:
            t = c.telemetry
            await c.wait_until(t.health_all_ok, bool, 10.0)
            await c.action.arm()
            await c.take_off(10.0)
            n, e, d = await c.position_ned()
            sitl.inject("reject_offboard", n=1)
            await c.offboard.set_position_ned(PositionNedYaw(n, e, d, 0.0))
            with pytest.raises(OffboardError) as refused:
                await c.offboard.start()
            await c.offboard.set_position_ned(PositionNedYaw(n, e, d, 0.0))
            await c.offboard.start()
            await asyncio.sleep(0.5)
            true_before = sitl.vehicle_state()
            sitl.inject("glitch", north_m=0.3)
            jumped = await c.wait_until(c.position_ned, lambda p: p[0] - n > 0.2, 1.0)
            # the controller flies the estimate back to the target (0.3 m at 0.15 m/s: 2 s+)
            settled = await c.wait_until(c.position_ned, lambda p: abs(p[0] - n) < 0.02, 4.0)
            true_after = sitl.vehicle_state()
            await c.offboard.set_position_ned(PositionNedYaw(n + 0.3, e, d, 0.0))
            await c.wait_until(c.position_ned, lambda p: p[0] > n + 0.27, 5.0)
            sitl.inject("pilot_takeover", mode="POSCTL")
            posctl = await c.wait_until(t.flight_mode, lambda m: m == FlightMode.POSCTL, 2.0)
            await asyncio.sleep(1.0)  # setpoints keep coming; a pilot's choice stands
            mode_later, state = await t.flight_mode(), sitl.vehicle_state()
            await c.action.return_to_launch()  # fly home at this height, then land
            await c.wait_until(t.armed, lambda a: not a, 10.0)
            return {
                "refused": refused.value,
                "n": n,
                "e": e,
                "jumped": jumped,
                "settled": settled,
                "true_before": true_before,
                "true_after": true_after,
                "posctl": posctl,
                "mode_later": mode_later,
                "state": state,
                "home": await t.home(),
                "landed": await c.position_ned(),
            }

    with SitlThread(cfg, None, opts, world=TimeWorld()) as sitl:
        r = asyncio.run(fly(sitl, sitl_env.client))
    assert "COMMAND_DENIED" in str(r["refused"])
    assert r["jumped"][0] - r["n"] == pytest.approx(0.3, abs=0.06)  # the estimate jumps
    moved = r["true_after"].north_m - r["true_before"].north_m
    assert moved == pytest.approx(-0.3, abs=0.03)  # ... by moving the real vehicle
    assert r["mode_later"] == FlightMode.POSCTL
    assert r["state"].intended_mode == "POSCTL" and not r["state"].failsafe
    assert math.isfinite(r["state"].battery_remaining)
    # RTL brought it back over the start and landed it there
    north, east, down = r["landed"]
    assert (north, east) == pytest.approx((r["n"], r["e"]), abs=0.06)
    assert down > -0.03


def test_scheduled_glitch_low_battery_and_cut_happen_at_their_simulated_times(
    cfg: Any, make_opts: Any, sitl_env: Any
) -> None:
    spec = FaultSpec.parse("glitch=1.0:0.2:-0.1,low_battery=1.5,cut=2:100")
    opts = make_opts(cfg, speed_factor=K, faults=spec, position_noise_m=0.0)

    async def main() -> dict[str, Any]:
        async with sitl_env.running(cfg, opts) as sitl:
            link = sitl._links[0]
            await asyncio.sleep(0.9 / K)
            before, sent_before = sitl.vehicle_state(), link.tx_datagrams
            await asyncio.sleep(1.5 / K)  # to 2.4 s simulated
            after, sent_cut, dropped_cut = sitl.vehicle_state(), link.tx_datagrams, link.dropped
            await asyncio.sleep(0.5)
            return {
                "before": before,
                "after": after,
                "sent_before": sent_before,
                "sent_cut": sent_cut,
                "sent_end": link.tx_datagrams,
                "dropped_cut": dropped_cut,
                "dropped_end": link.dropped,
            }

    r = asyncio.run(main())
    before, after = r["before"], r["after"]
    assert before.sim_time_s < 1.0 and before.est_north_m == before.north_m
    assert 2.0 < after.sim_time_s < 3.0
    assert (after.est_north_m - after.north_m, after.est_east_m - after.east_m) == pytest.approx(
        (0.2, -0.1)
    )
    assert before.battery_remaining > 0.99 and after.battery_remaining < 0.15
    assert r["sent_cut"] > r["sent_before"]  # streaming until 2 s ...
    assert r["sent_end"] == r["sent_cut"]  # ... and nothing during the cut
    assert r["dropped_end"] > r["dropped_cut"] + 100


def test_a_battery_swap_is_a_full_pack_on_the_ground_and_refused_when_armed(
    cfg: Any, make_opts: Any, sitl_env: Any
) -> None:
    async def main() -> list[float]:
        async with sitl_env.running(cfg, make_opts(cfg, speed_factor=K)) as sitl:
            sitl.inject("battery_low")
            charges = [sitl.vehicle_state().battery_remaining]
            sitl.inject("battery_swap")
            charges.append(sitl.vehicle_state().battery_remaining)
            sim_s, wall_s = sitl.now()
            sitl.commander.request_arm(sim_s, wall_s)
            assert sitl.vehicle_state().armed
            with pytest.raises(ValueError, match="armed"):
                sitl.inject("battery_swap")
            return charges

    low, full = asyncio.run(main())
    assert low < cfg.sitl.battery_low_fraction and full == 1.0
