"""Failsafe building blocks: edges of a watched condition, the fence, the carrot, the track."""

from __future__ import annotations

import math

import pytest

from companion.config import ArenaConfig
from companion.mission.carrot import carrot_velocity, step_towards
from companion.mission.failsafes import Edge, FailsafeFence, HeightFence, Watch, below_reserve
from companion.mission.sampling import Track


def test_watch_reports_entered_expired_once_and_cleared() -> None:
    watch = Watch("sensor", timeout_s=10.0)
    edges = [
        watch.update(bad, t)
        for t, bad in [
            (0, False),
            (1, True),
            (5, True),
            (11, True),
            (12, True),
            (13, False),
            (14, False),
        ]
    ]
    assert edges == [None, Edge.ENTERED, None, Edge.EXPIRED, None, Edge.CLEARED, None]


def test_watch_can_go_bad_again_after_clearing_and_expires_anew() -> None:
    watch = Watch("link", timeout_s=2.0)
    assert watch.update(True, 0.0) is Edge.ENTERED
    assert watch.update(True, 2.5) is Edge.EXPIRED
    assert watch.update(False, 3.0) is Edge.CLEARED
    assert watch.update(True, 4.0) is Edge.ENTERED
    assert watch.bad_for_s(5.0) == pytest.approx(1.0)
    assert watch.update(True, 6.5) is Edge.EXPIRED


def fence(margin_m: float = 0.05, tolerance_m: float = 0.3) -> FailsafeFence:
    arena = ArenaConfig(geofence_margin_m=margin_m)
    return FailsafeFence.from_config(arena, tolerance_m)


def test_waypoints_are_clamped_inside_the_margin() -> None:
    f = fence(0.05)
    assert f.clamp(-1.0, 3.0) == pytest.approx((0.05, 1.95))
    assert f.clamp(1.2, 0.7) == (1.2, 0.7)


def test_outside_only_beyond_the_tolerance() -> None:
    f = fence(tolerance_m=0.3)
    assert not f.outside(2.2, 1.0)  # 0.2 m beyond the edge
    assert f.outside(2.4, 1.0)
    assert f.outside(-0.25, -0.25)  # corner: 0.35 m away diagonally
    assert f.outside(math.nan, 1.0)
    assert f.distance_outside_m(1.0, 1.0) == 0.0


def test_the_vertical_fence_goes_on_only_well_back_and_a_jitter_at_its_edge_is_one_excursion() -> (
    None
):
    fence = HeightFence(target_m=0.7, tolerance_m=0.25, settle_s=1.0)
    assert fence.off(0.44) and fence.off(math.nan) and not fence.off(0.46)
    # climbing back: just inside the edge, a jitter out and in, then within half the band
    heights = [(0.0, 0.30), (1.0, 0.451), (1.1, 0.448), (1.2, 0.455), (1.3, 0.50), (1.4, 0.58)]
    assert [fence.back(h, t) for t, h in heights] == [False] * 5 + [True]


def test_a_height_that_holds_a_bias_inside_the_band_goes_on_after_settling() -> None:
    fence = HeightFence(target_m=0.7, tolerance_m=0.25, settle_s=1.0)
    heights = [(0.0, 0.50), (0.5, 0.51), (0.99, 0.50), (1.0, 0.51)]
    assert [fence.back(h, t) for t, h in heights] == [False, False, False, True]
    # the settling restarts whenever the height leaves the band
    heights = [(2.0, 0.50), (2.6, 0.40), (3.0, 0.50), (3.9, 0.50), (4.0, 0.50)]
    assert [fence.back(h, t) for t, h in heights] == [False, False, False, False, True]


def test_battery_reserve_treats_unknown_charge_as_not_low() -> None:
    assert below_reserve(0.10, 0.15)
    assert below_reserve(0.15, 0.15)
    assert not below_reserve(0.5, 0.15)
    assert not below_reserve(math.nan, 0.15)


def test_the_carrot_moves_one_step_along_the_leg_and_stops_on_target() -> None:
    assert step_towards((0.0, 0.0), (3.0, 4.0), 0.5) == pytest.approx((0.3, 0.4))
    x, y = step_towards((1.0, 1.0), (2.0, 2.0), 0.1)
    assert math.hypot(x - 1.0, y - 1.0) == pytest.approx(0.1)  # each axis 0.07 < 0.1
    p = (0.0, 0.0)
    for _ in range(20):
        p = step_towards(p, (0.5, 0.3), 0.1)
    assert p == (0.5, 0.3)


def test_the_carrots_feed_forward_is_its_pace_towards_the_waypoint_and_zero_on_it() -> None:
    assert carrot_velocity((0.0, 0.0), (3.0, 4.0), 0.15) == pytest.approx((0.09, 0.12))
    assert carrot_velocity((1.0, 2.0), (1.0, 2.0), 0.15) == (0.0, 0.0)
    vx, vy = carrot_velocity((2.0, 2.0), (1.0, 1.9), 0.15)
    assert math.hypot(vx, vy) == pytest.approx(0.15) and vx < 0.0 and vy < 0.0


def test_a_reading_is_placed_where_the_vehicle_was_when_it_was_taken() -> None:
    track = Track(max_points=4)
    assert track.at(1.0) is None
    for t, x in [(0.0, 0.0), (1.0, 0.1), (2.0, 0.3), (1.5, 9.9)]:  # the last is out of order
        track.add(t, x, 1.0)
    assert track.at(1.5) == pytest.approx((0.2, 1.0))
    assert track.at(-1.0) == (0.0, 1.0) and track.at(5.0) == (0.3, 1.0)
    for t in (3.0, 4.0, 5.0):
        track.add(t, t, 1.0)
    assert track.at(0.5) == (0.3, 1.0)  # only the last 4 positions are kept
