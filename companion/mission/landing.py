"""Leaving the air: land or hold, commanded and confirmed by telemetry, and what to do
when the confirmation does not come.

``land()`` escalates until the vehicle is down or in the autopilot's own hands:

1. LAND (``command_retries`` retries ``command_retry_interval_s`` apart), wait up to
   ``land_timeout_s`` for ON_GROUND, disarm (PX4 auto-disarms anyway);
2. LAND was accepted but the vehicle is not down in time: LAND once more, wait again;
3. LAND refused, or still not down: the autopilot's own RTL (it flies home and lands
   there by itself), wait ``land_timeout_s`` again;
4. RTL refused too, or still not down: the app stops commanding; the autopilot's own
   failsafes fly the vehicle from here (offboard loss, COM_OBL_RC_ACT, once the
   setpoints stop when the app exits; data-link loss, NAV_DLL_ACT; low battery).

Its outcome is the summary's ``landing`` (``LANDED``, ``LANDED_BY_RTL``,
``RTL_UNCONFIRMED``, ``LEFT_TO_AUTOPILOT``); each escalation is a ``landing`` failsafe
record. Waits run on mission time and on the wall clock, whichever ends first (a cut
link freezes mission time).

``hold()`` stops offboard (mavsdk switches to HOLD) or commands HOLD, and waits for the
autopilot to report HOLD; False if it never does (the runner then lands).
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Awaitable, Callable

from companion.config import VehicleConfig
from companion.errors import VehicleError
from companion.mission.control import Control
from companion.vehicle.base import Vehicle
from companion.vehicle.state import HOLD, ON_GROUND

LANDED = "landed"
LANDED_BY_RTL = "landed_by_rtl"
RTL_UNCONFIRMED = "rtl_unconfirmed"
LEFT_TO_AUTOPILOT = "left_to_autopilot"

HOLD_CONFIRM_S = 5.0  # mission and wall seconds for the autopilot to report HOLD
POLL_S = 0.05


class Leaving:
    """Lands or holds the vehicle for the runner (``report``: a failsafe record, ``event``:
    an event record, ``progress``: the flight loop is alive, for systemd's watchdog)."""

    def __init__(
        self,
        vehicle: Vehicle,
        vc: VehicleConfig,
        control: Control,
        now_s: Callable[[], float],
        report: Callable[..., None],
        event: Callable[..., None],
        progress: Callable[[], None],
    ) -> None:
        self.vehicle = vehicle
        self.vc = vc
        self.control = control
        self._now_s = now_s
        self._report = report
        self._event = event
        self._progress = progress

    async def land(self) -> str:
        """Land, escalating as the module docstring says; how the vehicle was left."""
        sent = await self._command("land", self.vehicle.land)
        if sent and await self._on_ground():
            return await self._landed(LANDED)
        if sent:
            self._report("landing", "retry_land", height_m=self.vehicle.state.height_m)
            if await self._command("land", self.vehicle.land) and await self._on_ground():
                return await self._landed(LANDED)
        self._report("landing", "return_to_launch", land_sent=sent)
        if await self._command("return_to_launch", self.vehicle.return_to_launch):
            if await self._on_ground():
                return await self._landed(LANDED_BY_RTL)
            outcome = RTL_UNCONFIRMED
        else:
            outcome = LEFT_TO_AUTOPILOT
        state = self.vehicle.state
        self._report(
            "landing",
            "left_to_autopilot",
            outcome=outcome,
            mode=state.flight_mode,
            height_m=state.height_m,
        )
        return outcome

    async def hold(self) -> bool:
        """HOLD, confirmed: True once the autopilot reports it."""
        try:
            if self.control.offboard_engaged:
                await self.vehicle.stop_offboard()  # mavsdk switches to HOLD
            else:
                await self.vehicle.hold()
        except VehicleError as exc:
            self._event("command_failed", command="hold", error=str(exc))
        self.control.offboard_engaged = False
        if await self._until(lambda: self.vehicle.state.flight_mode == HOLD, HOLD_CONFIRM_S):
            return True
        if await self._command("hold", self.vehicle.hold) and await self._until(
            lambda: self.vehicle.state.flight_mode == HOLD, HOLD_CONFIRM_S
        ):
            return True
        self._report("hold", "not_confirmed", mode=self.vehicle.state.flight_mode)
        return False

    async def _command(self, what: str, call: Callable[[], Awaitable[None]]) -> bool:
        """``call()`` with ``command_retries`` retries; False if it was never accepted."""
        for attempt in range(1, self.vc.command_retries + 2):
            try:
                await call()
            except VehicleError as exc:
                self._event("command_failed", command=what, attempt=attempt, error=str(exc))
                self._progress()
                await asyncio.sleep(self.vc.command_retry_interval_s)
                continue
            self.control.offboard_engaged = False  # the autopilot flies a mode of its own now
            return True
        return False

    async def _on_ground(self) -> bool:
        """Wait up to ``land_timeout_s`` for the vehicle to be down."""
        state = self.vehicle.state
        if await self._until(
            lambda: state.landed_state == ON_GROUND and not state.in_air, self.vc.land_timeout_s
        ):
            return True
        self._event("land_timeout", height_m=state.height_m, mode=state.flight_mode)
        return False

    async def _until(self, done: Callable[[], bool], timeout_s: float) -> bool:
        """Wait for ``done()``, at most ``timeout_s`` of mission time or of wall time."""
        deadline_s = self._now_s() + timeout_s
        wall_deadline_s = time.monotonic() + timeout_s
        while not done():
            await asyncio.sleep(POLL_S)
            self._progress()
            if self._now_s() > deadline_s or time.monotonic() > wall_deadline_s:
                return False
        return True

    async def _landed(self, outcome: str) -> str:
        state = self.vehicle.state
        self._event("landed", x=state.x_m, y=state.y_m, by=outcome)
        if state.armed:
            try:
                await self.vehicle.disarm()
            except VehicleError as exc:  # PX4 auto-disarms after landing anyway
                self._event("command_failed", command="disarm", error=str(exc))
        self.control.airborne = False
        return outcome
