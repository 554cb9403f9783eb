"""PX4's commander, reduced to what a companion computer meets: arming, modes, takeoff,
land, return, the offboard rules and their failsafe (the mode COM_OBL_RC_ACT names),
auto-disarm, battery warnings.

Timers are in simulated seconds (PX4's own clock): COM_OF_LOSS_T, COM_DISARM_LAND,
COM_DISARM_PRFLT. One exception keeps an unmodified MAVSDK client flying at a high speed
factor: a setpoint gap shorter than ``offboard_loss_min_wall_s`` of *wall* time never counts
as a loss, because MAVSDK streams setpoints at 20 Hz of wall time (at K = 5 PX4's 1 s would
be only 0.2 s of wall time, which a loaded machine can stall for).

Answers follow PX4's Commander.cpp: every refused arm / disarm / mode change / takeoff is
TEMPORARILY_REJECTED with a STATUSTEXT saying why; repeating an accepted request is accepted
again (MAVSDK retries commands whose ACK got lost).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum

from pymavlink.dialects.v20.development import (  # the values, from the dialect
    MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    MAV_RESULT_ACCEPTED,
    MAV_RESULT_DENIED,
    MAV_RESULT_TEMPORARILY_REJECTED,
    MAV_SEVERITY_CRITICAL,
    MAV_SEVERITY_INFO,
    MAV_SEVERITY_WARNING,
    MAV_STATE_ACTIVE,
    MAV_STATE_CRITICAL,
    MAV_STATE_STANDBY,
)

from sim.sitl.battery import Battery
from sim.sitl.dynamics import Limits, QballDynamics, Target
from sim.sitl.faults import FaultState
from sim.sitl.modes import Px4Mode
from sim.sitl.params import ParamTable

FORCE_MAGIC = 21196
AIRBORNE_ALTITUDE_M = 0.05
ARRIVED_M = 0.05
TAKEOFF_DONE_M = 0.02  # PX4 switches to loiter this close to the takeoff altitude

#: COM_OBL_RC_ACT -> the mode PX4's offboard-loss failsafe switches to (PX4's values; 6
#: terminate and 7 disarm are not simulated, the stand-in's parameter range stops at 5).
OFFBOARD_LOSS_ACTIONS: dict[int, tuple[Px4Mode, str]] = {
    0: (Px4Mode.POSCTL, "switching to Position mode"),
    1: (Px4Mode.ALTCTL, "switching to Altitude mode"),
    2: (Px4Mode.MANUAL, "switching to Manual mode"),
    3: (Px4Mode.RETURN_TO_LAUNCH, "returning to launch"),
    4: (Px4Mode.LAND, "landing"),
    5: (Px4Mode.HOLD, "holding"),
}


class LandedState(IntEnum):
    """MAV_LANDED_STATE."""

    UNDEFINED = 0
    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


@dataclass(frozen=True)
class Setpoint:
    target: Target
    sim_s: float
    wall_s: float


Announce = Callable[[int, str], None]


class CommanderCore:
    """What every flavour's commander shares: arming state, the land detector, the battery
    warnings and the estimate it holds at; the flavour adds its modes and rules."""

    def __init__(
        self,
        params: ParamTable,
        dynamics: QballDynamics,
        battery: Battery,
        faults: FaultState,
        home_ned: tuple[float, float, float],
        announce: Announce,
    ) -> None:
        self.params = params
        self.dyn = dynamics
        self.battery = battery
        self.faults = faults
        self.home_ned = home_ned
        self._announce = announce
        self.armed = False
        self.failsafe = False
        self.airborne = False
        self.ever_airborne = False
        self.armed_at_s = 0.0
        self.landed_at_s: float | None = None
        self.last_setpoint: Setpoint | None = None
        self.nan_setpoints = 0  # position setpoints with NaN in a used field (see protocol)
        self._hold: tuple[float, float, float] = self._estimate()
        self._battery_warned = 0  # 0 none, 1 low, 2 critical
        self._low_fraction = 0.15
        self._critical_fraction = 0.07
        self.ready_at_s = 0.0  # cold start: no position estimate (not armable) before this

    def estimator_ready(self, now_s: float) -> bool:
        """The estimator has a position (after the cold start)."""
        return now_s >= self.ready_at_s

    def battery_thresholds(self) -> tuple[float, float]:
        """(low, critical) charge fractions."""
        return self._low_fraction, self._critical_fraction

    def _battery_warnings(self) -> None:
        charge = self.battery.charge
        low, critical = self.battery_thresholds()
        if self._battery_warned < 2 and charge <= critical:
            self._battery_warned = 2
            self._announce(MAV_SEVERITY_CRITICAL, "Critical battery level! Landing advised")
        elif self._battery_warned < 1 and charge <= low:
            self._battery_warned = 1
            self._announce(MAV_SEVERITY_WARNING, "Low battery level! Return advised")

    def force_low_battery(self) -> None:
        """The low-battery fault: the charge drops just under the low threshold."""
        self.battery.charge = min(self.battery.charge, self.battery_thresholds()[0] - 1e-3)

    def battery_swapped(self) -> None:
        """A full battery again: the low / critical warnings may come again."""
        self._battery_warned = 0

    def _update_airborne(self, now_s: float) -> None:
        if not self.airborne and self.dyn.altitude_m > AIRBORNE_ALTITUDE_M:
            self.airborne = True
            self.ever_airborne = True
            self.landed_at_s = None
        elif self.airborne and self.dyn.on_ground and self.dyn.velocity[2] >= -0.01:
            self.airborne = False
            self.landed_at_s = now_s
            self._announce(MAV_SEVERITY_INFO, "Landing detected")

    def _estimate(self) -> tuple[float, float, float]:
        n, e, d = (float(v) for v in self.dyn.estimate)
        return n, e, d


class Commander(CommanderCore):
    """PX4: the vehicle's arming state and mode, driven by requests and by ``update``.

    ``sticky_offboard``: on disarm PX4 returns to the last mode the user chose that does not
    prevent arming (UserModeIntention's nav_state_after_disarming), so after landing from
    OFFBOARD it is in OFFBOARD again, and not armable without an offboard signal.
    """

    def __init__(
        self,
        params: ParamTable,
        dynamics: QballDynamics,
        battery: Battery,
        faults: FaultState,
        home_ned: tuple[float, float, float],
        announce: Announce,
        *,
        failsafe_sink_mps: float = 0.0,
        offboard_loss_min_wall_s: float = 0.3,
        sticky_offboard: bool = False,
        stale_takeoff_alt_m: float | None = None,
    ) -> None:
        super().__init__(params, dynamics, battery, faults, home_ned, announce)
        self._stale_takeoff_alt_m = stale_takeoff_alt_m
        self._sink_mps = failsafe_sink_mps
        self._loss_min_wall_s = offboard_loss_min_wall_s
        self._sticky = sticky_offboard
        self.mode = Px4Mode.HOLD  # PX4 boots in AUTO.LOITER
        self.intended_mode = Px4Mode.HOLD
        self.after_disarm_mode = Px4Mode.HOLD
        self._takeoff_target: tuple[float, float, float] = self._hold
        self._rtl_descending = False

    def battery_thresholds(self) -> tuple[float, float]:
        return self.params.get("BAT_LOW_THR"), self.params.get("BAT_CRIT_THR")

    # ---------------------------------------------------------------- derived state
    @property
    def limits(self) -> Limits:
        p = self.params
        return Limits(
            xy_speed_mps=p.get("MPC_XY_VEL_MAX"),
            up_speed_mps=p.get("MPC_Z_VEL_MAX_UP"),
            down_speed_mps=p.get("MPC_Z_VEL_MAX_DN"),
            yaw_rate_radps=math.radians(p.get("MPC_YAWRAUTO_MAX")),
        )

    def prearm_ok(self, now_s: float, wall_s: float) -> bool:
        """SYS_STATUS PREARM_CHECK health (MAVSDK is_armable): cleared during a failsafe, with
        a critical battery, and disarmed in OFFBOARD without an offboard signal (PX4's
        "No offboard signal" arming check)."""
        if self.failsafe or self.battery.charge <= self.params.get("BAT_CRIT_THR"):
            return False
        if not self.estimator_ready(now_s):
            return False
        return not (
            not self.armed
            and self.mode is Px4Mode.OFFBOARD
            and not self.setpoint_fresh(now_s, wall_s)
        )

    @property
    def system_status(self) -> int:
        if self.failsafe:
            return MAV_STATE_CRITICAL
        return MAV_STATE_ACTIVE if self.armed else MAV_STATE_STANDBY

    @property
    def landed_state(self) -> LandedState:
        # PX4 (EXTENDED_SYS_STATE): ON_GROUND while its land detector says landed, even in a
        # take-off; TAKEOFF once it flies towards the take-off setpoint.
        if not self.airborne:
            return LandedState.ON_GROUND
        if self.mode is Px4Mode.TAKEOFF and self.armed:
            return LandedState.TAKEOFF
        if self.mode is Px4Mode.LAND or (
            self.mode is Px4Mode.RETURN_TO_LAUNCH and self._rtl_descending
        ):
            return LandedState.LANDING
        return LandedState.IN_AIR

    def setpoint_fresh(self, now_s: float, wall_s: float) -> bool:
        sp = self.last_setpoint
        if sp is None:
            return False
        return (
            now_s - sp.sim_s <= self.params.get("COM_OF_LOSS_T")
            or wall_s - sp.wall_s <= self._loss_min_wall_s
        )

    # ---------------------------------------------------------------- requests
    def request_arm(self, now_s: float, wall_s: float) -> int:
        if self.armed:
            return MAV_RESULT_ACCEPTED
        if self.faults.take_rejection("arm"):
            return self._deny("Arming denied: injected fault")
        if self.failsafe:
            return self._deny("Arming denied: failsafe active")
        if self.battery.charge <= self.params.get("BAT_CRIT_THR"):
            return self._deny("Arming denied: battery critically low")
        if self.airborne:
            return self._deny("Arming denied: not landed")
        if not self.estimator_ready(now_s):
            return self._deny("Arming denied: no valid position estimate")
        if self.mode is Px4Mode.OFFBOARD and not self.setpoint_fresh(now_s, wall_s):
            return self._deny("Arming denied: no offboard signal")
        self.armed = True
        self.armed_at_s = now_s
        self.ever_airborne = False
        self.landed_at_s = None
        self._hold = self._estimate()
        self._announce(MAV_SEVERITY_INFO, "Armed by external command")
        return MAV_RESULT_ACCEPTED

    def request_disarm(self, force: bool) -> int:
        if not self.armed:
            return MAV_RESULT_ACCEPTED
        if self.airborne and not force:
            return self._deny("Disarming denied: not landed")
        self._disarm("Disarmed by external command")
        return MAV_RESULT_ACCEPTED

    #: The horizontal speed limit's parameter and its unit in m/s (DO_CHANGE_SPEED sets it).
    speed_param = ("MPC_XY_VEL_MAX", 1.0)

    def request_mode_command(self, p: list[float], now_s: float, wall_s: float) -> int:
        """DO_SET_MODE: p1 base mode (CUSTOM_MODE_ENABLED needed), p2 main, p3 sub mode."""
        if not all(math.isfinite(v) for v in p[:3]):
            return MAV_RESULT_DENIED
        if not int(p[0]) & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return MAV_RESULT_DENIED
        if not (0 <= p[1] < 256 and 0 <= p[2] < 256):
            return MAV_RESULT_DENIED
        mode = Px4Mode.from_main_sub(int(p[1]), int(p[2]))
        if mode is None:
            return MAV_RESULT_DENIED
        return self.request_mode(mode, now_s, wall_s)

    def request_takeoff_command(self, p7: float, origin_alt_m: float) -> int:
        """NAV_TAKEOFF: PX4 reads a finite param7 as the AMSL altitude, NaN: MIS_TAKEOFF_ALT."""
        alt = p7 if math.isfinite(p7) and abs(p7) < 1e5 else None
        return self.request_takeoff(alt, origin_alt_m)

    def mode_by_name(self, name: str) -> Px4Mode:
        return Px4Mode[name]

    def request_mode(self, mode: Px4Mode, now_s: float, wall_s: float) -> int:
        if mode is Px4Mode.OFFBOARD:
            return self._request_offboard(now_s, wall_s)
        if mode is Px4Mode.HOLD:
            self._enter(Px4Mode.HOLD)
            return MAV_RESULT_ACCEPTED
        if mode is Px4Mode.LAND:
            return self.request_land()
        if mode is Px4Mode.TAKEOFF:
            return self.request_takeoff(None)
        if mode is Px4Mode.RETURN_TO_LAUNCH:
            return self.request_rtl()
        if mode is self.mode:
            return MAV_RESULT_ACCEPTED
        if mode.is_pilot_mode:
            return self._deny("Switching to mode denied: no manual control input")
        if mode is Px4Mode.MISSION:
            return self._deny("Switching to mode denied: no valid mission")
        return self._deny("Switching to mode denied: not available")

    def _request_offboard(self, now_s: float, wall_s: float) -> int:
        if self.mode is Px4Mode.OFFBOARD and self.intended_mode is Px4Mode.OFFBOARD:
            return MAV_RESULT_ACCEPTED
        if self.faults.take_rejection("offboard"):
            return self._deny("Switching to Offboard denied: injected fault")
        if not self.setpoint_fresh(now_s, wall_s):
            return self._deny("Switching to Offboard is currently not available")
        self._enter(Px4Mode.OFFBOARD)
        return MAV_RESULT_ACCEPTED

    def request_takeoff(self, altitude_amsl_m: float | None, home_alt_amsl_m: float = 0.0) -> int:
        if not self.armed:
            return self._deny("Takeoff denied: disarmed")
        if self.mode is Px4Mode.TAKEOFF:
            return MAV_RESULT_ACCEPTED
        if altitude_amsl_m is not None and math.isfinite(altitude_amsl_m):
            down = -(altitude_amsl_m - home_alt_amsl_m)
        elif self._stale_takeoff_alt_m is not None:  # the navigator's old copy (see options)
            down = self.home_ned[2] - self._stale_takeoff_alt_m
        else:
            down = self.home_ned[2] - self.params.get("MIS_TAKEOFF_ALT")
        est = self._estimate()
        self._takeoff_target = (est[0], est[1], min(down, est[2]))
        self._set_mode(Px4Mode.TAKEOFF)
        self._announce(MAV_SEVERITY_INFO, "Takeoff detected" if self.airborne else "Taking off")
        return MAV_RESULT_ACCEPTED

    def request_land(self) -> int:
        if self.faults.take_rejection("land"):
            return self._deny("Landing denied: injected fault")
        if self.mode is not Px4Mode.LAND:
            self._hold = self._estimate()
            self._set_mode(Px4Mode.LAND)
            if self.airborne:
                self._announce(MAV_SEVERITY_INFO, "Landing at current position")
        return MAV_RESULT_ACCEPTED

    def request_rtl(self) -> int:
        if self.faults.take_rejection("rtl"):
            return self._deny("Return denied: injected fault")
        if not self.armed or not self.airborne:
            return self._deny("Return denied: not in air")
        if self.mode is not Px4Mode.RETURN_TO_LAUNCH:
            self._hold = self._estimate()
            self._rtl_descending = False
            self._set_mode(Px4Mode.RETURN_TO_LAUNCH)
            self._announce(MAV_SEVERITY_INFO, "Returning to launch")
        return MAV_RESULT_ACCEPTED

    def request_reposition(self, target_ned: tuple[float, float, float]) -> int:
        """DO_REPOSITION: hold at a new point (NaN down = keep the height), like PX4's goto."""
        if not self.armed or not self.airborne:
            return self._deny("Reposition denied: not in air")
        n, e, d = target_ned
        self._enter(Px4Mode.HOLD, hold=(n, e, d if math.isfinite(d) else self._estimate()[2]))
        return MAV_RESULT_ACCEPTED

    def pilot_takeover(self, mode: Px4Mode) -> None:
        """A pilot (RC) switched mode: PX4 follows at once and stays there."""
        self._enter(mode)
        self._announce(MAV_SEVERITY_WARNING, f"Pilot took over: {mode.name}")

    def on_setpoint(self, target: Target, now_s: float, wall_s: float) -> None:
        self.last_setpoint = Setpoint(target, now_s, wall_s)
        if self.failsafe and self.intended_mode is Px4Mode.OFFBOARD:
            # PX4 keeps the user intention and returns to OFFBOARD by itself.
            self.failsafe = False
            self._set_mode(Px4Mode.OFFBOARD)
            self._announce(MAV_SEVERITY_INFO, "Failsafe deactivated: offboard signal regained")

    # ---------------------------------------------------------------- time
    def update(self, now_s: float, wall_s: float) -> None:
        """Advance PX4's timers and phase logic (call after each dynamics step)."""
        self._update_airborne(now_s)
        if self.armed:
            if (
                self.mode is Px4Mode.OFFBOARD
                and self.intended_mode is Px4Mode.OFFBOARD
                and not self.setpoint_fresh(now_s, wall_s)
            ):
                self._offboard_lost()
            if self.mode is Px4Mode.TAKEOFF:
                if abs(self.dyn.estimate[2] - self._takeoff_target[2]) < TAKEOFF_DONE_M:
                    self._enter(Px4Mode.HOLD, hold=self._takeoff_target)
            elif self.mode is Px4Mode.RETURN_TO_LAUNCH and not self._rtl_descending:
                est = self.dyn.estimate
                if math.hypot(est[0] - self.home_ned[0], est[1] - self.home_ned[1]) < ARRIVED_M:
                    self._rtl_descending = True
            self._auto_disarm(now_s)
        elif self.mode in _PREVENT_ARMING:
            self._enter(self.after_disarm_mode if self._sticky else Px4Mode.HOLD)
        self._battery_warnings()

    def _offboard_lost(self) -> None:
        """PX4's offboard-loss failsafe: the mode COM_OBL_RC_ACT names (the user's intention,
        OFFBOARD, is kept: setpoints coming back return the vehicle to it)."""
        mode, what = OFFBOARD_LOSS_ACTIONS[int(self.params.get("COM_OBL_RC_ACT"))]
        self._hold = self._estimate()
        self._rtl_descending = False
        self.failsafe = True
        self._set_mode(mode)
        self._announce(MAV_SEVERITY_CRITICAL, f"Failsafe activated: {what}")

    def _auto_disarm(self, now_s: float) -> None:
        if self.airborne:
            return
        if self.mode is Px4Mode.LAND and self.landed_at_s is None:
            self.landed_at_s = now_s  # LAND on the ground: the land detector says landed
        disarm_land_s = self.params.get("COM_DISARM_LAND")
        preflight_s = self.params.get("COM_DISARM_PRFLT")
        if self.landed_at_s is not None and disarm_land_s > 0.0:
            if now_s - self.landed_at_s >= disarm_land_s:
                self._disarm("Disarmed by landing")
        elif (
            not self.ever_airborne
            and preflight_s > 0.0
            and self.mode is not Px4Mode.TAKEOFF
            and now_s - self.armed_at_s >= preflight_s
        ):
            self._disarm("Disarmed by auto preflight disarming")

    # ---------------------------------------------------------------- control
    def control_target(self) -> Target | None:
        """What the position controller tracks now (None: motors off)."""
        if not self.armed:
            return None
        mode = self.mode
        if mode is Px4Mode.OFFBOARD and self.last_setpoint is not None:
            return self.last_setpoint.target
        if mode is Px4Mode.TAKEOFF:
            return Target(position_ned=self._takeoff_target)
        land_mps = min(self.params.get("MPC_LAND_SPEED"), self.limits.down_speed_mps)
        if mode is Px4Mode.LAND or (mode is Px4Mode.RETURN_TO_LAUNCH and self._rtl_descending):
            n, e, _ = self._hold if mode is Px4Mode.LAND else self.home_ned
            return Target(position_ned=(n, e, math.nan), velocity_ned=(0.0, 0.0, land_mps))
        if mode is Px4Mode.RETURN_TO_LAUNCH:
            return Target(position_ned=(self.home_ned[0], self.home_ned[1], self._hold[2]))
        if mode.is_pilot_mode and self._sink_mps > 0.0:
            n, e, _ = self._hold
            return Target(position_ned=(n, e, math.nan), velocity_ned=(0.0, 0.0, self._sink_mps))
        return Target(position_ned=self._hold)

    # ---------------------------------------------------------------- helpers
    def _deny(self, text: str) -> int:
        self._announce(MAV_SEVERITY_CRITICAL, text)
        return MAV_RESULT_TEMPORARILY_REJECTED

    def _set_mode(self, mode: Px4Mode) -> None:
        self.mode = mode

    def _enter(self, mode: Px4Mode, hold: tuple[float, float, float] | None = None) -> None:
        """A user-chosen mode: both the mode and the intention; clears a failsafe."""
        if hold is not None:
            self._hold = hold
        elif mode is not self.mode:
            self._hold = self._estimate()
        self.failsafe = False
        self.intended_mode = mode
        if mode not in _PREVENT_ARMING:
            self.after_disarm_mode = mode
        self._set_mode(mode)

    def _disarm(self, text: str) -> None:
        self.armed = False
        self.failsafe = False
        if self._sticky:
            self._enter(self.after_disarm_mode)
        elif self.mode in _PREVENT_ARMING:
            self._enter(Px4Mode.HOLD)
        self._announce(MAV_SEVERITY_INFO, text)


#: PX4 modes that prevent arming (and so are never returned to after a disarm).
_PREVENT_ARMING = frozenset({Px4Mode.LAND, Px4Mode.TAKEOFF, Px4Mode.RETURN_TO_LAUNCH})
