"""The UAV model (sim/uav.py): eq. 16's headwind share and the battery of eqs. 13–15."""

from __future__ import annotations

import math

import pytest

from companion.config import BatteryConfig
from sim.uav import Battery, PointMassUAV, headwind_share


def test_headwind_share_is_zero_behind_one_ahead_and_a_root_half_across() -> None:
    east = (1.0, 0.0)
    assert headwind_share(east, (0.3, 0.0), 0.15, scaled=False) == pytest.approx(0.0)
    assert headwind_share(east, (-0.3, 0.0), 0.15, scaled=False) == pytest.approx(1.0)
    assert headwind_share(east, (0.0, 0.3), 0.15, scaled=False) == pytest.approx(math.sqrt(0.5))


def test_scaled_headwind_share_grows_with_wind_speed_over_uav_speed() -> None:
    # headwind at half the UAV's speed: 1 * 0.075 / 0.15
    assert headwind_share((0.0, 2.0), (0.0, -0.075), 0.15, scaled=True) == pytest.approx(0.5)
    assert headwind_share((1.0, 0.0), (0.0, 0.0), 0.15, scaled=True) == 0.0
    assert headwind_share((0.0, 0.0), (0.1, 0.0), 0.15, scaled=True) == 0.0


def test_battery_matches_a_hand_worked_leg() -> None:
    # 0.30 m at 0.15 m/s = 2 s of flight, wind 0.075 m/s straight ahead, scaled:
    #   eta_w = ||(1, 0) - (-1, 0)|| / 2 * 0.075 / 0.15 = 1 * 0.5 = 0.5         (eq. 16)
    #   E_m = 0.004 * 2 * (1 + 0.5) = 0.012                                    (eq. 13)
    #   E_p = 0.0004 * 2 = 0.0008                                              (eq. 14)
    #   b = 1 - (0.012 + 0.0008) = 0.9872                                      (eq. 15)
    battery = Battery(BatteryConfig(e_motor_per_s=0.004, e_platform_per_s=0.0004, wind_scaled=True))
    assert battery.consume(0.30, 0.15, (1.0, 0.0), (-0.075, 0.0)) == pytest.approx(0.9872)
    # then 0.15 m in a tailwind: eta_w = 0, E = (0.004 + 0.0004) * 1 s = 0.0044
    assert battery.consume(0.15, 0.15, (1.0, 0.0), (0.075, 0.0)) == pytest.approx(0.9828)
    assert battery.charge == pytest.approx(0.9828)


def test_unscaled_battery_charges_the_full_headwind_share() -> None:
    # crosswind, unscaled: eta_w = 1/sqrt(2); 1.5 m at 0.15 m/s = 10 s
    battery = Battery(
        BatteryConfig(e_motor_per_s=0.01, e_platform_per_s=0.001, wind_scaled=False), 0.5
    )
    left = battery.consume(1.5, 0.15, (0.0, 1.0), (0.02, 0.0))
    assert left == pytest.approx(0.5 - (0.01 * 10 * (1 + math.sqrt(0.5)) + 0.001 * 10))


def test_battery_never_drops_below_empty_and_rejects_nonsense() -> None:
    battery = Battery(BatteryConfig(), charge=0.01)
    assert battery.consume(100.0, 0.15, (1.0, 0.0), (0.0, 0.0)) == 0.0
    with pytest.raises(ValueError):
        battery.consume(-1.0, 0.15, (1.0, 0.0), (0.0, 0.0))
    with pytest.raises(ValueError):
        Battery(BatteryConfig(), charge=1.5)


def test_point_mass_flies_at_constant_speed_and_stops_on_the_target() -> None:
    uav = PointMassUAV(1.0, 1.0, 0.15)
    flown, heading = uav.fly_towards((1.3, 1.4), 1.0)  # 0.5 m away
    assert flown == pytest.approx(0.15)
    assert heading == pytest.approx((0.6, 0.8))
    assert uav.position == pytest.approx((1.09, 1.12))
    for _ in range(3):
        uav.fly_towards((1.3, 1.4), 1.0)
    assert uav.position == (1.3, 1.4)
    assert uav.fly_towards((1.3, 1.4), 1.0) == (0.0, (0.0, 0.0))
