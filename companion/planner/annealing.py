"""The temperature of simulated annealing (paper section 4.1, eqs. 7–8).

Readings enter these formulas normalised by the highest reading seen so far (see
``directions.normalised_gradient``), so ``epsilon`` and ``T`` are dimensionless and one
parameter set works whatever the sensor's scale.
"""

from __future__ import annotations

import math


def temperature(t0: float, delta_t: float, k: int, t_min: float) -> float:
    """T after k cooling steps: T_k = T0 - k ΔT (eq. 8), never below ``t_min`` > 0."""
    if k < 0:
        raise ValueError(f"k must be >= 0, got {k}")
    return max(t0 - k * delta_t, t_min)


def acceptance_probability(delta_psi: float, epsilon: float, temp: float) -> float:
    """Λ(T) = exp((Δψ − ε) / T) (eq. 7), as a probability: clipped to [0, 1]."""
    if temp <= 0.0:
        raise ValueError(f"temperature must be > 0, got {temp}")
    exponent = (delta_psi - epsilon) / temp
    return 1.0 if exponent >= 0.0 else math.exp(exponent)


def keeps_direction(delta_psi: float, epsilon: float, temp: float, lam: float) -> bool:
    """Eqs. 10/12: keep the heading if Δψ ≥ ε or λ < Λ(T); λ ~ U(0, 1).

    DESIGN.md's reading: the random (or heuristic) move happens when Δψ < ε **and**
    λ ≥ Λ(T); this is its negation.
    """
    return delta_psi >= epsilon or lam < acceptance_probability(delta_psi, epsilon, temp)
