"""The survey and the step lengths of eqs. 9–12 and 27–28."""

from __future__ import annotations

import numpy as np
import pytest

from companion.planner.directions import Move
from companion.planner.geofence import Geofence
from companion.planner.integrated import (
    integrated_step_m,
    metaheuristic_step_m,
    normalised_leg_mean,
)
from companion.planner.survey import Survey

FENCE = Geofence.from_arena((0.0, 2.0, 0.0, 2.0), margin_m=0.05, gamma_m=0.3)


def _point(survey: Survey, x: float, y: float) -> tuple[float, float]:
    p = survey.next_point(np.array([x, y]))
    assert p is not None
    return (float(p[0]), float(p[1]))


def test_survey_hands_out_its_points_in_order_then_is_done() -> None:
    survey = Survey([(1.3, 1.0), (1.0, 1.3)], FENCE, 0.3)
    assert _point(survey, 1.0, 1.0) == pytest.approx((1.3, 1.0))
    assert _point(survey, 1.3, 1.0) == pytest.approx((1.0, 1.3))
    assert survey.next_point(np.array([1.0, 1.3])) is None
    assert survey.done


def test_survey_skips_points_closer_than_gamma_and_pulls_others_inside_the_fence() -> None:
    survey = Survey([(1.1, 1.0), (2.5, 1.0)], FENCE, 0.3)
    assert _point(survey, 1.0, 1.0) == pytest.approx((1.95, 1.0))


def test_leg_mean_is_normalised_into_one_over_cap_to_one() -> None:
    assert normalised_leg_mean(2.0, 4.0, 2.0) == pytest.approx(0.5)
    assert normalised_leg_mean(0.1, 4.0, 2.0) == pytest.approx(0.5)  # floor 1/step_cap
    assert normalised_leg_mean(5.0, 4.0, 2.0) == 1.0
    assert normalised_leg_mean(1.0, 0.0, 3.0) == pytest.approx(1 / 3)  # nothing read yet


def test_integrated_step_runs_from_gamma_in_strong_plume_to_the_cap() -> None:
    assert integrated_step_m(0.3, 1.0) == pytest.approx(0.3)
    assert integrated_step_m(0.3, 0.5) == pytest.approx(0.6)
    with pytest.raises(ValueError):
        integrated_step_m(0.3, 0.0)


def test_metaheuristic_random_moves_are_zeta_shorter_but_never_below_gamma() -> None:
    keep = Move(np.array([1.0, 0.0]), "keep")
    rand = Move(np.array([1.0, 0.0]), "random")
    assert metaheuristic_step_m(0.3, 0.8, keep) == pytest.approx(0.375)
    assert metaheuristic_step_m(0.3, 0.8, rand) == pytest.approx(0.3)
