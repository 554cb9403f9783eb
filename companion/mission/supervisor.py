"""The failsafe supervisor: every tick of every phase, decide whether the flight goes on.

``check()`` runs the companion-side failsafes in order and either returns (fly on,
perhaps paused) or raises ``EndMission`` with how the flight ends. Each decision is
reported through ``report(name, action, **detail)``, which the runner logs as a
``failsafe`` record. The order matters: with no telemetry nothing else can be judged;
while a pilot flies, nothing is commanded.

- link: no telemetry for ``telemetry_loss_s`` (wall clock) → pause; back within
  ``telemetry_resume_timeout_s`` → resume (OFFBOARD again) or land per
  ``telemetry_loss_action``; not back → land;
- mode: the autopilot left OFFBOARD (a pilot, or its own failsafe) → stop commanding;
  a mode change right after a short link gap is PX4's setpoint-loss fallback and is
  flown through; with ``resume_after_pilot`` go on once the pilot hands back (HOLD);
- battery at or below the reserve → finish and land; its charge unknown (NaN: not
  reported, or MAVLink's -1) → hold like a stale sensor; known again → go on; unknown for
  ``sensor_timeout_s`` → finish and land (an unknown charge must not pass as a full one);
- geofence: more than ``geofence_tolerance_m`` outside → fly back inside; go on only once
  back inside by ``arena.geofence_margin_m``; still outside after ``outside_fence_hold_s``
  → land;
- vertical fence: the height above take-off more than ``height_tolerance_m`` from
  ``arena.altitude_m`` → hold (the setpoint is at mission height); go on once back within
  half the tolerance, or within it for a second; out for ``outside_fence_hold_s`` → land;
- gas sensor stale or NaN → hold; fresh again → go on; stale for ``sensor_timeout_s`` →
  finish and land.
"""

from __future__ import annotations

import math
import time
from collections.abc import Awaitable, Callable
from typing import Any, Protocol

from companion.config import Config
from companion.mission.clock import MissionClock
from companion.mission.control import Control
from companion.mission.failsafes import (
    Edge,
    FailsafeFence,
    HeightFence,
    Watch,
    below_reserve,
)
from companion.mission.phases import EndAction, Ending, EndMission, Status
from companion.sensors.base import GasSensor
from companion.vehicle.base import Vehicle
from companion.vehicle.state import HOLD, OFFBOARD

LINK_GAP_S = 0.5  # wall: telemetry this late counts as a link gap (mode changes it explains)


class Report(Protocol):
    def __call__(self, name: str, action: str, **detail: Any) -> None: ...


class FailsafeSupervisor:
    def __init__(
        self,
        cfg: Config,
        vehicle: Vehicle,
        clock: MissionClock,
        control: Control,
        report: Report,
        engage_offboard: Callable[[], Awaitable[None]],
    ) -> None:
        fs = cfg.failsafe
        self.cfg = cfg
        self.vehicle = vehicle
        self.clock = clock
        self.control = control
        self.report = report
        self._engage_offboard = engage_offboard
        self.fence = FailsafeFence.from_config(cfg.arena, fs.geofence_tolerance_m)
        self.link_watch = Watch("link", fs.telemetry_resume_timeout_s)
        self.sensor_watch = Watch("sensor", fs.sensor_timeout_s)
        self.fence_watch = Watch("geofence", fs.outside_fence_hold_s)
        self.height_watch = Watch("height", fs.outside_fence_hold_s)
        self.height_fence = HeightFence(cfg.arena.altitude_m, fs.height_tolerance_m)
        self._returning = False  # back within the tolerance, not yet inside by the margin
        self.battery_watch = Watch("battery", fs.sensor_timeout_s)
        self.gas: GasSensor | None = None  # set once the sensors run
        self._last_gap_wall_s = -math.inf  # last time telemetry paused for > LINK_GAP_S
        self._pilot_since_wall_s = 0.0

    async def check(self) -> None:
        """Run every failsafe once; raises ``EndMission`` when the flight must end."""
        wall = time.monotonic()
        now = self.clock.now_s()
        if not await self._link(wall, now):
            return  # no telemetry: nothing else can be judged
        if not await self._mode(wall):
            return  # hands off while the pilot flies
        self._battery(now)
        await self._geofence(now)
        await self._height(now)
        self._sensor(now)

    async def _link(self, wall: float, now: float) -> bool:
        """False while the link is down."""
        fs = self.cfg.failsafe
        c = self.control
        age_s = self.vehicle.link_age_s()
        link_bad = (not self.vehicle.state.connected) or age_s > fs.telemetry_loss_s
        edge = self.link_watch.update(link_bad, wall)
        if edge is Edge.ENTERED:
            c.paused.add("link")
            self.report("link", "pause", age_s=age_s)
        elif edge is Edge.EXPIRED:
            self.report("link", "land", down_s=self.link_watch.bad_for_s(wall))
            raise EndMission(Ending(Status.ABORTED, "link_lost", EndAction.LAND))
        elif edge is Edge.CLEARED:
            c.paused.discard("link")
            if fs.telemetry_loss_action == "land":
                self.report("link", "land")
                raise EndMission(Ending(Status.ABORTED, "link_lost", EndAction.LAND))
            self.report("link", "resume", mode=self.vehicle.state.flight_mode)
            # Mission time jumped over the gap: give the sensors one staleness period.
            c.sensor_grace_until_s = now + self.cfg.sensors.stale_after_s
            if c.offboard_engaged and "pilot" not in c.paused:
                await self._engage_offboard()
        if link_bad:
            return False
        if age_s > LINK_GAP_S:
            self._last_gap_wall_s = wall
        return True

    async def _mode(self, wall: float) -> bool:
        """False while a pilot has the vehicle (never fight the pilot)."""
        fs = self.cfg.failsafe
        c = self.control
        mode = self.vehicle.state.flight_mode
        if c.offboard_engaged:
            if mode == OFFBOARD:
                c.mode_confirmed = True
            elif c.mode_confirmed or wall - c.engaged_wall_s > fs.mode_grace_s:
                c.offboard_engaged = False
                if wall - self._last_gap_wall_s < fs.mode_grace_s:
                    # A link gap shorter than telemetry_loss_s starved the autopilot of
                    # setpoints and it fell back (PX4: POSCTL); it was not a pilot, so fly
                    # on: a fresh setpoint and OFFBOARD again.
                    self.report("link", "reenter_offboard", mode=mode)
                    await self._engage_offboard()
                elif fs.resume_after_pilot:
                    c.paused.add("pilot")
                    self._pilot_since_wall_s = wall
                    self.report("mode", "stop_commanding_wait", mode=mode)
                else:
                    self.report("mode", "stop_commanding", mode=mode)
                    raise EndMission(Ending(Status.ABORTED, "left_offboard", EndAction.NONE))
        elif "pilot" in c.paused:
            if mode in (HOLD, OFFBOARD):
                c.paused.discard("pilot")
                self.report("mode", "resume", mode=mode)
                await self._engage_offboard()
            elif wall - self._pilot_since_wall_s > fs.pilot_resume_timeout_s:
                self.report("mode", "give_up", mode=mode)
                raise EndMission(Ending(Status.ABORTED, "left_offboard", EndAction.NONE))
        return "pilot" not in c.paused

    def _battery(self, now: float) -> None:
        charge = self.vehicle.state.battery_remaining
        reserve = self.cfg.battery.reserve
        if self.control.airborne:
            self._battery_known(math.isfinite(charge), now)
        if self.control.airborne and below_reserve(charge, reserve):
            self.report("battery", "finish_and_land", battery=charge, reserve=reserve)
            raise EndMission(Ending(Status.ABORTED, "low_battery", EndAction.LAND))

    def _battery_known(self, known: bool, now: float) -> None:
        """An unknown charge is a sensor gone quiet: hold, then finish and land."""
        c = self.control
        edge = self.battery_watch.update(not known, now)
        if edge is Edge.ENTERED:
            c.paused.add("battery")
            self.report("battery", "unknown_hold", timeout_s=self.battery_watch.timeout_s)
        elif edge is Edge.CLEARED:
            c.paused.discard("battery")
            self.report("battery", "resume", battery=self.vehicle.state.battery_remaining)
        elif edge is Edge.EXPIRED:
            self.report("battery", "finish_and_land", unknown_s=self.battery_watch.bad_for_s(now))
            raise EndMission(Ending(Status.ABORTED, "battery_unknown", EndAction.LAND))

    async def _geofence(self, now: float) -> None:
        s = self.vehicle.state
        c = self.control
        if not (c.airborne and s.has_position):
            return
        edge = self.fence_watch.update(self.fence.outside(s.x_m, s.y_m), now)
        if edge is Edge.ENTERED:
            c.paused.add("geofence")
            self._returning = False
            x, y = self.fence.return_point(s.x_m, s.y_m)
            self.report(
                "geofence",
                "return_inside",
                x=s.x_m,
                y=s.y_m,
                distance_m=self.fence.distance_outside_m(s.x_m, s.y_m),
                target_x=x,
                target_y=y,
            )
            c.carrot = (x, y)
            if c.offboard_engaged:
                await self.vehicle.set_setpoint(x, y, self.cfg.arena.altitude_m)
        elif edge is Edge.CLEARED:
            self._returning = True  # within the tolerance again: on the way back in
        elif edge is Edge.EXPIRED:
            self.report("geofence", "land", x=s.x_m, y=s.y_m)
            raise EndMission(Ending(Status.ABORTED, "geofence", EndAction.LAND))
        if self._returning and self.fence.inside_by_margin(s.x_m, s.y_m):
            self._returning = False
            c.paused.discard("geofence")
            self.report("geofence", "resume", x=s.x_m, y=s.y_m)

    async def _height(self, now: float) -> None:
        s = self.vehicle.state
        c = self.control
        if not (c.airborne and c.watch_height):
            return
        fence = self.height_fence
        edge = self.height_watch.update(fence.off(s.height_m), now)
        if edge is Edge.ENTERED and "height" not in c.paused:
            c.paused.add("height")
            self.report("height", "return_to_height", height_m=s.height_m, target_m=fence.target_m)
            if c.offboard_engaged:
                await self.vehicle.set_setpoint(*c.carrot, fence.target_m)
        elif edge is Edge.EXPIRED:
            self.report("height", "land", height_m=s.height_m, target_m=fence.target_m)
            raise EndMission(Ending(Status.ABORTED, "height_fence", EndAction.LAND))
        if "height" in c.paused and fence.back(s.height_m, now):
            c.paused.discard("height")
            self.report("height", "resume", height_m=s.height_m)

    def _sensor(self, now: float) -> None:
        c = self.control
        if not c.watch_sensors or self.gas is None or now < c.sensor_grace_until_s:
            return
        stale_after_s = self.cfg.sensors.stale_after_s
        fresh = self.gas.latest(now, stale_after_s) is not None
        edge = self.sensor_watch.update(not fresh, now)
        if edge is Edge.ENTERED:
            c.paused.add("sensor")
            self.report("sensor", "hold", stale_after_s=stale_after_s)
        elif edge is Edge.CLEARED:
            c.paused.discard("sensor")
            self.report("sensor", "resume")
        elif edge is Edge.EXPIRED:
            self.report("sensor", "finish_and_land", stale_s=self.sensor_watch.bad_for_s(now))
            raise EndMission(Ending(Status.ABORTED, "sensor_timeout", EndAction.LAND))
