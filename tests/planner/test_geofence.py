"""Waypoint placement: never closer than γ to the UAV, never outside the geofence."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.planner.geofence import Geofence

FENCE = Geofence.from_arena((0.0, 2.0, 0.0, 2.0), margin_m=0.05, gamma_m=0.3)


@settings(max_examples=400, deadline=None)
@given(
    x=st.floats(-0.1, 2.1),
    y=st.floats(-0.1, 2.1),
    angle=st.floats(0.0, 2 * math.pi),
    length=st.floats(0.0, 1.5),
)
def test_a_placed_waypoint_is_inside_the_fence_and_at_least_gamma_away(
    x: float, y: float, angle: float, length: float
) -> None:
    p = np.array([x, y])
    wp = FENCE.place(p, np.array([math.cos(angle), math.sin(angle)]), length, 0.3)
    assert FENCE.contains(float(wp[0]), float(wp[1]))
    assert math.hypot(*(wp - p)) >= 0.3 - 1e-9


def test_a_step_that_fits_is_taken_unchanged() -> None:
    wp = FENCE.place(np.array([1.0, 1.0]), np.array([1.0, 0.0]), 0.45, 0.3)
    np.testing.assert_allclose(wp, [1.45, 1.0])


def test_a_step_towards_the_fence_is_shortened_to_the_fence() -> None:
    wp = FENCE.place(np.array([1.5, 1.0]), np.array([1.0, 0.0]), 1.0, 0.3)
    np.testing.assert_allclose(wp, [1.95, 1.0])


def test_a_step_into_a_corner_turns_away_from_it() -> None:
    p = np.array([1.9, 1.9])
    wp = FENCE.place(p, np.array([1.0, 1.0]) / math.sqrt(2), 0.3, 0.3)
    assert FENCE.contains(float(wp[0]), float(wp[1]))
    assert math.hypot(*(wp - p)) >= 0.3 - 1e-9


def test_a_fence_too_small_for_gamma_is_refused() -> None:
    with pytest.raises(ValueError):
        Geofence.from_arena((0.0, 0.3, 0.0, 0.3), margin_m=0.05, gamma_m=0.3)
    with pytest.raises(ValueError):
        Geofence.from_arena((0.0, 1.0, 0.0, 1.0), margin_m=0.6, gamma_m=0.3)
