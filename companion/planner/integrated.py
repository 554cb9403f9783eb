"""Step lengths and the integrated move of Fig. 7 (paper section 5.3, eqs. 27–28).

After the survey, at every waypoint p_k the UAV either follows its (ISA) heading,

    p_{k+1} = p_k + θ_k γ / [ψ_k] + β                       (eq. 28)

when Δψ ≥ ε or λ < Λ(T), or turns to the LMLS heuristic h(t_k), the most probable
source cell,

    p_{k+1} = p_k + θ_{h(t_k)} γ / [ψ_k] + β                (eq. 27)

when it lost the rising gradient (Δψ < ε and λ ≥ Λ(T)). [ψ_k] is the mean reading of
the leg p_{k−1} → p_k normalised to (0, 1] by the highest reading so far and floored at
1 / step_cap, so the step runs from γ (strong plume) to step_cap · γ (no plume): never
shorter than the waypoint resolution γ. β ~ N(0, β_m² I) is the small random deviation.

The plain metaheuristics of section 4 (eqs. 9–12) use a fixed step instead: v = γ / ζ
when they keep their heading and ζ v = γ for an arbitrary move, so even their shorter
moves respect the waypoint resolution.
"""

from __future__ import annotations

import numpy as np

from companion.planner.annealing import keeps_direction
from companion.planner.directions import Move, StepContext, pull_towards
from companion.planner.geofence import Vec, unit


def normalised_leg_mean(mean_reading: float, psi_max: float, step_cap: float) -> float:
    """[ψ_k] normalised to (0, 1]: mean / max reading so far, floored at 1 / step_cap."""
    floor = 1.0 / step_cap
    if psi_max <= 0.0 or not np.isfinite(mean_reading):
        return floor
    return float(min(max(mean_reading / psi_max, floor), 1.0))


def integrated_step_m(gamma_m: float, psi_norm: float) -> float:
    """Eqs. 27–28 step length γ / [ψ_k], with [ψ_k] in [1/step_cap, 1]."""
    if not 0.0 < psi_norm <= 1.0:
        raise ValueError(f"[psi_k] must lie in (0, 1], got {psi_norm}")
    return gamma_m / psi_norm


def metaheuristic_step_m(gamma_m: float, zeta: float, move: Move) -> float:
    """Eqs. 9–12 step: v = γ / ζ to keep the heading, ζ v = γ for an arbitrary move."""
    v = gamma_m / zeta
    return v if move.kind == "keep" else zeta * v


def integrated_move(
    ctx: StepContext,
    heuristic_xy: Vec,
    epsilon: float,
    pull: float,
    rng: np.random.Generator,
    upwind: Vec | None = None,
    upwind_pull: float = 0.0,
    heuristic_upwind_pull: float = 0.0,
) -> Move:
    """Fig. 7's choice: ISA heading θ''_k (eq. 28) or the heuristic direction (eq. 27).

    θ''_k leans towards the best reading (weight ``pull``) and, when the last leg was in
    the plume, upwind (``upwind``: minus the mean wind, weight ``upwind_pull``); after
    such a leg the heuristic direction leans upwind too (``heuristic_upwind_pull``).
    """
    lam = float(rng.uniform())
    if keeps_direction(ctx.delta_psi, epsilon, ctx.temperature, lam):
        heading = ctx.heading
        if upwind is not None and upwind_pull > 0.0:
            heading = unit(heading + upwind_pull * upwind, fallback=heading)
            return Move(_lean_with_best(heading, ctx, upwind, pull), "keep")
        return Move(pull_towards(heading, ctx.position, ctx.best_xy, pull), "keep")
    to_h = unit(heuristic_xy - ctx.position, fallback=ctx.heading)
    if upwind is not None and heuristic_upwind_pull > 0.0:
        to_h = unit(to_h + heuristic_upwind_pull * upwind, fallback=to_h)
    return Move(to_h, "heuristic")


def _lean_with_best(heading: Vec, ctx: StepContext, upwind: Vec, pull: float) -> Vec:
    """unit(heading + pull · b'): ISA's pull to the best reading, without its downwind part.

    In the plume the best reading says where the plume's axis is (across the wind); the
    source is upwind of it, never downwind. So the pull's component along the mean wind
    (towards a best reading the UAV has already climbed past) is dropped, and the pull
    only centres the UAV on the axis while the upwind lean climbs it.
    """
    if ctx.best_xy is None or pull <= 0.0:
        return heading
    to_best = ctx.best_xy - ctx.position
    if float(np.hypot(*to_best)) < 1e-9:
        return heading
    b = unit(to_best)
    along = float(b @ upwind)
    if along < 0.0:
        b = b - along * upwind
    return unit(heading + pull * b, fallback=heading)


def deviation(beta_m: float, rng: np.random.Generator) -> Vec:
    """β: the small random deviation vector of eqs. 27–28, N(0, β_m² I) [m]."""
    if beta_m <= 0.0:
        return np.zeros(2)
    return rng.normal(0.0, beta_m, size=2)
