"""Qball-like vehicle dynamics: a point mass with a P position loop and first-order response.

Per step of dt (simulated seconds), for position target p*, velocity feed-forward v_ff:

    v_cmd = v_ff + K_p (p* - p), its horizontal norm capped at the autopilot's speed limit
            (PX4 MPC_XY_VEL_MAX / ArduPilot WPNAV_SPEED), vertical at the climb/sink limits
    v    <- v + (v_cmd + j - v) (1 - exp(-dt / tau))       first-order response, time constant tau
    p    <- p + v dt
    j    <- j - j dt / tau_j + sigma_j sqrt(2 dt / tau_j) n,   n ~ N(0, I)   (tracking jitter, OU)
    yaw  <- yaw + clip(K_psi wrap(yaw* - yaw), +-15 deg/s) dt

The ground is down = 0 (z up is negative down): the vehicle cannot go below it and does not
slide on it. The position the autopilot *reports* is the true one plus white noise of std
``position_noise_m`` plus a slow error (the estimate offset: position glitches, a height
bias from boot, and with ``gps_error_m`` > 0 a GPS-like error wandering as an OU process of
that std per horizontal axis and correlation time ``gps_error_tau_s``); the controller acts
on the estimate without the white noise, so a slow error moves the real vehicle (as an EKF
error or reset does).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

GROUND_TOLERANCE_M = 0.01
_YAW_GAIN_PER_S = 2.0


@dataclass(frozen=True)
class Limits:
    xy_speed_mps: float
    up_speed_mps: float
    down_speed_mps: float
    yaw_rate_radps: float


@dataclass(frozen=True)
class Target:
    """What the controller tracks. NaN in ``position_ned`` = that axis is not position-held."""

    position_ned: tuple[float, float, float] | None = None
    velocity_ned: tuple[float, float, float] | None = None
    yaw_rad: float | None = None
    yaw_rate_radps: float | None = None


@dataclass(frozen=True)
class DynamicsParams:
    response_time_s: float
    position_gain_per_s: float
    position_noise_m: float
    tracking_jitter_mps: float
    jitter_tau_s: float
    gps_error_m: float = 0.0
    gps_error_tau_s: float = 30.0


def wrap_pi(angle_rad: float) -> float:
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


class QballDynamics:
    """True state (NED, m, m/s, rad) and the estimate the autopilot reports."""

    def __init__(
        self,
        params: DynamicsParams,
        rng: np.random.Generator,
        start_ned: tuple[float, float, float],
        yaw_rad: float = 0.0,
    ) -> None:
        self.params = params
        self._rng = rng
        self.position = np.array(start_ned, dtype=float)
        self.velocity = np.zeros(3)
        self.acceleration = np.zeros(3)
        self.yaw_rad = float(yaw_rad)
        self.yaw_rate_radps = 0.0
        self._jitter = np.zeros(3)
        self.estimate_offset = np.zeros(3)
        self.gps_error = np.zeros(3)
        if params.gps_error_m > 0.0:  # start in the stationary distribution
            self.gps_error[:2] = rng.standard_normal(2) * params.gps_error_m
        self.estimate = self.position + self.gps_error

    @property
    def slow_error(self) -> np.ndarray:
        """Estimate minus truth without the white noise (what the controller is fooled by)."""
        return self.estimate_offset + self.gps_error

    @property
    def altitude_m(self) -> float:
        return -float(self.position[2])

    @property
    def on_ground(self) -> bool:
        return self.position[2] >= -GROUND_TOLERANCE_M

    def glitch(self, north_m: float, east_m: float) -> None:
        """The position estimate jumps (the true vehicle does not)."""
        self.estimate_offset[:2] += (north_m, east_m)
        self.estimate = self.position + self.slow_error

    def step(self, dt_s: float, target: Target | None, limits: Limits, motors_on: bool) -> None:
        if dt_s <= 0.0:
            return
        p = self.params
        v_before = self.velocity.copy()
        if not motors_on:
            # Disarmed (or killed): on the ground it sits; in the air it falls.
            self.velocity[:2] = 0.0
            if self.on_ground:
                self.velocity[2] = 0.0
                self.position[2] = 0.0
            else:
                self.velocity[2] = min(self.velocity[2] + 9.81 * dt_s, 5.0)
            self._jitter[:] = 0.0
        else:
            v_cmd = self._velocity_command(target, limits)
            airborne = not self.on_ground
            if airborne and p.tracking_jitter_mps > 0.0:
                a = dt_s / p.jitter_tau_s
                self._jitter += -self._jitter * a + p.tracking_jitter_mps * math.sqrt(
                    2.0 * a
                ) * self._rng.standard_normal(3)
                self._jitter[2] *= 0.3  # vertical holds better than horizontal
            else:
                self._jitter[:] = 0.0
            blend = 1.0 - math.exp(-dt_s / p.response_time_s)
            self.velocity += (v_cmd + self._jitter - self.velocity) * blend
            self._step_yaw(dt_s, target, limits)
        self.position += self.velocity * dt_s
        if self.position[2] > 0.0:  # the ground
            self.position[2] = 0.0
            self.velocity[2] = min(self.velocity[2], 0.0)
        if self.on_ground and self.velocity[2] >= 0.0:
            self.velocity[:2] = 0.0
        self.acceleration = (self.velocity - v_before) / dt_s
        if p.gps_error_m > 0.0:
            a = dt_s / p.gps_error_tau_s
            self.gps_error[:2] += -self.gps_error[:2] * a + p.gps_error_m * math.sqrt(
                2.0 * a
            ) * self._rng.standard_normal(2)
        noise = (
            self._rng.standard_normal(3) * p.position_noise_m
            if p.position_noise_m > 0.0
            else np.zeros(3)
        )
        self.estimate = self.position + self.slow_error + noise

    def _velocity_command(self, target: Target | None, limits: Limits) -> np.ndarray:
        v_cmd = np.zeros(3)
        if target is not None:
            if target.velocity_ned is not None:
                v_cmd += np.nan_to_num(np.asarray(target.velocity_ned, dtype=float))
            if target.position_ned is not None:
                # The loop closes on the estimate, as the real position controller does.
                err = np.asarray(target.position_ned, dtype=float) - (
                    self.position + self.slow_error
                )
                v_cmd += np.nan_to_num(err) * self.params.position_gain_per_s
        horizontal = math.hypot(float(v_cmd[0]), float(v_cmd[1]))
        if horizontal > limits.xy_speed_mps:
            v_cmd[:2] *= limits.xy_speed_mps / horizontal
        v_cmd[2] = float(np.clip(v_cmd[2], -limits.up_speed_mps, limits.down_speed_mps))
        return v_cmd

    def _step_yaw(self, dt_s: float, target: Target | None, limits: Limits) -> None:
        rate = 0.0
        if target is not None and target.yaw_rad is not None and math.isfinite(target.yaw_rad):
            rate = _YAW_GAIN_PER_S * wrap_pi(target.yaw_rad - self.yaw_rad)
        elif target is not None and target.yaw_rate_radps is not None:
            rate = target.yaw_rate_radps if math.isfinite(target.yaw_rate_radps) else 0.0
        rate = max(-limits.yaw_rate_radps, min(limits.yaw_rate_radps, rate))
        self.yaw_rate_radps = rate
        self.yaw_rad = wrap_pi(self.yaw_rad + rate * dt_s)
