"""The integrated move of Fig. 7 with the upwind lean (eqs. 27–28, our addition)."""

from __future__ import annotations

import numpy as np

from companion.planner.directions import StepContext
from companion.planner.integrated import integrated_move

UPWIND = np.array([0.0, 1.0])  # the mean wind blows towards −y


def _keep_move(best_xy: tuple[float, float], heading: tuple[float, float]) -> np.ndarray:
    ctx = StepContext(
        position=np.array([1.0, 1.0]),
        heading=np.array(heading),
        delta_psi=0.5,  # a rising gradient: the ISA heading is kept (eq. 28)
        temperature=0.1,
        best_xy=np.array(best_xy),
        worst_xy=None,
    )
    move = integrated_move(
        ctx, np.array([1.0, 0.5]), 0.05, 1.0, np.random.default_rng(0), UPWIND, 3.0, 0.0
    )
    assert move.kind == "keep"
    return move.direction


def test_a_best_reading_straight_downwind_does_not_pull_the_uav_back() -> None:
    direction = _keep_move(best_xy=(1.0, 0.4), heading=(0.0, 1.0))
    np.testing.assert_allclose(direction, [0.0, 1.0], atol=1e-12)


def test_a_best_reading_across_the_wind_still_pulls_the_uav_onto_the_axis() -> None:
    direction = _keep_move(best_xy=(1.5, 0.7), heading=(0.0, 1.0))  # to the side, downwind
    assert direction[0] > 0.1  # towards the best reading's side of the plume ...
    assert direction[1] > 0.0  # ... while still climbing upwind
    np.testing.assert_allclose(np.hypot(*direction), 1.0)


def test_a_best_reading_upwind_keeps_its_whole_pull() -> None:
    pulled = _keep_move(best_xy=(1.3, 1.6), heading=(1.0, 0.0))
    lean = np.array([1.0, 3.0]) / np.hypot(1.0, 3.0)  # unit(heading + 3 upwind)
    to_best = np.array([0.3, 0.6]) / np.hypot(0.3, 0.6)
    expected = (lean + to_best) / np.hypot(*(lean + to_best))
    np.testing.assert_allclose(pulled, expected, atol=1e-12)
