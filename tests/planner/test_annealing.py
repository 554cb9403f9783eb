"""Eqs. 7–8: the temperature schedule and the acceptance probability of a worse heading."""

from __future__ import annotations

import math

import numpy as np
import pytest

from companion.planner.annealing import acceptance_probability, keeps_direction, temperature


def test_temperature_cools_by_delta_t_per_step_and_never_reaches_zero() -> None:
    assert temperature(1.0, 0.1, 0, 1e-3) == 1.0
    assert temperature(1.0, 0.1, 3, 1e-3) == pytest.approx(0.7)  # T0 − 3 ΔT (eq. 8)
    assert temperature(1.0, 0.1, 50, 1e-3) == 1e-3  # floored, stays > 0


def test_temperature_rejects_a_negative_step() -> None:
    with pytest.raises(ValueError):
        temperature(1.0, 0.1, -1, 1e-3)


@pytest.mark.parametrize("delta_psi", [-0.5, -0.1, 0.0, 0.04])
@pytest.mark.parametrize("temp", [0.05, 0.3, 1.0])
def test_acceptance_probability_is_eq_7_below_epsilon(delta_psi: float, temp: float) -> None:
    eps = 0.05
    assert acceptance_probability(delta_psi, eps, temp) == pytest.approx(
        math.exp((delta_psi - eps) / temp)
    )


def test_acceptance_probability_is_one_at_or_above_epsilon() -> None:
    assert acceptance_probability(0.05, 0.05, 0.2) == 1.0
    assert acceptance_probability(0.9, 0.05, 0.2) == 1.0


def test_colder_means_fewer_worse_headings_kept() -> None:
    probs = [acceptance_probability(-0.1, 0.05, t) for t in (1.0, 0.5, 0.1, 0.01)]
    assert probs == sorted(probs, reverse=True)
    assert probs[-1] < 1e-6


def test_acceptance_rejects_a_non_positive_temperature() -> None:
    with pytest.raises(ValueError):
        acceptance_probability(0.0, 0.05, 0.0)


def test_a_worse_heading_is_kept_as_often_as_eq_7_says() -> None:
    rng = np.random.default_rng(7)
    eps, temp, delta_psi = 0.05, 0.2, -0.1
    lam = rng.uniform(size=20_000)
    kept = np.mean([keeps_direction(delta_psi, eps, temp, float(x)) for x in lam])
    expected = math.exp((delta_psi - eps) / temp)
    sigma = math.sqrt(expected * (1 - expected) / lam.size)
    assert abs(kept - expected) < 4 * sigma


def test_a_rising_reading_always_keeps_the_heading() -> None:
    assert all(keeps_direction(0.2, 0.05, 0.01, lam) for lam in (0.0, 0.5, 0.999))
