"""The checks and settings between a healthy autopilot and arming, and their undoing.

``Preflight.check()`` runs in PREFLIGHT once the vehicle is healthy, on the ground and
idle; each refusal ends the mission before anything moves (``EndMission``, status
failed, nothing commanded) with a message that says what to do:

- an offboard climb on ArduPilot (ArduCopter never lifts off on one and disarms after
  10 s): use ``vehicle.takeoff = "action"``;
- the autopilot's horizontal position accuracy worse than the fence can hold
  (``position_fit``);
- ``[arena] origin = "vehicle"``: the arena is placed so that its start is where the
  vehicle stands (logged as ``arena_placed``);
- the vehicle farther than ``arena.start_tolerance_m`` from the arena's start;
- the autopilot's own horizontal speed limit set to ``vehicle.max_speed_mps`` (a
  failure is a warning: the carrot still paces the setpoint).

``Preflight.after()`` runs in FINISH, however the flight ended: once on the ground it
leaves the autopilot where the next mission can arm (PX4: HOLD), and it restores the
parameters the mission changed.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
from collections.abc import Callable
from typing import Any

from companion.config import ArenaConfig, Config
from companion.errors import VehicleError
from companion.frames import origin_placing_start_at
from companion.mission.phases import EndAction, Ending, EndMission, Status
from companion.vehicle.autopilots import offboard_takeoff_supported
from companion.vehicle.base import Vehicle
from companion.vehicle.state import PX4

log = logging.getLogger(__name__)

Event = Callable[..., None]

ESTIMATOR_ACCURACY_WAIT_S = 3.0  # three ESTIMATOR_STATUS periods of PX4's 1 Hz

DISARM_WAIT_S = 5.0  # wall: PX4 disarms 2 s after landing by itself (COM_DISARM_LAND)


def accuracy_needed_m(cfg: Config) -> float:
    """The worst horizontal accuracy the mission accepts (``failsafe.position_accuracy_m``,
    or half the geofence tolerance, at most 1/20 of the arena's shorter side)."""
    if cfg.failsafe.position_accuracy_m is not None:
        return cfg.failsafe.position_accuracy_m
    a = cfg.arena
    side = min(a.x_max_m - a.x_min_m, a.y_max_m - a.y_min_m)
    return min(cfg.failsafe.geofence_tolerance_m / 2.0, side / 20.0)


def position_fit(cfg: Config, accuracy_m: float, source: str) -> str | None:
    """Why the reported accuracy cannot hold this arena and fence, or None if it can."""
    needed = accuracy_needed_m(cfg)
    if not math.isfinite(accuracy_m) or accuracy_m <= needed:
        return None
    a = cfg.arena
    return (
        f"the autopilot's horizontal position accuracy is {accuracy_m:.2f} m ({source}), worse"
        f" than the {needed:.2f} m this mission needs (a {a.x_max_m - a.x_min_m:g} m x"
        f" {a.y_max_m - a.y_min_m:g} m arena, geofence tolerance"
        f" {cfg.failsafe.geofence_tolerance_m:g} m): the vehicle would wander out of the"
        " fence. Fly with an indoor positioning system (motion capture, UWB: vision position"
        " to the autopilot's estimator), or a larger arena and geofence_tolerance_m, or set"
        " failsafe.position_accuracy_m if you accept it"
    )


def _refuse(event: Event, reason: str, message: str) -> EndMission:
    log.error("preflight: %s", message)
    event("preflight_refused", reason=reason, message=message)
    return EndMission(Ending(Status.FAILED, f"{reason}: {message}", EndAction.NONE))


class Preflight:
    def __init__(self, cfg: Config, vehicle: Vehicle, event: Event) -> None:
        self.cfg = cfg
        self.vehicle = vehicle
        self.event = event
        self.arena: ArenaConfig = cfg.arena  # where the mission flies (maybe placed)

    async def check(self) -> None:
        cfg, s = self.cfg, self.vehicle.state
        if cfg.vehicle.takeoff == "offboard" and not offboard_takeoff_supported(s.autopilot):
            raise _refuse(
                self.event,
                "offboard_takeoff_unsupported",
                f'vehicle.takeoff = "offboard" cannot fly on {s.autopilot}: it never lifts off'
                ' on an offboard climb and disarms after 10 s; use takeoff = "action"'
                " (NAV_TAKEOFF, then offboard)",
            )
        if s.autopilot == PX4 and not math.isfinite(s.h_accuracy_m):
            await self._await_estimator_accuracy()
        # First: with a position this poor, where the vehicle stands is not known either.
        problem = position_fit(cfg, s.h_accuracy_m, s.h_accuracy_source)
        if problem is not None:
            raise _refuse(self.event, "position_accuracy", problem)
        if not math.isfinite(s.h_accuracy_m):
            log.warning("the autopilot reports no horizontal position accuracy: not checked")
        self.event(
            "positioning",
            accuracy_m=s.h_accuracy_m,
            source=s.h_accuracy_source,
            needed_m=accuracy_needed_m(cfg),
        )
        if cfg.arena.origin == "vehicle":
            north, east = origin_placing_start_at(cfg.arena, s.north_m, s.east_m)
            self.arena = cfg.arena.model_copy(
                update={"origin_north_m": north, "origin_east_m": east}
            )
            self.vehicle.place_arena(self.arena)
            self.event("arena_placed", origin_north_m=north, origin_east_m=east)
            log.info("arena placed: origin at NED (%.3f, %.3f) m", north, east)
        self._check_start()
        if cfg.vehicle.autopilot_speed_limit:
            await self._limit_speed()

    async def _await_estimator_accuracy(self) -> None:
        """PX4 reports its accuracy in ESTIMATOR_STATUS at 1 Hz only: health can come
        first. Wait for it a little; without it the check is skipped (and logged)."""
        with contextlib.suppress(TimeoutError):
            async with asyncio.timeout(ESTIMATOR_ACCURACY_WAIT_S):
                while not math.isfinite(self.vehicle.state.h_accuracy_m):
                    await asyncio.sleep(0.05)

    def _check_start(self) -> None:
        a, s = self.arena, self.vehicle.state
        off_m = math.hypot(s.x_m - a.start_x_m, s.y_m - a.start_y_m)
        if off_m <= a.start_tolerance_m:
            return
        raise _refuse(
            self.event,
            "not_at_start",
            f"the vehicle stands at ({s.x_m:.2f}, {s.y_m:.2f}) m in the arena frame,"
            f" {off_m:.2f} m from the arena's start ({a.start_x_m:g}, {a.start_y_m:g})"
            f" (arena.start_tolerance_m = {a.start_tolerance_m:g}): carry it to the start,"
            ' or set [arena] origin = "vehicle" to place the arena where it stands',
        )

    async def _limit_speed(self) -> None:
        speed = self.cfg.vehicle.max_speed_mps
        try:
            done = await self.vehicle.limit_speed(speed)
        except VehicleError as exc:
            log.warning("the autopilot's speed limit was not set (%s); flying on", exc)
            self.event("speed_limit_not_set", error=str(exc), speed_mps=speed)
            return
        log.info("autopilot speed limit for the mission: %s", done)
        self.event("speed_limit", set=done, speed_mps=speed)

    async def after(self, on_ground: bool) -> None:
        """FINISH: a mode to arm from again (on the ground), then the parameters back."""
        details: dict[str, Any] = {}
        if on_ground:
            # PX4 takes up its intended mode again when it disarms: HOLD only after that.
            with contextlib.suppress(TimeoutError):
                async with asyncio.timeout(DISARM_WAIT_S):
                    while self.vehicle.state.armed:
                        await asyncio.sleep(0.05)
            try:
                details["mode"] = await self.vehicle.ready_to_arm_again()
            except VehicleError as exc:
                log.warning("could not leave the autopilot ready to arm again: %s", exc)
                details["mode_error"] = str(exc)
        try:
            details["restored"] = await self.vehicle.restore_params()
        except VehicleError as exc:
            log.error("%s", exc)
            details["restore_error"] = str(exc)
        if details.get("restored") or len(details) > 1 or details.get("mode"):
            self.event("after_flight", **details)
