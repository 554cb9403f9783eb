"""The upwind zigzag after a high reading (planner/approach.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.planner.approach import UpwindZigzag
from companion.planner.geofence import Geofence, Vec, rotate, unit

GAMMA = 0.3
FENCE = Geofence.from_arena((0.0, 2.0, 0.0, 2.0), margin_m=0.05, gamma_m=GAMMA)
HALF = 0.18
PITCH = 0.04
UPWIND = np.array([1.0, 0.0])  # wind blows towards -x: along = x, across = y
ACROSS = rotate(UPWIND, math.pi / 2.0)


def _zigzag(max_legs: int = 16, clean_legs: int = 2) -> UpwindZigzag:
    return UpwindZigzag(FENCE, GAMMA, HALF, PITCH, max_legs=max_legs, clean_legs=clean_legs)


def _legs(
    zz: UpwindZigzag, position: Vec, best: Vec, upwind: Vec, detected: list[bool]
) -> list[Vec]:
    """Fly one leg per entry of ``detected`` (whether that leg reads gas), stop at None."""
    points = []
    last = True  # ignored at the first call
    for det in detected:
        q = zz.next_point(position, best, upwind, last)
        if q is None:
            break
        points.append(q)
        position, last = q, det
    return points


def _obeys_the_rules(position: Vec, points: list[Vec]) -> None:
    for q in points:
        assert FENCE.contains(float(q[0]), float(q[1]))
        assert math.hypot(*(q - position)) >= GAMMA * (1.0 - 1e-9)
        position = q


def test_every_leg_ends_at_least_gamma_from_the_uav_and_inside_the_fence() -> None:
    start = np.array([0.6, 1.05])  # close to the axis: the first leg is short of gamma
    points = _legs(_zigzag(), start, np.array([0.6, 1.0]), UPWIND, [True] * 10)
    assert len(points) == 10
    _obeys_the_rules(start, points)


def test_the_first_leg_crosses_the_axis_from_the_uav_side() -> None:
    best = np.array([0.6, 1.0])
    below = _legs(_zigzag(), np.array([0.3, 0.8]), best, UPWIND, [True])[0]
    above = _legs(_zigzag(), np.array([0.3, 1.2]), best, UPWIND, [True])[0]
    assert (below - best) @ ACROSS == pytest.approx(HALF)
    assert (above - best) @ ACROSS == pytest.approx(-HALF)


def test_successive_legs_end_on_alternate_sides_of_the_axis() -> None:
    best = np.array([0.6, 1.0])
    points = _legs(_zigzag(), np.array([0.3, 0.8]), best, UPWIND, [True] * 8)
    across = np.array([(q - best) @ ACROSS for q in points])
    np.testing.assert_allclose(np.abs(across), HALF, atol=1e-12)
    assert np.all(np.sign(across[1:]) == -np.sign(across[:-1]))


def test_each_leg_ends_one_pitch_further_upwind() -> None:
    best = np.array([0.6, 1.0])
    upwind = unit(np.array([1.0, 0.5]))  # not along an axis of the fence
    points = _legs(_zigzag(), np.array([0.3, 0.8]), best, upwind, [True] * 8)
    along = np.array([(q - best) @ upwind for q in points])
    np.testing.assert_allclose(along, PITCH * np.arange(1, 9), atol=1e-12)


def test_the_upwind_direction_is_normalised_and_fixed_at_the_first_call() -> None:
    best = np.array([0.6, 1.0])
    zz = _zigzag()
    first = zz.next_point(np.array([0.3, 0.8]), best, 5.0 * UPWIND, True)
    assert first is not None
    second = zz.next_point(first, best, np.array([0.0, 1.0]), True)  # the wind has turned
    assert second is not None
    np.testing.assert_allclose(first, best + PITCH * UPWIND + HALF * ACROSS, atol=1e-12)
    np.testing.assert_allclose(second, best + 2 * PITCH * UPWIND - HALF * ACROSS, atol=1e-12)


def test_the_zigzag_recentres_across_the_wind_on_a_moved_best_reading() -> None:
    best = np.array([0.6, 1.0])
    zz = _zigzag()
    points = _legs(zz, np.array([0.3, 0.8]), best, UPWIND, [True] * 2)
    moved = best + 0.1 * ACROSS + 0.2 * UPWIND  # a higher reading, across and upwind
    q = zz.next_point(points[-1], moved, UPWIND, True)
    assert q is not None
    assert (q - moved) @ ACROSS == pytest.approx(HALF)  # centred on the new axis
    assert (q - best) @ UPWIND == pytest.approx(3 * PITCH)  # still climbing from o_u


def test_clean_legs_in_a_row_end_the_approach() -> None:
    zz = _zigzag(clean_legs=2)
    points = _legs(zz, np.array([0.3, 0.8]), np.array([0.6, 1.0]), UPWIND, [False] * 5)
    assert len(points) == 2
    assert zz.done
    assert zz.next_point(np.array([1.0, 1.0]), np.array([0.6, 1.0]), UPWIND, True) is None


def test_a_detection_resets_the_clean_count() -> None:
    zz = _zigzag(clean_legs=2)
    detected = [False, True, False, True, False, False, True, True]
    points = _legs(zz, np.array([0.3, 0.8]), np.array([0.6, 1.0]), UPWIND, detected)
    assert len(points) == 6  # ends after the first two clean legs in a row
    assert zz.done


def test_the_first_call_ignores_the_last_leg() -> None:
    zz = _zigzag(clean_legs=1)
    q = zz.next_point(np.array([0.3, 0.8]), np.array([0.6, 1.0]), UPWIND, False)
    assert q is not None and not zz.done


def test_the_approach_ends_after_max_legs() -> None:
    zz = _zigzag(max_legs=3)
    points = _legs(zz, np.array([0.3, 0.8]), np.array([0.6, 1.0]), UPWIND, [True] * 10)
    assert len(points) == 3
    assert zz.done and zz.legs == 3


def test_a_half_width_below_half_gamma_is_refused() -> None:
    with pytest.raises(ValueError, match="approach_half_m"):
        UpwindZigzag(FENCE, GAMMA, GAMMA / 2 - 1e-6, PITCH, 16, 2)
    UpwindZigzag(FENCE, GAMMA, GAMMA / 2, PITCH, 16, 2)  # 2 H = gamma is enough


@pytest.mark.parametrize("pitch_m", [0.0, -0.04])
def test_a_pitch_that_does_not_climb_is_refused(pitch_m: float) -> None:
    with pytest.raises(ValueError, match="approach_pitch_m"):
        UpwindZigzag(FENCE, GAMMA, HALF, pitch_m, 16, 2)


def test_legs_that_run_into_the_fence_still_obey_the_rules() -> None:
    corner = np.array([FENCE.x_max_m - 0.05, FENCE.y_max_m - 0.05])
    upwind = unit(np.array([1.0, 1.0]))  # straight into the corner
    start = corner - 0.1 * upwind
    points = _legs(_zigzag(), start, corner, upwind, [True] * 16)
    assert len(points) == 16
    _obeys_the_rules(start, points)


inside = st.floats(0.0, 2.0)  # the arena: the UAV may have drifted past the fence


@settings(max_examples=300, deadline=None)
@given(
    best=st.tuples(inside, inside),
    start=st.tuples(inside, inside),
    angle=st.floats(-math.pi, math.pi),
    detected=st.lists(st.booleans(), min_size=1, max_size=20),
)
def test_every_leg_obeys_the_rules_anywhere_in_the_arena(
    best: tuple[float, float],
    start: tuple[float, float],
    angle: float,
    detected: list[bool],
) -> None:
    upwind = np.array([math.cos(angle), math.sin(angle)])
    p0 = np.array(start)
    points = _legs(_zigzag(), p0, np.array(best), upwind, detected)
    assert points  # the first call always hands out a leg
    _obeys_the_rules(p0, points)
