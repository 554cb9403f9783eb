"""Where the plume begins: the strong readings and the passes' centre (planner/plume_end.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.planner.geofence import rotate, unit
from companion.planner.plume_end import StrongReadings, pass_centre

B = np.array([1.0, 1.0])
UPWIND = unit(np.array([1.0, 2.0]))  # not along an axis
ACROSS = rotate(UPWIND, math.pi / 2.0)


def _at(along_m: float, across_m: float) -> np.ndarray:
    """A point this far upwind of B and across its axis."""
    return B + along_m * UPWIND + across_m * ACROSS


# ----------------------------------------------------------------- StrongReadings


def test_readings_of_at_least_the_fraction_of_the_highest_are_kept() -> None:
    strong = StrongReadings(0.5)
    for reading, x in ((2.0, 0.1), (1.0, 0.2), (0.99, 0.3), (1.5, 0.4)):
        strong.add(reading, x, 1.0)
    assert len(strong) == 3
    np.testing.assert_array_equal(strong.positions(), [[0.1, 1.0], [0.2, 1.0], [0.4, 1.0]])


def test_a_higher_reading_drops_those_below_its_bar() -> None:
    strong = StrongReadings(0.5)
    for reading, x in ((1.0, 0.1), (0.8, 0.2), (0.6, 0.3)):
        strong.add(reading, x, 1.0)
    assert len(strong) == 3
    strong.add(1.5, 0.4, 1.0)  # the bar rises to 0.75: 0.6 falls below it
    np.testing.assert_array_equal(strong.positions(), [[0.1, 1.0], [0.2, 1.0], [0.4, 1.0]])


def test_a_fraction_of_one_keeps_only_the_highest() -> None:
    strong = StrongReadings(1.0)
    for reading, x in ((1.0, 0.1), (2.0, 0.2), (1.9, 0.3), (2.0, 0.4)):
        strong.add(reading, x, 1.0)
    np.testing.assert_array_equal(strong.positions(), [[0.2, 1.0], [0.4, 1.0]])


def test_no_readings_give_no_positions() -> None:
    strong = StrongReadings(0.5)
    assert len(strong) == 0
    assert strong.positions().shape == (0, 2)


@pytest.mark.parametrize("fraction", [0.0, -0.5, 1.01, math.nan])
def test_a_fraction_outside_zero_to_one_is_refused(fraction: float) -> None:
    with pytest.raises(ValueError, match="fraction"):
        StrongReadings(fraction)


@settings(max_examples=200, deadline=None)
@given(
    fraction=st.floats(0.01, 1.0),
    readings=st.lists(st.floats(-1.0, 10.0), min_size=1, max_size=40),
)
def test_the_kept_readings_are_those_above_the_fraction_of_the_highest_so_far(
    fraction: float, readings: list[float]
) -> None:
    strong = StrongReadings(fraction)
    for i, reading in enumerate(readings):
        strong.add(reading, float(i), 0.0)
        # The obvious version: every reading so far against the highest so far.
        highest = max(readings[: i + 1])
        kept = [j for j, r in enumerate(readings[: i + 1]) if r >= fraction * highest]
        np.testing.assert_array_equal(strong.positions()[:, 0], kept)


# ------------------------------------------------------------------- pass_centre


def test_b_moves_upwind_to_the_most_upwind_strong_reading_near_the_axis() -> None:
    strong = np.array([_at(0.05, 0.02), _at(0.12, -0.06), _at(-0.1, 0.0)])
    c = pass_centre(B, UPWIND, strong, across_m=0.10)
    np.testing.assert_allclose(c, _at(0.12, 0.0), atol=1e-12)  # along the wind only


def test_the_upwind_direction_need_not_be_a_unit_vector() -> None:
    strong = np.array([_at(0.12, 0.05)])
    c = pass_centre(B, 3.0 * UPWIND, strong, across_m=0.10)
    np.testing.assert_allclose(c, _at(0.12, 0.0), atol=1e-12)


def test_strong_readings_farther_than_across_m_from_the_axis_are_ignored() -> None:
    strong = np.array([_at(0.3, 0.15), _at(0.4, -0.11), _at(0.08, 0.09)])
    c = pass_centre(B, UPWIND, strong, across_m=0.10)
    np.testing.assert_allclose(c, _at(0.08, 0.0), atol=1e-12)


def test_b_stays_put_when_every_strong_reading_near_the_axis_is_far_across() -> None:
    strong = np.array([_at(0.3, 0.15), _at(0.4, -0.2)])
    np.testing.assert_array_equal(pass_centre(B, UPWIND, strong, across_m=0.10), B)


def test_b_never_moves_downwind() -> None:
    strong = np.array([_at(-0.05, 0.0), _at(-0.2, 0.03)])  # all downwind of b
    np.testing.assert_array_equal(pass_centre(B, UPWIND, strong, across_m=0.10), B)


def test_b_stays_put_without_strong_readings_and_is_not_aliased() -> None:
    b = B.copy()
    c = pass_centre(b, UPWIND, np.zeros((0, 2)), across_m=0.10)
    np.testing.assert_array_equal(c, B)
    c[0] += 1.0
    np.testing.assert_array_equal(b, B)


@settings(max_examples=200, deadline=None)
@given(
    angle=st.floats(-math.pi, math.pi),
    offsets=st.lists(
        st.tuples(st.floats(-0.5, 0.5), st.floats(-0.3, 0.3)), min_size=1, max_size=10
    ),
)
def test_the_centre_moves_only_upwind_and_never_past_the_strong_readings(
    angle: float, offsets: list[tuple[float, float]]
) -> None:
    u = np.array([math.cos(angle), math.sin(angle)])
    n = rotate(u, math.pi / 2.0)
    strong = np.array([B + a * u + c * n for a, c in offsets])
    moved = pass_centre(B, u, strong, across_m=0.10) - B
    assert moved @ n == pytest.approx(0.0, abs=1e-12)
    assert moved @ u >= 0.0
    assert moved @ u <= max(0.0, *(a for a, _ in offsets)) + 1e-12
