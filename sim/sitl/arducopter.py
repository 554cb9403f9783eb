"""ArduCopter 4.6's rules, reduced to what a companion computer meets (what real ArduCopter
4.6.2 SITL did under an unmodified mavsdk 4.1 client; shared/REAL_AUTOPILOTS.md):

* boots in STABILIZE, disarmed; no position estimate until the cold start is over
  (``ready_at_s``; real: about 42 s to mavsdk's health all true), so no position modes
  (GUIDED, LOITER, BRAKE, RTL) and no arming in them before that; the pre-arm checks pass
  earlier (at 3/4 of it), so arming in STABILIZE can succeed before a takeoff can (as
  measured: "arming can succeed before takeoff is possible");
* arming: refused with MAV_RESULT_FAILED and a STATUSTEXT "Arm: ..." (too early, in a mode
  that does not allow arming: LAND, RTL, BRAKE, AUTO); mavsdk's ``arm()`` switches to
  GUIDED only for its takeoff (mavsdk 4.1 sends the arm as is in STABILIZE; before an arm
  in LAND or RTL it sets BRAKE, which ArduCopter does not arm in: ModeBrake::allows_arming);
* GUIDED: NAV_TAKEOFF (param7 = height above home, m) lifts off and the mode stays GUIDED;
  position setpoints are followed in GUIDED only (ignored in any other mode), and on the
  ground only after a takeoff: a climb by setpoint from the ground never lifts off
  (ModeGuided runs "make_safe_ground_handling" while land_complete);
* auto-disarm DISARM_DELAY s (10) after arming or landing while still on the ground;
* LAND descends at LAND_SPEED (cm/s) and disarms once the land detector says landed
  (1 s on the ground), staying in LAND; RTL returns at max(RTL_ALT, current height), then
  lands the same way; BRAKE and LOITER hold where they are (mavsdk's hold / offboard stop);
* no offboard-loss failsafe: a position target is held until the next one;
* refusals are MAV_RESULT_FAILED (ArduPilot's answer to a refused arm, mode or takeoff).
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20.development import (  # the values, from the dialect
    MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    MAV_RESULT_ACCEPTED,
    MAV_RESULT_DENIED,
    MAV_RESULT_FAILED,
    MAV_SEVERITY_CRITICAL,
    MAV_SEVERITY_INFO,
    MAV_SEVERITY_WARNING,
    MAV_STATE_ACTIVE,
    MAV_STATE_CRITICAL,
    MAV_STATE_STANDBY,
)

from sim.sitl.battery import Battery
from sim.sitl.commander import (
    ARRIVED_M,
    TAKEOFF_DONE_M,
    Announce,
    CommanderCore,
    LandedState,
    Setpoint,
)
from sim.sitl.copter_modes import CopterMode
from sim.sitl.dynamics import Limits, QballDynamics, Target
from sim.sitl.faults import FaultState
from sim.sitl.params import ParamTable

LAND_DETECT_S = 1.0  # ArduCopter's land detector: this long on the ground = landed
_GROUND_IDLE = Target(velocity_ned=(0.0, 0.0, 0.3))  # motors spinning, pressed to the ground


class ArduCommander(CommanderCore):
    """ArduCopter: arming state and mode, driven by requests and by ``update``."""

    #: The horizontal speed limit's parameter and its unit in m/s (WPNAV_SPEED is cm/s).
    speed_param = ("WPNAV_SPEED", 0.01)

    def __init__(
        self,
        params: ParamTable,
        dynamics: QballDynamics,
        battery: Battery,
        faults: FaultState,
        home_ned: tuple[float, float, float],
        announce: Announce,
        *,
        battery_low: float = 0.15,
        battery_critical: float = 0.07,
    ) -> None:
        super().__init__(params, dynamics, battery, faults, home_ned, announce)
        self._low_fraction = battery_low
        self._critical_fraction = battery_critical
        self.mode = CopterMode.STABILIZE
        self.land_complete = True  # ArduCopter's ap.land_complete
        self._taking_off = False
        self._takeoff_target: tuple[float, float, float] = self._hold
        self._guided_since_s = -math.inf
        self._rtl_phase = "climb"  # climb, return, descend
        self._rtl_alt_down = 0.0
        self._ground_since_s = 0.0  # for DISARM_DELAY

    # ---------------------------------------------------------------- derived state
    @property
    def intended_mode(self) -> CopterMode:
        return self.mode

    @property
    def limits(self) -> Limits:
        p = self.params
        yaw = p.get("ATC_RATE_Y_MAX")
        return Limits(
            xy_speed_mps=p.get("WPNAV_SPEED") / 100.0,
            up_speed_mps=p.get("WPNAV_SPEED_UP") / 100.0,
            down_speed_mps=p.get("WPNAV_SPEED_DN") / 100.0,
            yaw_rate_radps=math.radians(yaw) if yaw > 0.0 else math.pi,
        )

    def prearm_ok(self, now_s: float, wall_s: float) -> bool:
        """SYS_STATUS PREARM_CHECK health: the pre-arm checks pass (3/4 into the cold start),
        the battery is fine."""
        prearm_at_s = 0.75 * self.ready_at_s
        return now_s >= prearm_at_s and self.battery.charge > self._critical_fraction

    @property
    def system_status(self) -> int:
        if self.failsafe:
            return MAV_STATE_CRITICAL
        return MAV_STATE_STANDBY if self.land_complete else MAV_STATE_ACTIVE

    @property
    def landed_state(self) -> LandedState:
        if self._taking_off and self.armed:
            return LandedState.TAKEOFF
        if self.land_complete:
            return LandedState.ON_GROUND
        if self.mode is CopterMode.LAND or (
            self.mode is CopterMode.RTL and self._rtl_phase == "descend"
        ):
            return LandedState.LANDING
        return LandedState.IN_AIR

    def mode_by_name(self, name: str) -> CopterMode:
        return CopterMode[name]

    # ---------------------------------------------------------------- requests
    def request_arm(self, now_s: float, wall_s: float) -> int:
        if self.armed:
            return MAV_RESULT_ACCEPTED
        if self.faults.take_rejection("arm"):
            return self._deny("Arm: injected fault")
        if not self.prearm_ok(now_s, wall_s):
            if self.battery.charge <= self._critical_fraction:
                return self._deny("Arm: Battery below minimum arming voltage")
            return self._deny("Arm: EKF3 still initialising")
        if self.mode.needs_position and not self.estimator_ready(now_s):
            return self._deny("Arm: Need Position Estimate")
        if not self.mode.allows_arming:
            return self._deny("Arm: Mode not armable")
        self.armed = True
        self.armed_at_s = self._ground_since_s = now_s
        self.ever_airborne = False
        self.land_complete = True
        self.landed_at_s = None
        self._hold = self._estimate()
        self._announce(MAV_SEVERITY_INFO, "Arming motors")
        return MAV_RESULT_ACCEPTED

    def request_disarm(self, force: bool) -> int:
        if not self.armed:
            return MAV_RESULT_ACCEPTED
        if not self.land_complete and not force:
            return self._deny("Disarm: not landed")
        self._disarm("Disarming motors")
        return MAV_RESULT_ACCEPTED

    def request_mode_command(self, p: list[float], now_s: float, wall_s: float) -> int:
        """DO_SET_MODE: p1 with CUSTOM_MODE_ENABLED, p2 the ArduCopter mode number."""
        if not (math.isfinite(p[0]) and math.isfinite(p[1])):
            return MAV_RESULT_DENIED
        if not int(p[0]) & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED or not 0 <= p[1] < 256:
            return MAV_RESULT_DENIED
        mode = CopterMode.from_number(int(p[1]))
        if mode is None:
            return self._deny(f"Mode change to {int(p[1])} failed: unknown mode")
        return self.request_mode(mode, now_s)

    def request_mode(self, mode: CopterMode, now_s: float) -> int:
        if mode is self.mode:
            return MAV_RESULT_ACCEPTED
        if mode.needs_position and not self.estimator_ready(now_s):
            return self._deny(f"Mode change to {mode.name} failed: requires position")
        if mode is CopterMode.AUTO:
            return self._deny("Mode change to AUTO failed: no mission")
        if mode is CopterMode.SMART_RTL:
            return self._deny("Mode change to SMART_RTL failed: no path")
        if mode is CopterMode.RTL and not self.armed:
            return self._deny("Mode change to RTL failed: not armed")
        self._enter(mode)
        return MAV_RESULT_ACCEPTED

    def request_takeoff_command(self, p7: float, origin_alt_m: float) -> int:
        """NAV_TAKEOFF: param7 is the height above home (m), in GUIDED, armed, landed."""
        if not (math.isfinite(p7) and 0.0 < p7 < 1e4):
            return MAV_RESULT_FAILED
        if not self.armed or self.mode is not CopterMode.GUIDED or not self.land_complete:
            return MAV_RESULT_FAILED
        est = self._estimate()
        self._takeoff_target = (est[0], est[1], self.home_ned[2] - p7)
        self._taking_off = True
        self.land_complete = False
        self.last_setpoint = None
        self._announce(MAV_SEVERITY_INFO, f"Takeoff to {p7:.2f} m")
        return MAV_RESULT_ACCEPTED

    def request_land(self) -> int:
        if self.mode is not CopterMode.LAND:
            self._enter(CopterMode.LAND)
        return MAV_RESULT_ACCEPTED

    def request_rtl(self) -> int:
        if not self.armed:
            return self._deny("Mode change to RTL failed: not armed")
        if self.mode is not CopterMode.RTL:
            self._enter(CopterMode.RTL)
        return MAV_RESULT_ACCEPTED

    def request_reposition(self, target_ned: tuple[float, float, float]) -> int:
        """DO_REPOSITION (with the change-mode flag, as mavsdk sends it): GUIDED to a point."""
        if not self.armed or self.land_complete:
            return MAV_RESULT_DENIED
        n, e, d = target_ned
        self._enter(CopterMode.GUIDED)
        self._hold = (n, e, d if math.isfinite(d) else self._estimate()[2])
        return MAV_RESULT_ACCEPTED

    def pilot_takeover(self, mode: CopterMode) -> None:
        """A pilot (RC) switched mode: ArduCopter follows at once and stays there."""
        self._enter(mode)
        self._announce(MAV_SEVERITY_WARNING, f"Pilot took over: {mode.name}")

    def on_setpoint(self, target: Target, now_s: float, wall_s: float) -> None:
        """A position/velocity target: ArduCopter takes it in GUIDED only."""
        if self.mode is CopterMode.GUIDED:
            self.last_setpoint = Setpoint(target, now_s, wall_s)
            if self._taking_off:
                self._taking_off = False  # the target replaces the takeoff (guided pos)

    # ---------------------------------------------------------------- time
    def update(self, now_s: float, wall_s: float) -> None:
        self._update_airborne(now_s)
        if self.armed:
            self._update_armed(now_s)
        self._battery_warnings()

    def _update_armed(self, now_s: float) -> None:
        if self.airborne:
            self._ground_since_s = now_s
        touched_down = self.landed_at_s is not None and now_s - self.landed_at_s >= LAND_DETECT_S
        if not self.land_complete and not self._taking_off and touched_down:
            self.land_complete = True
            self._ground_since_s = now_s
        on_ground_s = now_s - self._ground_since_s
        if self.land_complete and self.mode in (CopterMode.LAND, CopterMode.RTL):
            if on_ground_s >= LAND_DETECT_S or touched_down:
                self._disarm("Disarming motors: landed")
            return
        climbed = abs(self.dyn.estimate[2] - self._takeoff_target[2]) < TAKEOFF_DONE_M
        if self._taking_off and climbed:
            self._taking_off = False
            self._hold = self._takeoff_target
        if self.mode is CopterMode.RTL:
            self._update_rtl()
        delay = self.params.get("DISARM_DELAY")
        if self.land_complete and delay > 0 and on_ground_s >= delay:
            self._disarm("Disarming motors: auto disarm")

    def _update_rtl(self) -> None:
        est = self.dyn.estimate
        if self._rtl_phase == "climb" and est[2] <= self._rtl_alt_down + TAKEOFF_DONE_M:
            self._rtl_phase = "return"
        home_dist = math.hypot(est[0] - self.home_ned[0], est[1] - self.home_ned[1])
        if self._rtl_phase == "return" and home_dist < ARRIVED_M:
            self._rtl_phase = "descend"

    # ---------------------------------------------------------------- control
    def control_target(self) -> Target | None:
        """What the position controller tracks now (None: motors off)."""
        if not self.armed:
            return None
        if self.land_complete and not self._taking_off:
            return _GROUND_IDLE
        if self._taking_off:
            return Target(position_ned=self._takeoff_target)
        mode = self.mode
        land_mps = self.params.get("LAND_SPEED") / 100.0
        if mode is CopterMode.GUIDED and self.last_setpoint is not None:
            return self.last_setpoint.target
        if mode is CopterMode.LAND:
            n, e, _ = self._hold
            return Target(position_ned=(n, e, math.nan), velocity_ned=(0.0, 0.0, land_mps))
        if mode is CopterMode.RTL:
            hn, he, _ = self.home_ned
            if self._rtl_phase == "descend":
                return Target(position_ned=(hn, he, math.nan), velocity_ned=(0.0, 0.0, land_mps))
            if self._rtl_phase == "climb":
                return Target(position_ned=(self._hold[0], self._hold[1], self._rtl_alt_down))
            return Target(position_ned=(hn, he, self._rtl_alt_down))
        return Target(position_ned=self._hold)

    # ---------------------------------------------------------------- helpers
    def _deny(self, text: str) -> int:
        self._announce(MAV_SEVERITY_CRITICAL, text)
        return MAV_RESULT_FAILED

    def _enter(self, mode: CopterMode) -> None:
        self._hold = self._estimate()
        if mode is CopterMode.GUIDED:
            self.last_setpoint = None  # targets sent before GUIDED were ignored
        if mode is CopterMode.RTL:
            rtl_alt_m = self.params.get("RTL_ALT") / 100.0
            self._rtl_alt_down = min(self._hold[2], self.home_ned[2] - rtl_alt_m)
            self._rtl_phase = "climb"
        if mode is not CopterMode.GUIDED:
            self._taking_off = False
        self.failsafe = False
        self.mode = mode
        self._announce(MAV_SEVERITY_INFO, f"Mode {mode.name}")

    def _disarm(self, text: str) -> None:
        self.armed = False
        self.failsafe = False
        self._taking_off = False
        self.land_complete = True
        self._announce(MAV_SEVERITY_INFO, text)
