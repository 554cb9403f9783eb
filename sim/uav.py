"""The UAV of the batch runs: a point mass at constant speed with the battery of eqs. 13–16.

    E_m = e_m (Δd / v) (1 + η_w)                                          (eq. 13)
    E_p = e_p (Δd / v)                                                    (eq. 14)
    b(t) = b(t - 1) - (E_m + E_p)                                         (eq. 15)
    η_w = ‖v̂ − ŵ‖ / 2   [× ‖w‖ / v when scaled]                           (eq. 16, DESIGN.md)

η_w is the headwind share: 0 with the wind straight behind, 1 straight ahead, 1/√2
across. With ``wind_scaled`` (our default) it is multiplied by ‖w‖ / v, so a light wind
costs little and a wind as fast as the UAV doubles the motors' cost head-on. The paper's
"velocity is not affected by the wind" (section 4.2) holds: the wind only costs charge.
"""

from __future__ import annotations

import math

from companion.config import BatteryConfig


def headwind_share(
    heading_xy: tuple[float, float],
    wind_uv: tuple[float, float],
    speed_mps: float,
    *,
    scaled: bool,
) -> float:
    """η_w of eq. 16: ‖v̂ − ŵ‖ / 2, times ‖w‖ / speed_mps when scaled.

    v̂ and ŵ are the unit vectors of the heading and of the wind. A zero heading (not
    moving) or a calm (zero wind) gives 0. Unscaled the result is in [0, 1]; scaled it
    is in [0, ‖w‖ / speed].
    """
    hx, hy = heading_xy
    wu, wv = wind_uv
    h_norm = math.hypot(hx, hy)
    w_norm = math.hypot(wu, wv)
    if h_norm == 0.0 or w_norm == 0.0:
        return 0.0
    share = 0.5 * math.hypot(hx / h_norm - wu / w_norm, hy / h_norm - wv / w_norm)
    if scaled:
        if speed_mps <= 0.0:
            raise ValueError("speed_mps must be positive for a wind-scaled headwind share")
        share *= w_norm / speed_mps
    return share


class Battery:
    """State of charge b in [0, 1] (eq. 15); ``consume`` books one leg of flight."""

    def __init__(self, cfg: BatteryConfig, charge: float = 1.0) -> None:
        if not 0.0 <= charge <= 1.0:
            raise ValueError("charge must be in [0, 1]")
        self.cfg = cfg
        self._charge = float(charge)

    @property
    def charge(self) -> float:
        return self._charge

    def consume(
        self,
        distance_m: float,
        speed_mps: float,
        heading_xy: tuple[float, float],
        wind_uv: tuple[float, float],
    ) -> float:
        """Fly distance_m at speed_mps along heading_xy in wind_uv; the new charge.

        Eqs. 13–15; the charge never goes below 0.
        """
        if distance_m < 0.0:
            raise ValueError("distance_m must be non-negative")
        if speed_mps <= 0.0:
            raise ValueError("speed_mps must be positive")
        flight_s = distance_m / speed_mps  # Δd / v
        eta_w = headwind_share(heading_xy, wind_uv, speed_mps, scaled=self.cfg.wind_scaled)
        e_motor = self.cfg.e_motor_per_s * flight_s * (1.0 + eta_w)  # eq. 13
        e_platform = self.cfg.e_platform_per_s * flight_s  # eq. 14
        self._charge = max(0.0, self._charge - (e_motor + e_platform))  # eq. 15
        return self._charge


class PointMassUAV:
    """A point in the flight plane flying straight at constant speed (section 4.2)."""

    def __init__(self, x_m: float, y_m: float, speed_mps: float) -> None:
        if speed_mps <= 0.0:
            raise ValueError("speed_mps must be positive")
        self.x_m = float(x_m)
        self.y_m = float(y_m)
        self.speed_mps = float(speed_mps)

    @property
    def position(self) -> tuple[float, float]:
        return (self.x_m, self.y_m)

    def fly_towards(
        self, target_xy: tuple[float, float], dt_s: float
    ) -> tuple[float, tuple[float, float]]:
        """Move up to speed * dt towards the target; (distance flown, unit heading).

        Stops on the target; the heading is (0, 0) when already there.
        """
        dx, dy = target_xy[0] - self.x_m, target_xy[1] - self.y_m
        gap = math.hypot(dx, dy)
        if gap == 0.0:
            return 0.0, (0.0, 0.0)
        step = min(gap, self.speed_mps * dt_s)
        hx, hy = dx / gap, dy / gap
        if step >= gap:
            self.x_m, self.y_m = float(target_xy[0]), float(target_xy[1])
        else:
            self.x_m += hx * step
            self.y_m += hy * step
        return step, (hx, hy)
