"""The mission runner: flies the Seeker through a ``Vehicle``, with failsafes and a flight log.

Phases CONNECT → PREFLIGHT → TAKEOFF → SURVEY → SEEK → FINISH → LAND (or HOLD). One task
runs the flight; it advances in short ticks (``_step``, about 1/``setpoint_rate_hz`` of
mission time) and every tick runs the failsafe supervisor (``supervisor.py``), so the
checks keep running in every phase, including while the map updates (the Seeker's cost
and the loop lag are measured and logged). Telemetry, the sensors, the loop-lag probe
and the systemd watchdog run beside it in a ``TaskGroup``; mavsdk itself re-sends the
last setpoint at 20 Hz, so the setpoint stream never depends on this loop's timing.

Waypoints come from the Seeker when the current one is reached (or given up after
``waypoint_timeout_s``), clamped inside the geofence. The setpoint is a carrot that moves
straight towards the waypoint at ``max_speed_mps`` on mission time (``carrot.py``).
Samples are taken whenever the gas sensor has a fresh reading (``sampling.py``).

A failsafe, a signal (SIGUSR1 emergency stop: hold, land; SIGTERM/SIGINT graceful stop:
finish, then hold or land per ``on_signal``) or a refused command (``command_retries``
retries, then a clean abort) jumps to FINISH. So does a background task that fails (it
never fails the TaskGroup, which would cancel the flight half-way: ``_keep_running``) and
a cancellation of the flight task from outside (it lands first). However the flight
ends, FINISH logs the estimate and the map and the summary is written last.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import time
from collections.abc import Awaitable, Callable, Coroutine
from typing import Any, Protocol, TypeVar

from companion.config import Config
from companion.errors import SensorError, VehicleError
from companion.flight_log import FlightLogWriter
from companion.frames import ned_vector_to_arena
from companion.mission.carrot import carrot_velocity, step_towards
from companion.mission.clock import MissionClock
from companion.mission.commanding import StopRequests, with_retries
from companion.mission.control import Control
from companion.mission.landing import LANDED, Leaving
from companion.mission.leg_timer import LegTimer
from companion.mission.loop_lag import LoopLagMonitor
from companion.mission.phases import EndAction, Ending, EndMission, Phase, Status
from companion.mission.preflight import Preflight
from companion.mission.sampling import Sampler
from companion.mission.supervisor import FailsafeSupervisor
from companion.samples import Waypoint
from companion.seeker import Seeker
from companion.sensors.base import GasSensor, WindSensor
from companion.summary import MissionMetrics, estimate_record, map_record, summary_record
from companion.vehicle.autopilots import takeoff_climb_held_at_height
from companion.vehicle.base import Vehicle
from companion.vehicle.state import ON_GROUND, VehicleState

log = logging.getLogger(__name__)

T = TypeVar("T")

BACKGROUND_RESTART_S = 1.0  # wall: a failed background task runs again after this
# While a stop request lands the vehicle, systemd is asked for this much more time, renewed
# every third of it as long as the flight loop makes progress (the unit's TimeoutStopSec
# is shorter than the worst landing: retries, a second LAND, the autopilot's RTL).
STOP_EXTEND_S = 30.0

SensorFactory = Callable[[object], tuple[GasSensor, WindSensor]]

ARM_SHOW_S = 5.0  # wall: the armed state shows in a heartbeat (1 Hz) well within this


class Notifier(Protocol):
    """systemd's notify protocol (``companion.systemd.Notifier``); a no-op without systemd."""

    def ready(self) -> None: ...
    def watchdog(self) -> None: ...
    def status(self, text: str) -> None: ...
    def stopping(self) -> None: ...
    def extend_timeout(self, seconds: float) -> None: ...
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
        self.control = Control(carrot=(cfg.arena.start_x_m, cfg.arena.start_y_m))
        self.supervisor = FailsafeSupervisor(
            cfg, vehicle, clock, self.control, self._failsafe, self._engage_offboard
        )
        self.stops = StopRequests()
        self.preflight = Preflight(cfg, vehicle, self._event)
        self.phase = Phase.CONNECT
        self.failsafes: list[str] = []
        self.sampler: Sampler | None = None
        self.gas: GasSensor | None = None
        self.wind: WindSensor | None = None
        self.ending: Ending | None = None
        self.landing: str | None = None  # how the vehicle was left (mission/landing.py)
        self.scenario_record: dict[str, Any] | None = None  # the simulated truth, if any
        self._progress_wall_s = time.monotonic()
        self._wall_start_s = time.monotonic()
        self._tick_s = 1.0 / cfg.vehicle.setpoint_rate_hz
        self._survey_start_s: float | None = None  # mission time the search began

    # ------------------------------------------------------------------ outside requests

    def request_stop(self, reason: str, *, emergency: bool = False) -> None:
        """From a signal handler: graceful (SIGTERM/SIGINT) or emergency (SIGUSR1) stop."""
        first = self.stops.request is None
        self.stops.request_stop(reason, emergency=emergency)
        if first and self.notifier is not None:  # systemd's stop timeout runs from now
            self.notifier.stopping()
            self.notifier.extend_timeout(STOP_EXTEND_S)

    @property
    def paused(self) -> set[str]:
        """Why the mission holds now ("link", "pilot", "geofence", "sensor", "battery")."""
        return self.control.paused

    @property
    def state(self) -> VehicleState:
        return self.vehicle.state

    def on_status_text(self, text: str) -> None:
        """The autopilot's STATUSTEXT lines go into the log as events."""
        with contextlib.suppress(ValueError):  # the log may be closed at shutdown
            self._event("autopilot_text", text=text)

    # ------------------------------------------------------------------ log helpers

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

    # ------------------------------------------------------------------ the flight

    async def run(self) -> dict[str, Any]:
        """Fly the mission; always writes (and returns) the summary."""
        extra = {} if self.scenario_record is None else {"scenario": self.scenario_record}
        self._write("config", config=self.cfg.model_dump(mode="json"), **extra)
        ending = Ending(Status.FAILED, "interrupted", EndAction.NONE)
        try:
            async with asyncio.TaskGroup() as tg:
                background = [
                    tg.create_task(self._keep_running("loop_lag", self.loop_lag.run)),
                    tg.create_task(self._keep_running("watchdog", self._watchdog_loop)),
                    tg.create_task(self._keep_running("stop_timeout", self._stop_timeout_loop)),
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
            summary = self._write_summary(self.ending or ending)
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
            on_ground_or_land = EndAction.LAND if self.control.airborne else EndAction.DISARM
            ending = Ending(Status.ABORTED, f"vehicle_error: {exc}", on_ground_or_land)
        except Exception as exc:  # a bug must not leave the vehicle flying unattended
            log.exception("unexpected error in %s", self.phase.value)
            self._event("error", message=repr(exc), kind=type(exc).__name__)
            on_ground_or_land = EndAction.LAND if self.control.airborne else EndAction.DISARM
            ending = Ending(Status.FAILED, f"error: {exc!r}", on_ground_or_land)
        except asyncio.CancelledError:
            await self._land_before_cancelling()
            raise
        return await self._finish(ending)

    async def _land_before_cancelling(self) -> None:
        """The flight task was cancelled from outside (a caller's timeout, the loop shutting
        down): land first (or disarm on the ground), then let the cancellation go on."""
        log.warning("flight cancelled in %s: ending it before the cancellation", self.phase.value)
        self._event("error", message="flight task cancelled", kind="CancelledError")
        action = EndAction.LAND if self.control.airborne else EndAction.DISARM
        self.ending = await self._finish(Ending(Status.ABORTED, "cancelled", action))

    async def _keep_running(self, name: str, run: Callable[[], Awaitable[None]]) -> None:
        """Run one background task of the flight's TaskGroup; it never fails the group.

        A failure would make the TaskGroup cancel the flight (and the telemetry) half-way,
        skipping the landing. Instead it is logged, the flight ends with a landing (an
        emergency stop, ``<name>_failed``) and the task runs again, so that telemetry
        confirms the landing and systemd's watchdog keeps being fed."""
        while True:
            try:
                await run()
                return
            except Exception as exc:
                log.exception("background task %s failed", name)
                with contextlib.suppress(ValueError):  # the log may be closed at shutdown
                    self._event("error", message=repr(exc), kind=type(exc).__name__, task=name)
                self.stops.request_stop(f"{name}_failed", emergency=True, source="background")
            await asyncio.sleep(BACKGROUND_RESTART_S)

    async def _race(self, aw: Coroutine[Any, Any, T]) -> T:
        return await self.stops.race(aw, self._signal_ending)

    async def _with_retries(self, what: str, call: Callable[[], Awaitable[T]], fail: Ending) -> T:
        self._progress_wall_s = time.monotonic()
        return await with_retries(
            what,
            call,
            fail,
            retries=self.cfg.vehicle.command_retries,
            interval_s=self.cfg.vehicle.command_retry_interval_s,
            run=self._race,
            report=self._failsafe,
        )

    # ------------------------------------------------------------------ CONNECT, PREFLIGHT

    async def _connect(self, tg: asyncio.TaskGroup, background: list[asyncio.Task[None]]) -> None:
        self._set_phase(Phase.CONNECT)
        await self._race(self.vehicle.connect())
        background.append(
            tg.create_task(self._keep_running("telemetry", self.vehicle.run_telemetry))
        )
        self._set_phase(Phase.PREFLIGHT)
        timeout_s = self.cfg.vehicle.health_timeout_s
        await self._race(self.vehicle.wait_healthy(timeout_s))
        await self._race(self._wait_for_clock(timeout_s))
        await self._race(self._refuse_a_vehicle_in_use(timeout_s))
        await self._race(self.preflight.check())
        self.gas, self.wind = self._sensor_factory(self.vehicle.system)
        await self._race(self.gas.start())
        await self._race(self.wind.start())
        self.sampler = Sampler(
            self.cfg, self.seeker, self.metrics, self.gas, self.wind, self._write
        )
        self.supervisor.gas = self.gas
        self._event(
            "ready", x=self.state.x_m, y=self.state.y_m, battery=self.state.battery_remaining
        )
        if self.notifier is not None:
            self.notifier.ready()

    async def _refuse_a_vehicle_in_use(self, timeout_s: float) -> None:
        """Never start a mission on a vehicle that is armed or flying: after a crash and a
        restart (systemd Restart=on-failure) the vehicle is in the autopilot's or a pilot's
        hands, and arming or taking off again would fight them. Ends hands-off."""
        try:
            async with asyncio.timeout(timeout_s):
                while self.state.landed_state == "UNKNOWN":
                    await asyncio.sleep(0.02)
        except TimeoutError as exc:
            raise VehicleError(f"no landed state (EXTENDED_SYS_STATE) in {timeout_s:g} s") from exc
        if self.state.armed or self.state.in_air:
            self._failsafe(
                "vehicle_in_use",
                "hands_off",
                armed=self.state.armed,
                landed_state=self.state.landed_state,
            )
            raise EndMission(
                Ending(Status.FAILED, "vehicle_already_armed_or_flying", EndAction.NONE)
            )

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
        height_m = self._height_m
        refused = Ending(Status.ABORTED, "takeoff_refused", EndAction.LAND)
        by_action = self.cfg.vehicle.takeoff == "action"
        if by_action:
            # Before arming: a parameter write can take seconds on a lossy link, and PX4
            # disarms an armed vehicle that has not taken off after COM_DISARM_PRFLT.
            await self._with_retries(
                "set_takeoff_altitude",
                lambda: vehicle.set_takeoff_altitude(height_m),
                Ending(Status.ABORTED, "takeoff_refused", EndAction.DISARM),
            )
        await self._with_retries(
            "arm", vehicle.arm, Ending(Status.ABORTED, "arm_refused", EndAction.DISARM)
        )
        self.control.airborne = True  # from here on, an ending lands
        if by_action:
            await self._with_retries("takeoff", vehicle.takeoff, refused)
            # On PX4 offboard stops the climb at the height, before the landed state says
            # it flies (then waited for); elsewhere offboard comes once both hold.
            held = takeoff_climb_held_at_height(self.state.autopilot)
            lead_s = self.cfg.vehicle.takeoff_handover_lead_s if held else 0.0
            await self._wait_height(height_m, flying=not held, lead_s=lead_s)
            await self._engage_offboard()
            if held:
                await self._wait_height(height_m)
        else:  # an offboard climb: the setpoint is already at mission height
            await self._engage_offboard()
            await self._wait_height(height_m)
        self._event("airborne", height_m=self.state.height_m)

    async def _wait_height(
        self, height_m: float, *, flying: bool = True, lead_s: float = 0.0
    ) -> None:
        """Until the height above take-off is reached AND (``flying``) the autopilot's landed
        state says it flies; ends at once if the vehicle disarms (a take-off that never
        lifted off). With ``lead_s`` the height counts as reached ``lead_s`` early at the
        climb rate: the handover to offboard and the vehicle's braking take that long, and
        a fast climb (PX4's 1–1.5 m/s) would otherwise overshoot by what a busy board adds."""
        tolerance_m = self.cfg.vehicle.altitude_tolerance_m
        deadline_s = self._t() + self.cfg.vehicle.waypoint_timeout_s
        armed_seen = False
        arm_wall_s = time.monotonic()
        s = self.state

        def reached() -> bool:
            climb_mps = -s.vd_mps if math.isfinite(s.vd_mps) else 0.0
            return s.height_m + max(climb_mps, 0.0) * lead_s >= height_m - tolerance_m

        while not (reached() and (s.off_the_ground or not flying)):
            await self._step()
            armed_seen = armed_seen or s.armed
            never_armed = time.monotonic() - arm_wall_s > ARM_SHOW_S and s.landed_state == ON_GROUND
            if not s.armed and (armed_seen or never_armed):
                self.control.airborne = False
                self._failsafe(
                    "takeoff", "disarmed", height_m=s.height_m, landed_state=s.landed_state
                )
                log.warning("the vehicle disarmed during the take-off (it never lifted off)")
                raise EndMission(Ending(Status.ABORTED, "disarmed_in_takeoff", EndAction.NONE))
            if self._t() > deadline_s:
                self._event("takeoff_timeout", height_m=s.height_m, landed_state=s.landed_state)
                raise EndMission(Ending(Status.ABORTED, "takeoff_timeout", EndAction.LAND))

    def _here(self) -> tuple[float, float]:
        s = self.state
        if math.isfinite(s.x_m) and math.isfinite(s.y_m):
            return float(s.x_m), float(s.y_m)
        return self.control.carrot

    def _velocity(self) -> tuple[float, float]:
        """The vehicle's horizontal velocity now, arena frame (NaN while unknown)."""
        return ned_vector_to_arena(self.cfg.arena, self.state.vn_mps, self.state.ve_mps)

    async def _engage_offboard(self) -> None:
        """A fresh setpoint at the vehicle's position, then OFFBOARD (with retries)."""
        height_m = self._height_m

        async def attempt() -> None:
            x, y = self.supervisor.fence.clamp(*self._here())
            self.control.carrot = (x, y)
            await self.vehicle.start_offboard(x, y, height_m)

        await self._with_retries(
            "offboard start", attempt, Ending(Status.ABORTED, "offboard_refused", EndAction.LAND)
        )
        self.control.engaged(time.monotonic())

    # ------------------------------------------------------------------ SURVEY, SEEK

    async def _mission(self) -> None:
        self._set_phase(Phase.SURVEY)
        self._survey_start_s = self._t()
        self.control.watch_sensors = True
        self.control.watch_height = True
        self.supervisor.sensor_watch.reset()
        vc = self.cfg.vehicle
        c = self.control
        map_interval_s = self.cfg.estimator.map_log_interval_s
        wp = self._next_waypoint()
        if wp is None:
            return
        now = self._t()
        last_t, next_map_t = now, now + map_interval_s
        leg = LegTimer(now)  # the waypoint's deadline runs only while flying
        while True:
            await self._step()
            now = self._t()
            # A jump of mission time (a link gap) must not fling the carrot ahead.
            dt_s, last_t = min(max(0.0, now - last_t), 4.0 * self._tick_s), now
            leg.tick(now, bool(c.paused))
            if c.paused:
                if self.vehicle.last_velocity_xy != (0.0, 0.0):  # a hold needs no push on
                    await self.vehicle.set_setpoint(*c.carrot, self._height_m)
                continue  # the carrot stays put: the vehicle holds
            if self.sampler is not None:
                self.sampler.maybe_sample(now, self.state.x_m, self.state.y_m, self._velocity())
            carrot = step_towards(c.carrot, (wp.x_m, wp.y_m), vc.max_speed_mps * dt_s)
            if carrot != c.carrot or self.vehicle.last_setpoint is None:
                c.carrot = carrot
                velocity = (
                    carrot_velocity(carrot, (wp.x_m, wp.y_m), vc.max_speed_mps)
                    if vc.velocity_feed_forward
                    else (0.0, 0.0)
                )
                await self.vehicle.set_setpoint(carrot[0], carrot[1], self._height_m, velocity)
            x, y = self._here()
            next_wp: Waypoint | bool | None = False
            if math.hypot(x - wp.x_m, y - wp.y_m) <= vc.acceptance_radius_m:
                self._event("waypoint_reached", k=wp.k, x=x, y=y)
                next_wp = self._next_waypoint()
            elif leg.flown_s > vc.waypoint_timeout_s:
                self._event("waypoint_timeout", k=wp.k, x=x, y=y)
                next_wp = self._next_waypoint()
            elif self.seeker.wants_new_waypoint:  # the planner abandoned this waypoint
                self._event("waypoint_abandoned", k=wp.k, x=x, y=y)
                next_wp = self._next_waypoint()
            if next_wp is None:
                return
            if isinstance(next_wp, Waypoint):
                wp = next_wp
                leg.start(now)
                next_map_t = now + map_interval_s  # _next_waypoint logged a map
            elif now >= next_map_t:
                self._write_map()
                next_map_t = now + map_interval_s

    def _next_waypoint(self) -> Waypoint | None:
        battery = self.state.battery_remaining
        x, y = self._here()
        wp = self.seeker.next_waypoint(x, y, battery if math.isfinite(battery) else None)
        self._write_estimate(self._t())
        if wp is None:
            if self.seeker.stop_reason == "low_battery":
                self._failsafe("battery", "finish_and_land", battery=battery)
                raise EndMission(Ending(Status.ABORTED, "low_battery", EndAction.LAND))
            return None
        cx, cy = self.supervisor.fence.clamp(wp.x_m, wp.y_m)
        if math.hypot(cx - wp.x_m, cy - wp.y_m) > 1e-6:  # the Seeker's fence is the same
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
        self._write("map", **map_record(self.seeker))

    # ------------------------------------------------------------------ ticks

    async def _step(self) -> None:
        """One tick: sleep ~1/setpoint_rate_hz of mission time, then run the failsafes."""
        wall_s = min(max(self.clock.wall_s_for(self._tick_s), 0.005), 0.1)
        await asyncio.sleep(wall_s)
        self._progress_wall_s = time.monotonic()
        if self.stops.request is not None:
            raise EndMission(self._signal_ending())
        await self.supervisor.check()

    def _signal_ending(self) -> Ending:
        assert self.stops.request is not None
        reason, emergency = self.stops.request
        airborne = self.control.airborne
        if emergency:
            if self.stops.source == "signal":
                self._failsafe("signal", "emergency_stop", signal=reason)
            else:
                self._failsafe(self.stops.source, "land", reason=reason)
            action = EndAction.LAND if airborne else EndAction.DISARM
        else:
            on_signal = self.cfg.failsafe.on_signal
            self._failsafe("signal", "graceful_stop", signal=reason, then=on_signal)
            action = EndAction(on_signal) if airborne else EndAction.DISARM
        return Ending(Status.ABORTED, reason, action)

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

    async def _stop_timeout_loop(self) -> None:
        """EXTEND_TIMEOUT_USEC while a stop request lands the vehicle, as the unit promises:
        renewed every STOP_EXTEND_S / 3 as long as the flight loop makes progress."""
        if self.notifier is None:
            return
        while True:
            await asyncio.sleep(STOP_EXTEND_S / 3.0)
            stuck_s = time.monotonic() - self._progress_wall_s
            if self.stops.request is not None and stuck_s < STOP_EXTEND_S / 3.0:
                self.notifier.extend_timeout(STOP_EXTEND_S)

    # ------------------------------------------------------------------ FINISH, LAND, HOLD

    async def _finish(self, ending: Ending) -> Ending:
        self._set_phase(Phase.FINISH)
        self._record_the_result(ending.reason)
        self.ending = ending
        if ending.action is EndAction.HOLD:
            self._set_phase(Phase.HOLD)
            if not await self._leaving().hold():
                reason = f"{ending.reason}; hold not confirmed"
                ending = Ending(ending.status, reason, EndAction.LAND)
        if ending.action is EndAction.LAND:
            self._set_phase(Phase.LAND)
            self.landing = await self._leaving().land()
            if self.landing != LANDED:
                status = Status.ABORTED if ending.status is Status.DONE else ending.status
                ending = Ending(status, f"{ending.reason}; {self.landing}", ending.action)
        elif ending.action is EndAction.DISARM and self.state.armed:
            with contextlib.suppress(VehicleError):
                await self.vehicle.disarm()
        await self.preflight.after(on_ground=not self.control.airborne)
        self.ending = ending
        return ending

    def _record_the_result(self, reason: str) -> None:
        """The final estimate and map into the log; a failure here never skips the landing."""
        try:
            if self.seeker.phase != "done":
                self.seeker.request_stop(reason)
            if self._survey_start_s is None:
                return  # never searched: no estimate, no map (the prior's corner is not one)
            self.seeker.flush_map()
            self._write_estimate(self._t())
            self._write_map()
        except Exception as exc:
            log.exception("cannot record the final estimate and map")
            self._event("error", message=repr(exc), kind=type(exc).__name__, phase="finish")

    def _leaving(self) -> Leaving:
        def progress() -> None:
            self._progress_wall_s = time.monotonic()

        return Leaving(
            self.vehicle, self.cfg.vehicle, self.control, self._t, self._failsafe, self._event,
            progress,
        )  # fmt: skip

    # ------------------------------------------------------------------ summary

    def _unsearched_fields(self) -> dict[str, Any]:
        """A flight that never began the search has no estimate, no error and no search
        time (the map's prior would give the arena's corner and 0 s as if it had)."""
        if self._survey_start_s is not None:
            return {}
        keys = ("estimate", "credible_50", "credible_90", "error_m", "success", "time_s")
        return dict.fromkeys((*keys, "final_distance_m", "utility", "time_to_localize_s"))

    def _write_summary(self, ending: Ending) -> dict[str, Any]:
        rec = summary_record(
            self.seeker, self.metrics, self.state.battery_remaining, ending.status.value
        )
        rec.update(
            stop_reason=ending.reason,
            seeker_stop_reason=self.seeker.stop_reason,
            end_action=ending.action.value,
            landing=self.landing,
            failsafes=list(self.failsafes),
            mission_time_s=self._t(),
            wall_time_s=time.monotonic() - self._wall_start_s,
            speed_factor=self.clock.rate,
        )
        # Mission time is one clock for every record and the summary (0 at CONNECT); the
        # search began at survey_start_s (the batch simulator's t = 0).
        rec["survey_start_s"] = self._survey_start_s
        rec.update(self._unsearched_fields())
        if self.scenario_record is not None:
            rec.update(
                scenario=self.scenario_record["name"],
                wind=self.scenario_record["wind_kind"],
                seed=self.scenario_record["seed"],
            )
        rec.update(self.loop_lag.summary_fields())
        if self.sampler is not None:
            rec.update(self.sampler.summary_fields())
        self.flight_log.write("summary", self._t(), **rec)
        return rec
