"""The mission runner: flies the Seeker through a ``Vehicle``, with failsafes and a flight log.

Phases CONNECT → PREFLIGHT → TAKEOFF → SURVEY → SEEK → FINISH → LAND (or HOLD). One task
runs the flight; it advances in short ticks (``_step``) and every tick runs the failsafe
checks, so they keep running in every phase, including while the map updates (one
update costs about a millisecond; the loop lag is measured and logged). Telemetry, the
sensors and the loop-lag probe run beside it in a ``TaskGroup``; mavsdk itself re-sends
the last setpoint at 20 Hz, so the stream never depends on this loop's timing.

Waypoints come from the Seeker when the current one is reached (or given up after
``waypoint_timeout_s``). The setpoint is a 'carrot' that moves from the vehicle towards
the waypoint at ``max_speed_mps`` per axis on mission time, so the speed limit holds on
a real PX4 as on the stand-in. Samples are taken whenever the gas sensor has a fresh
reading, at most ``sample_rate_hz``.

Failsafes (each a ``failsafe`` record; see ``companion.mission.failsafes``):

========================  ===============================================================
link lost                 pause; back within ``heartbeat_resume_timeout_s`` → resume (re-enter
                          OFFBOARD) or land per ``heartbeat_action``; not back → land
left OFFBOARD             (the autopilot by itself, or a pilot) stop commanding; resume when
                          handed back (HOLD) only if ``resume_after_pilot``, else end hands-off
battery below reserve     finish and land
outside fence+tolerance   fly back inside (setpoint clamped to the fence); still outside
                          after ``outside_fence_hold_s`` → land
gas stale or NaN          hold; back → resume; stale ``sensor_timeout_s`` → finish and land
arm/offboard refused      ``command_retries`` retries, then a clean abort (disarm or land)
SIGUSR1                   emergency stop: hold, land
SIGTERM / SIGINT          graceful stop: finish, then hold or land per ``on_signal``
========================  ===============================================================

Link loss is timed on the wall clock (without telemetry the autopilot's time is
unknown); everything else on mission time.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import time
from collections.abc import Awaitable, Callable, Coroutine
from typing import Any, Protocol, TypeVar

import numpy as np

from companion.config import Config
from companion.errors import CommandRejected, CommandTimeout, SensorError, VehicleError
from companion.flight_log import FlightLogWriter
from companion.mission.carrot import step_towards
from companion.mission.clock import MissionClock
from companion.mission.failsafes import Edge, Geofence, Watch, below_reserve
from companion.mission.loop_lag import LoopLagMonitor
from companion.mission.phases import EndAction, Ending, EndMission, Phase, Status
from companion.samples import Sample, Waypoint
from companion.seeker import Seeker
from companion.sensors.base import GasSensor, WindSensor
from companion.summary import MissionMetrics, estimate_record, map_record, summary_record
from companion.vehicle.base import Vehicle
from companion.vehicle.state import HOLD, OFFBOARD, ON_GROUND

log = logging.getLogger(__name__)

T = TypeVar("T")

LINK_GAP_S = 0.5  # wall: telemetry this late counts as a link gap (mode changes it explains)

SensorFactory = Callable[[object], tuple[GasSensor, WindSensor]]


class Notifier(Protocol):
    """systemd's notify protocol (``companion.systemd.Notifier``); a no-op without systemd."""

    def ready(self) -> None: ...
    def watchdog(self) -> None: ...
    def status(self, text: str) -> None: ...
    def stopping(self) -> None: ...
    def watchdog_interval_s(self) -> float | None: ...


class MissionRunner:
    """One flight, start to summary. ``run()`` returns the summary record's fields."""

    def __init__(
        self,
        cfg: Config,
        vehicle: Vehicle,
        clock: MissionClock,
        seeker: Seeker,
        metrics: MissionMetrics,
        flight_log: FlightLogWriter,
        sensor_factory: SensorFactory,
        *,
        notifier: Notifier | None = None,
        loop_lag: LoopLagMonitor | None = None,
    ) -> None:
        self.cfg = cfg
        self.vehicle = vehicle
        self.clock = clock
        self.seeker = seeker
        self.metrics = metrics
        self.flight_log = flight_log
        self._sensor_factory = sensor_factory
        self.notifier = notifier
        self.loop_lag = loop_lag if loop_lag is not None else LoopLagMonitor()
        fs = cfg.failsafe
        self.fence = Geofence.from_config(cfg.arena, fs.geofence_tolerance_m)
        self.link_watch = Watch("link", fs.heartbeat_resume_timeout_s)
        self.sensor_watch = Watch("sensor", fs.sensor_timeout_s)
        self.fence_watch = Watch("geofence", fs.outside_fence_hold_s)
        self.phase = Phase.CONNECT
        self.paused: set[str] = set()
        self.failsafes: list[str] = []
        self.gas: GasSensor | None = None
        self.wind: WindSensor | None = None
        self._stop_request: tuple[str, bool] | None = None  # (reason, emergency)
        self._stop_event = asyncio.Event()
        self._airborne = False
        self._offboard_engaged = False
        self._mode_confirmed = False
        self._engaged_wall_s = 0.0
        self._pilot_since_wall_s = 0.0
        self._last_gap_wall_s = -math.inf  # last time telemetry paused for > LINK_GAP_S
        self._sensor_grace_until_s = -math.inf  # after a link gap the sensors catch up first
        self._watch_sensors = False
        self._carrot: tuple[float, float] = (cfg.arena.start_x_m, cfg.arena.start_y_m)
        self._last_gas_t_s = -math.inf
        self._last_sample_t_s = -math.inf
        self._progress_wall_s = time.monotonic()
        self._wall_start_s = time.monotonic()
        self._tick_s = 1.0 / cfg.vehicle.setpoint_rate_hz
        self.ending: Ending | None = None
        self.scenario_record: dict[str, Any] | None = None  # the simulated truth, if any
        self._seeker_s: list[float] = []  # wall time of each Seeker.add_sample (map update)

    # ------------------------------------------------------------------ outside requests

    def request_stop(self, reason: str, *, emergency: bool = False) -> None:
        """From a signal handler: graceful (SIGTERM/SIGINT) or emergency (SIGUSR1) stop."""
        if self._stop_request is None or (emergency and not self._stop_request[1]):
            self._stop_request = (reason, emergency)
        self._stop_event.set()

    # ------------------------------------------------------------------ log helpers

    @property
    def state(self) -> Any:
        return self.vehicle.state

    def _t(self) -> float:
        return self.clock.now_s()

    def _write(self, record_type: str, **fields: Any) -> None:
        self.flight_log.write(record_type, self._t(), **fields)

    def _failsafe(self, name: str, action: str, **detail: Any) -> None:
        log.warning("failsafe %s: %s %s", name, action, detail or "")
        self.failsafes.append(f"{name}:{action}")
        self._write("failsafe", name=name, action=action, phase=self.phase.value, **detail)

    def _event(self, name: str, **fields: Any) -> None:
        self._write("event", name=name, **fields)

    def _set_phase(self, phase: Phase) -> None:
        self.phase = phase
        log.info("phase %s", phase.value)
        self._write("phase", phase=phase.value)
        if self.notifier is not None:
            self.notifier.status(f"phase: {phase.value}")

    def on_status_text(self, text: str) -> None:
        """The autopilot's STATUSTEXT lines go into the log as events."""
        with contextlib.suppress(ValueError):  # the log may be closed at shutdown
            self._event("autopilot_text", text=text)

    # ------------------------------------------------------------------ the flight

    async def run(self) -> dict[str, Any]:
        """Fly the mission; always writes (and returns) the summary."""
        extra = {} if self.scenario_record is None else {"scenario": self.scenario_record}
        self._write("config", config=self.cfg.model_dump(mode="json"), **extra)
        ending = Ending(Status.FAILED, "interrupted", EndAction.NONE)
        try:
            async with asyncio.TaskGroup() as tg:
                background = [
                    tg.create_task(self.loop_lag.run()),
                    tg.create_task(self._watchdog_loop()),
                ]
                try:
                    ending = await self._fly(tg, background)
                finally:
                    for task in background:
                        task.cancel()
        finally:
            await self._stop_sensors()
            if self.notifier is not None:
                self.notifier.stopping()
            summary = self._write_summary(ending)
        return summary

    async def _fly(self, tg: asyncio.TaskGroup, background: list[asyncio.Task[None]]) -> Ending:
        try:
            await self._connect(tg, background)
        except EndMission as end:
            return end.ending
        except (VehicleError, SensorError) as exc:
            self._event("error", message=str(exc), kind=type(exc).__name__)
            log.error("cannot start the mission: %s", exc)
            return Ending(Status.FAILED, f"{self.phase.value}: {exc}", EndAction.NONE)
        try:
            await self._takeoff()
            await self._mission()
            reason = self.seeker.stop_reason or "done"
            ending = Ending(Status.DONE, reason, EndAction(self.cfg.failsafe.finish_action))
        except EndMission as end:
            ending = end.ending
        except VehicleError as exc:
            self._event("error", message=str(exc), kind=type(exc).__name__)
            log.error("vehicle error in %s: %s", self.phase.value, exc)
            action = EndAction.LAND if self._airborne else EndAction.DISARM
            ending = Ending(Status.ABORTED, f"vehicle_error: {exc}", action)
        except Exception as exc:  # a bug must not leave the vehicle flying unattended
            log.exception("unexpected error in %s", self.phase.value)
            self._event("error", message=repr(exc), kind=type(exc).__name__)
            action = EndAction.LAND if self._airborne else EndAction.DISARM
            ending = Ending(Status.FAILED, f"error: {exc!r}", action)
        return await self._finish(ending)

    # ------------------------------------------------------------------ CONNECT, PREFLIGHT

    async def _connect(self, tg: asyncio.TaskGroup, background: list[asyncio.Task[None]]) -> None:
        self._set_phase(Phase.CONNECT)
        await self._interruptible(self.vehicle.connect())
        background.append(tg.create_task(self.vehicle.run_telemetry()))
        self._set_phase(Phase.PREFLIGHT)
        timeout_s = self.cfg.vehicle.health_timeout_s
        await self._interruptible(self.vehicle.wait_healthy(timeout_s))
        await self._interruptible(self._wait_for_clock(timeout_s))
        self.gas, self.wind = self._sensor_factory(self.vehicle.system)
        await self._interruptible(self.gas.start())
        await self._interruptible(self.wind.start())
        self._event(
            "ready", x=self.state.x_m, y=self.state.y_m, battery=self.state.battery_remaining
        )
        if self.notifier is not None:
            self.notifier.ready()

    async def _wait_for_clock(self, timeout_s: float) -> None:
        try:
            async with asyncio.timeout(timeout_s):
                while not self.clock.started:
                    await asyncio.sleep(0.02)
        except TimeoutError as exc:
            raise VehicleError(
                f"no autopilot time (LOCAL_POSITION_NED) in {timeout_s:g} s"
            ) from exc

    async def _stop_sensors(self) -> None:
        for sensor in (self.gas, self.wind):
            if sensor is None:
                continue
            try:
                await sensor.stop()
            except Exception as exc:  # shutting down: log and go on
                log.warning("sensor stop failed: %s", exc)

    # ------------------------------------------------------------------ TAKEOFF

    @property
    def _height_m(self) -> float:
        return self.cfg.arena.altitude_m

    async def _takeoff(self) -> None:
        self._set_phase(Phase.TAKEOFF)
        vehicle = self.vehicle
        await self._with_retries(
            "arm", vehicle.arm, Ending(Status.ABORTED, "arm_refused", EndAction.DISARM)
        )
        self._airborne = True  # from here on, an ending lands
        height_m = self._height_m
        if self.cfg.vehicle.takeoff == "action":
            await self._with_retries(
                "set_takeoff_altitude",
                lambda: vehicle.set_takeoff_altitude(height_m),
                Ending(Status.ABORTED, "takeoff_refused", EndAction.LAND),
            )
            await self._with_retries(
                "takeoff",
                vehicle.takeoff,
                Ending(Status.ABORTED, "takeoff_refused", EndAction.LAND),
            )
            await self._wait_height(height_m)
            await self._engage_offboard()
        else:
            await self._engage_offboard()
            await self._wait_height(height_m)
        self._event("airborne", height_m=self.state.height_m)

    async def _wait_height(self, height_m: float) -> None:
        tolerance_m = self.cfg.vehicle.altitude_tolerance_m
        deadline_s = self._t() + self.cfg.vehicle.waypoint_timeout_s
        while not self.state.height_m >= height_m - tolerance_m:
            await self._step()
            if self._t() > deadline_s:
                self._event("takeoff_timeout", height_m=self.state.height_m)
                raise EndMission(Ending(Status.ABORTED, "takeoff_timeout", EndAction.LAND))

    def _here(self) -> tuple[float, float]:
        s = self.state
        if math.isfinite(s.x_m) and math.isfinite(s.y_m):
            return float(s.x_m), float(s.y_m)
        return self._carrot

    async def _engage_offboard(self) -> None:
        """A fresh setpoint at the vehicle's position, then OFFBOARD (with retries)."""
        height_m = self._height_m

        async def attempt() -> None:
            x, y = self.fence.clamp(*self._here())
            self._carrot = (x, y)
            await self.vehicle.start_offboard(x, y, height_m)

        await self._with_retries(
            "offboard start", attempt, Ending(Status.ABORTED, "offboard_refused", EndAction.LAND)
        )
        self._offboard_engaged = True
        self._mode_confirmed = False
        self._engaged_wall_s = time.monotonic()

    # ------------------------------------------------------------------ SURVEY, SEEK

    async def _mission(self) -> None:
        self._set_phase(Phase.SURVEY)
        self._watch_sensors = True
        self.sensor_watch.reset()
        vc = self.cfg.vehicle
        map_interval_s = self.cfg.estimator.map_log_interval_s
        wp = self._next_waypoint()
        if wp is None:
            return
        now = self._t()
        last_t, wp_start_t, next_map_t = now, now, now + map_interval_s
        while True:
            await self._step()
            now = self._t()
            # A jump of mission time (a link gap) must not fling the carrot ahead.
            dt_s, last_t = min(max(0.0, now - last_t), 4.0 * self._tick_s), now
            if self.paused:
                continue  # the carrot stays put: the vehicle holds
            self._maybe_sample(now)
            target = (wp.x_m, wp.y_m)
            carrot = step_towards(self._carrot, target, vc.max_speed_mps * dt_s)
            if carrot != self._carrot or self.vehicle.last_setpoint is None:
                self._carrot = carrot
                await self.vehicle.set_setpoint(carrot[0], carrot[1], self._height_m)
            x, y = self._here()
            next_wp: Waypoint | bool | None = False
            if math.hypot(x - wp.x_m, y - wp.y_m) <= vc.acceptance_radius_m:
                self._event("waypoint_reached", k=wp.k, x=x, y=y)
                next_wp = self._next_waypoint()
            elif now - wp_start_t > vc.waypoint_timeout_s:
                self._event("waypoint_timeout", k=wp.k, x=x, y=y)
                next_wp = self._next_waypoint()
            if next_wp is None:
                return
            if isinstance(next_wp, Waypoint):
                wp, wp_start_t = next_wp, now
                next_map_t = now + map_interval_s  # _next_waypoint logged a map
            elif now >= next_map_t:
                self._write_map()
                next_map_t = now + map_interval_s

    def _next_waypoint(self) -> Waypoint | None:
        battery = self.state.battery_remaining
        x, y = self._here()
        wp = self.seeker.next_waypoint(x, y, battery if math.isfinite(battery) else None)
        now = self._t()
        self._write_estimate(now)
        if wp is None:
            if self.seeker.stop_reason == "low_battery":
                self._failsafe("battery", "finish_and_land", battery=battery)
                raise EndMission(Ending(Status.ABORTED, "low_battery", EndAction.LAND))
            return None
        cx, cy = self.fence.clamp(wp.x_m, wp.y_m)
        if (cx, cy) != (wp.x_m, wp.y_m):
            self._failsafe(
                "geofence", "clamp_waypoint", k=wp.k, x=wp.x_m, y=wp.y_m, clamped_x=cx, clamped_y=cy
            )
            wp = Waypoint(wp.k, cx, cy, wp.phase)
        self._write("waypoint", k=wp.k, x=wp.x_m, y=wp.y_m, phase=wp.phase)
        if wp.phase == "seek" and self.phase is Phase.SURVEY:
            self._set_phase(Phase.SEEK)
        self._write_map()
        return wp

    def _write_estimate(self, now: float) -> None:
        est = self.seeker.estimate()
        self.metrics.on_estimate(now, est.x_m, est.y_m)
        self._write("estimate", **estimate_record(est.x_m, est.y_m, est.method))

    def _write_map(self) -> None:
        self._write("map", **map_record(self.seeker.lmap))

    def _maybe_sample(self, now: float) -> None:
        """A sample from the newest fresh readings, at most ``sample_rate_hz``."""
        if self.gas is None or self.wind is None or not self.state.has_position:
            return
        if now - self._last_sample_t_s < 0.9 / self.cfg.sensors.sample_rate_hz:
            return
        stale_s = self.cfg.sensors.stale_after_s
        gas = self.gas.latest(now, stale_s)
        wind = self.wind.latest(now, stale_s)
        if gas is None or wind is None or gas.t_s <= self._last_gas_t_s:
            return
        if not (
            math.isfinite(gas.value) and math.isfinite(wind.u_mps) and math.isfinite(wind.v_mps)
        ):
            return
        self._last_gas_t_s = gas.t_s
        self._last_sample_t_s = now
        sample = Sample(
            now, float(self.state.x_m), float(self.state.y_m), gas.value, wind.u_mps, wind.v_mps
        )
        started = time.perf_counter()
        detection = self.seeker.add_sample(sample)
        self._seeker_s.append(time.perf_counter() - started)
        self.metrics.on_sample(sample)
        est = self.seeker.estimate()
        self.metrics.on_estimate(now, est.x_m, est.y_m)
        self._write(
            "sample",
            x=sample.x_m,
            y=sample.y_m,
            reading=sample.reading,
            detection=bool(detection),
            wind_u=sample.wind_u_mps,
            wind_v=sample.wind_v_mps,
        )

    # ------------------------------------------------------------------ ticks and failsafes

    async def _step(self) -> None:
        """One tick: sleep ~1/setpoint_rate_hz of mission time, then run the failsafes."""
        wall_s = min(max(self.clock.wall_s_for(self._tick_s), 0.005), 0.1)
        await asyncio.sleep(wall_s)
        self._progress_wall_s = time.monotonic()
        if self._stop_request is not None:
            raise EndMission(self._signal_ending())
        await self._check_failsafes()

    def _signal_ending(self) -> Ending:
        assert self._stop_request is not None
        reason, emergency = self._stop_request
        on_ground = EndAction.DISARM
        if emergency:
            self._failsafe("signal", "emergency_stop", signal=reason)
            action = EndAction.LAND if self._airborne else on_ground
        else:
            self._failsafe(
                "signal", "graceful_stop", signal=reason, then=self.cfg.failsafe.on_signal
            )
            action = EndAction(self.cfg.failsafe.on_signal) if self._airborne else on_ground
        return Ending(Status.ABORTED, reason, action)

    async def _check_failsafes(self) -> None:
        fs = self.cfg.failsafe
        s = self.state
        wall = time.monotonic()
        now = self._t()

        # -- link (wall clock)
        link_bad = (not s.connected) or self.vehicle.link_age_s() > fs.heartbeat_loss_s
        edge = self.link_watch.update(link_bad, wall)
        if edge is Edge.ENTERED:
            self.paused.add("link")
            self._failsafe("link", "pause", age_s=self.vehicle.link_age_s())
        elif edge is Edge.EXPIRED:
            self._failsafe("link", "land", down_s=self.link_watch.bad_for_s(wall))
            raise EndMission(Ending(Status.ABORTED, "link_lost", EndAction.LAND))
        elif edge is Edge.CLEARED:
            self.paused.discard("link")
            if fs.heartbeat_action == "land":
                self._failsafe("link", "land")
                raise EndMission(Ending(Status.ABORTED, "link_lost", EndAction.LAND))
            self._failsafe("link", "resume", mode=s.flight_mode)
            # Mission time jumped over the gap: give the sensors one staleness period.
            self._sensor_grace_until_s = now + self.cfg.sensors.stale_after_s
            if self._offboard_engaged and "pilot" not in self.paused:
                await self._engage_offboard()
        if link_bad:
            return
        if self.vehicle.link_age_s() > LINK_GAP_S:
            self._last_gap_wall_s = wall

        # -- the autopilot left OFFBOARD, or a pilot took over: never fight the pilot
        if self._offboard_engaged:
            if s.flight_mode == OFFBOARD:
                self._mode_confirmed = True
            elif self._mode_confirmed or wall - self._engaged_wall_s > fs.mode_grace_s:
                self._offboard_engaged = False
                if wall - self._last_gap_wall_s < fs.mode_grace_s:
                    # A short link gap, shorter than heartbeat_loss_s, starved the
                    # autopilot of setpoints and it fell back (PX4: POSCTL); it was not a
                    # pilot, so fly on: a fresh setpoint and OFFBOARD again.
                    self._failsafe("link", "reenter_offboard", mode=s.flight_mode)
                    await self._engage_offboard()
                elif fs.resume_after_pilot:
                    self.paused.add("pilot")
                    self._pilot_since_wall_s = wall
                    self._failsafe("mode", "stop_commanding_wait", mode=s.flight_mode)
                else:
                    self._failsafe("mode", "stop_commanding", mode=s.flight_mode)
                    raise EndMission(Ending(Status.ABORTED, "left_offboard", EndAction.NONE))
        elif "pilot" in self.paused:
            if s.flight_mode in (HOLD, OFFBOARD):
                self.paused.discard("pilot")
                self._failsafe("mode", "resume", mode=s.flight_mode)
                await self._engage_offboard()
            elif wall - self._pilot_since_wall_s > fs.pilot_resume_timeout_s:
                self._failsafe("mode", "give_up", mode=s.flight_mode)
                raise EndMission(Ending(Status.ABORTED, "left_offboard", EndAction.NONE))
        if "pilot" in self.paused:
            return  # hands off while the pilot flies

        # -- battery reserve
        if self._airborne and below_reserve(s.battery_remaining, self.cfg.battery.reserve):
            self._failsafe(
                "battery",
                "finish_and_land",
                battery=s.battery_remaining,
                reserve=self.cfg.battery.reserve,
            )
            raise EndMission(Ending(Status.ABORTED, "low_battery", EndAction.LAND))

        # -- geofence (mission time)
        if self._airborne and s.has_position:
            outside = self.fence.outside(s.x_m, s.y_m)
            edge = self.fence_watch.update(outside, now)
            if edge is Edge.ENTERED:
                self.paused.add("geofence")
                target = self.fence.clamp(s.x_m, s.y_m)
                self._failsafe(
                    "geofence",
                    "return_inside",
                    x=s.x_m,
                    y=s.y_m,
                    distance_m=self.fence.distance_outside_m(s.x_m, s.y_m),
                    target_x=target[0],
                    target_y=target[1],
                )
                self._carrot = target
                if self._offboard_engaged:
                    await self.vehicle.set_setpoint(target[0], target[1], self._height_m)
            elif edge is Edge.CLEARED:
                self.paused.discard("geofence")
                self._failsafe("geofence", "resume", x=s.x_m, y=s.y_m)
            elif edge is Edge.EXPIRED:
                self._failsafe("geofence", "land", x=s.x_m, y=s.y_m)
                raise EndMission(Ending(Status.ABORTED, "geofence", EndAction.LAND))

        # -- gas sensor stale or NaN (mission time)
        if self._watch_sensors and self.gas is not None and now >= self._sensor_grace_until_s:
            fresh = self.gas.latest(now, self.cfg.sensors.stale_after_s) is not None
            edge = self.sensor_watch.update(not fresh, now)
            if edge is Edge.ENTERED:
                self.paused.add("sensor")
                self._failsafe("sensor", "hold", stale_after_s=self.cfg.sensors.stale_after_s)
            elif edge is Edge.CLEARED:
                self.paused.discard("sensor")
                self._failsafe("sensor", "resume")
            elif edge is Edge.EXPIRED:
                self._failsafe(
                    "sensor", "finish_and_land", stale_s=self.sensor_watch.bad_for_s(now)
                )
                raise EndMission(Ending(Status.ABORTED, "sensor_timeout", EndAction.LAND))

    async def _watchdog_loop(self) -> None:
        """WATCHDOG=1 while the flight loop makes progress (systemd restarts a hung app)."""
        if self.notifier is None:
            return
        interval_s = self.notifier.watchdog_interval_s()
        if not interval_s:
            return
        while True:
            await asyncio.sleep(interval_s / 2.0)
            if time.monotonic() - self._progress_wall_s < interval_s:
                self.notifier.watchdog()

    # ------------------------------------------------------------------ commands

    async def _interruptible(self, aw: Coroutine[Any, Any, T]) -> T:
        """Await ``aw`` unless a stop is requested first (then raise ``EndMission``)."""
        if self._stop_request is not None:
            aw.close()
            raise EndMission(self._signal_ending())
        task: asyncio.Task[T] = asyncio.ensure_future(aw)
        stop = asyncio.ensure_future(self._stop_event.wait())
        try:
            await asyncio.wait({task, stop}, return_when=asyncio.FIRST_COMPLETED)
        finally:
            stop.cancel()
        if task.done():
            return task.result()
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError, VehicleError):
            await task
        raise EndMission(self._signal_ending())

    async def _with_retries(self, what: str, call: Callable[[], Awaitable[T]], fail: Ending) -> T:
        """``call`` with ``command_retries`` retries on a refusal or timeout, else ``fail``."""
        attempts = self.cfg.vehicle.command_retries + 1
        for attempt in range(1, attempts + 1):
            self._progress_wall_s = time.monotonic()
            try:
                return await self._interruptible(_as_coroutine(call))
            except (CommandRejected, CommandTimeout) as exc:
                last = attempt == attempts
                self._failsafe(
                    "command",
                    "abort" if last else "retry",
                    command=what,
                    attempt=attempt,
                    error=str(exc),
                )
                if not last:
                    await self._interruptible(
                        asyncio.sleep(self.cfg.vehicle.command_retry_interval_s)
                    )
        raise EndMission(fail)

    # ------------------------------------------------------------------ FINISH, LAND, HOLD

    async def _finish(self, ending: Ending) -> Ending:
        if self.seeker.phase != "done":
            self.seeker.request_stop(ending.reason)
        self.seeker.flush_map()
        self._set_phase(Phase.FINISH)
        self._write_estimate(self._t())
        self._write_map()
        self.ending = ending
        if ending.action is EndAction.LAND:
            self._set_phase(Phase.LAND)
            if not await self._land():
                ending = Ending(
                    Status.ABORTED if ending.status is Status.DONE else ending.status,
                    f"{ending.reason}; landing not confirmed",
                    ending.action,
                )
        elif ending.action is EndAction.HOLD:
            self._set_phase(Phase.HOLD)
            await self._hold()
        elif ending.action is EndAction.DISARM and self.state.armed:
            with contextlib.suppress(VehicleError):
                await self.vehicle.disarm()
        self.ending = ending
        return ending

    async def _land(self) -> bool:
        """Land, wait for the ground, disarm; False if it could not be confirmed."""
        vc = self.cfg.vehicle
        for attempt in range(1, vc.command_retries + 2):
            try:
                await self.vehicle.land()
                break
            except VehicleError as exc:
                self._event("command_failed", command="land", attempt=attempt, error=str(exc))
                await asyncio.sleep(vc.command_retry_interval_s)
        else:
            return False
        self._offboard_engaged = False
        deadline_s = self._t() + vc.land_timeout_s
        wall_deadline_s = time.monotonic() + vc.land_timeout_s
        while not (self.state.landed_state == ON_GROUND and not self.state.in_air):
            await asyncio.sleep(0.05)
            self._progress_wall_s = time.monotonic()
            if self._t() > deadline_s or time.monotonic() > wall_deadline_s:
                self._event("land_timeout", height_m=self.state.height_m)
                return False
        self._event("landed", x=self.state.x_m, y=self.state.y_m)
        if self.state.armed:
            try:
                await self.vehicle.disarm()
            except VehicleError as exc:  # PX4 auto-disarms after landing anyway
                self._event("command_failed", command="disarm", error=str(exc))
        self._airborne = False
        return True

    async def _hold(self) -> None:
        try:
            if self._offboard_engaged:
                await self.vehicle.stop_offboard()  # mavsdk switches to HOLD
            else:
                await self.vehicle.hold()
        except VehicleError as exc:
            self._event("command_failed", command="hold", error=str(exc))
        self._offboard_engaged = False

    # ------------------------------------------------------------------ summary

    def _write_summary(self, ending: Ending) -> dict[str, Any]:
        battery = self.state.battery_remaining
        rec = summary_record(self.seeker, self.metrics, battery, ending.status.value)
        rec["stop_reason"] = ending.reason
        rec["seeker_stop_reason"] = self.seeker.stop_reason
        rec["end_action"] = ending.action.value
        rec["failsafes"] = list(self.failsafes)
        rec["mission_time_s"] = self._t()
        rec["wall_time_s"] = time.monotonic() - self._wall_start_s
        rec["speed_factor"] = self.clock.rate
        if self.scenario_record is not None:
            rec["scenario"] = self.scenario_record["name"]
            rec["wind"] = self.scenario_record["wind_kind"]
            rec["seed"] = self.scenario_record["seed"]
        rec.update(self.loop_lag.summary_fields())
        if self._seeker_s:
            update_ms = np.asarray(self._seeker_s) * 1000.0
            rec["seeker_update_p50_ms"] = float(np.percentile(update_ms, 50.0))
            rec["seeker_update_p99_ms"] = float(np.percentile(update_ms, 99.0))
            rec["seeker_update_max_ms"] = float(update_ms.max())
        for name, sensor in (("gas", self.gas), ("wind", self.wind)):
            if sensor is not None:
                stats = sensor.stats
                rec[f"{name}_sensor"] = {
                    "received": stats.received,
                    "accepted": stats.accepted,
                    "rejected_nan": stats.rejected_nan,
                    "stale": stats.stale,
                    "malformed": stats.malformed,
                    "errors": stats.errors,
                }
        self.flight_log.write("summary", self._t(), **rec)
        return rec


def _as_coroutine(call: Callable[[], Awaitable[T]]) -> Coroutine[Any, Any, T]:
    async def wrapped() -> T:
        return await call()

    return wrapped()
