"""Failsafe building blocks: edges of a watched condition, the fence, the carrot, the track."""

from __future__ import annotations

import itertools
import math

import pytest

from companion.config import ArenaConfig
from companion.mission.carrot import carrot_step, carrot_velocity, governed_pace, step_towards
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


def _fly_carrot(
    waypoints: list[tuple[float, float]], accel: float, *, switch_after: list[int] | None = None
) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """The carrot's (position, velocity) per 0.1 s tick over the waypoints, each flown to
    the end, or for ``switch_after[i]`` ticks only (a leg abandoned mid-way)."""
    p, v, track = (0.0, 0.0), (0.0, 0.0), []
    for i, wp in enumerate(waypoints):
        ticks = switch_after[i] if switch_after else 400
        for _ in range(ticks):
            p, v = carrot_step(p, v, wp, 0.15, accel, 0.1)
            track.append((p, v))
            if p == wp:
                break
    return track


def test_without_an_acceleration_limit_the_carrot_steps_at_its_pace() -> None:
    p, v = carrot_step((0.0, 0.0), (0.0, 0.0), (3.0, 4.0), 0.15, 0.0, 0.1)
    assert p == pytest.approx(step_towards((0.0, 0.0), (3.0, 4.0), 0.015))
    assert v == pytest.approx(carrot_velocity(p, (3.0, 4.0), 0.15))


def test_the_acceleration_limited_carrot_ramps_up_cruises_and_stops_on_the_waypoint() -> None:
    track = _fly_carrot([(0.6, 0.0)], 0.2)
    speeds = [math.hypot(*v) for _, v in track]
    assert track[-1] == ((0.6, 0.0), (0.0, 0.0))
    assert speeds[:5] == pytest.approx([0.02, 0.04, 0.06, 0.08, 0.10])
    assert max(speeds) == pytest.approx(0.15) and speeds.count(max(speeds)) > 10
    steps = [b - a for a, b in itertools.pairwise([0.0, *speeds])]
    assert max(abs(s) for s in steps[:-1]) <= 0.02 + 1e-9  # a Δt, both ways, till it lands
    assert speeds[-2] <= 0.04 + 1e-9  # it lands on the waypoint at under 2 a Δt
    # A 0.6 m leg: 0.75 s up, 0.75 s down, 0.45 m at 0.15 m/s: about 4.5 s
    assert len(track) == pytest.approx(45, abs=3)


def test_an_abandoned_leg_turns_the_carrot_without_a_jump_in_its_velocity() -> None:
    track = _fly_carrot([(1.0, 0.0), (0.1, 0.5)], 0.2, switch_after=[30, 400])
    assert track[-1] == ((0.1, 0.5), (0.0, 0.0))
    velocities = [(0.0, 0.0)] + [v for _, v in track]
    jumps = [math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in itertools.pairwise(velocities)]
    assert max(jumps[:-1]) <= 0.02 + 1e-9 and jumps[-1] <= 0.04 + 1e-9
    assert max(math.hypot(*v) for v in velocities) <= 0.15 + 1e-12
    xs = [p[0] for p, _ in track]
    assert max(xs) < 0.45 + 0.15**2 / (2 * 0.2) + 0.01  # it ran on a little past the turn


def test_the_governor_slows_the_carrot_only_while_the_vehicle_runs_too_fast() -> None:
    assert governed_pace(0.15, 0.10, 2.0) == 0.15
    assert governed_pace(0.15, math.nan, 2.0) == 0.15
    assert governed_pace(0.15, 0.20, 2.0) == pytest.approx(0.05)
    assert governed_pace(0.15, 0.30, 2.0) == 0.0
    assert governed_pace(0.15, 0.30, 0.0) == 0.15
    with pytest.raises(ValueError):
        governed_pace(0.15, 0.2, -1.0)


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
