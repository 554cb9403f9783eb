"""The direction rules of eqs. 9–12 (GS, SA, TS, ISA)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.planner.annealing import acceptance_probability
from companion.planner.directions import (
    GreedySearch,
    ImprovedSimulatedAnnealing,
    SimulatedAnnealing,
    StepContext,
    TabuSearch,
    normalised_gradient,
    pull_towards,
)


def _ctx(
    delta_psi: float,
    heading: tuple[float, float] = (1.0, 0.0),
    temp: float = 0.5,
    best: tuple[float, float] | None = None,
    worst: tuple[float, float] | None = None,
) -> StepContext:
    return StepContext(
        position=np.array([1.0, 1.0]),
        heading=np.array(heading),
        delta_psi=delta_psi,
        temperature=temp,
        best_xy=None if best is None else np.array(best),
        worst_xy=None if worst is None else np.array(worst),
    )


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    c = float(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)))
    return math.acos(max(-1.0, min(1.0, c)))


def test_normalised_gradient_is_eq_6_over_the_highest_reading() -> None:
    assert normalised_gradient(3.0, 2.0, 4.0) == pytest.approx(0.25)
    assert normalised_gradient(1.0, 2.0, 0.0) == pytest.approx(-1.0)  # no scale yet: raw


@settings(max_examples=200, deadline=None)
@given(delta_psi=st.floats(-1.0, 0.0499), seed=st.integers(0, 2**32 - 1))
def test_greedy_search_never_keeps_a_heading_whose_reading_did_not_rise(
    delta_psi: float, seed: int
) -> None:
    move = GreedySearch().choose(_ctx(delta_psi), 0.05, np.random.default_rng(seed))
    assert move.kind == "random"
    assert np.hypot(*move.direction) == pytest.approx(1.0)


def test_greedy_search_keeps_a_rising_heading() -> None:
    move = GreedySearch().choose(_ctx(0.2, heading=(0.0, 1.0)), 0.05, np.random.default_rng(1))
    assert move.kind == "keep"
    np.testing.assert_allclose(move.direction, [0.0, 1.0])


def test_greedy_random_moves_cover_the_circle() -> None:
    rng = np.random.default_rng(3)
    angles = [
        math.atan2(*GreedySearch().choose(_ctx(-0.1), 0.05, rng).direction[::-1])
        for _ in range(400)
    ]
    hist, _ = np.histogram(angles, bins=4, range=(-math.pi, math.pi))
    assert hist.min() > 60  # every quadrant gets its share


@pytest.mark.parametrize("temp", [0.05, 0.2, 1.0])
def test_simulated_annealing_keeps_a_worse_heading_with_probability_eq_7(temp: float) -> None:
    rng = np.random.default_rng(11)
    sa = SimulatedAnnealing()
    n = 4000
    kept = sum(sa.choose(_ctx(-0.1, temp=temp), 0.05, rng).kind == "keep" for _ in range(n))
    p = acceptance_probability(-0.1, 0.05, temp)
    assert abs(kept / n - p) < 4 * math.sqrt(p * (1 - p) / n) + 1e-9


def test_tabu_search_never_heads_back_the_way_it_came() -> None:
    rng = np.random.default_rng(5)
    ts = TabuSearch(tabu_length=4, cone_deg=30.0)
    for _ in range(300):
        heading = rng.normal(size=2)
        heading /= np.linalg.norm(heading)
        move = ts.choose(_ctx(-0.2, heading=tuple(heading)), 0.05, rng)
        assert _angle(move.direction, -heading) > math.radians(30.0) - 1e-9


def test_tabu_search_avoids_the_direction_of_the_lowest_reading() -> None:
    rng = np.random.default_rng(6)
    worst = (1.0, 2.0)  # straight +y from the UAV at (1, 1)
    for _ in range(300):
        ts = TabuSearch(tabu_length=1, cone_deg=30.0)
        move = ts.choose(_ctx(-0.2, worst=worst), 0.05, rng)
        assert _angle(move.direction, np.array([0.0, 1.0])) > math.radians(30.0) - 1e-9


def test_tabu_search_drops_a_kept_heading_that_is_tabu() -> None:
    # Heading straight at the lowest reading: even a rising reading does not keep it.
    ts = TabuSearch(tabu_length=4, cone_deg=30.0)
    move = ts.choose(
        _ctx(0.5, heading=(0.0, 1.0), worst=(1.0, 1.5)), 0.05, np.random.default_rng(2)
    )
    assert move.kind == "random"
    assert _angle(move.direction, np.array([0.0, 1.0])) > math.radians(30.0) - 1e-9


def test_isa_keeps_its_heading_but_leans_towards_the_best_reading() -> None:
    isa = ImprovedSimulatedAnnealing(pull=0.5)
    best = (1.0, 2.0)  # +y from the UAV
    move = isa.choose(_ctx(0.3, heading=(1.0, 0.0), best=best), 0.05, np.random.default_rng(0))
    assert move.kind == "keep"
    to_best = np.array([0.0, 1.0])
    assert _angle(move.direction, to_best) < _angle(np.array([1.0, 0.0]), to_best)
    np.testing.assert_allclose(
        move.direction,
        pull_towards(np.array([1.0, 0.0]), np.array([1.0, 1.0]), np.array(best), 0.5),
    )


def test_isa_random_moves_are_biased_towards_the_best_reading() -> None:
    rng = np.random.default_rng(9)
    isa = ImprovedSimulatedAnnealing(pull=0.8)
    dirs = [
        isa.choose(_ctx(-0.5, temp=0.01, best=(2.0, 1.0)), 0.05, rng).direction for _ in range(500)
    ]
    mean = np.mean(dirs, axis=0)
    assert mean[0] > 0.3  # towards +x, where the best reading is
    sa_dirs = [
        SimulatedAnnealing().choose(_ctx(-0.5, temp=0.01), 0.05, rng).direction for _ in range(500)
    ]
    assert np.mean(sa_dirs, axis=0)[0] < mean[0]
