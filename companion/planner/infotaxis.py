"""``infotaxis``: move where the source belief is expected to lose the most entropy.

Vergassola, Villermaux & Shraiman, "'Infotaxis' as a strategy for searching without
gradients", Nature 445, 406–409 (2007). From the UAV's position r the planner scores
``info_directions`` candidate waypoints r_j, each γ (``gamma_m``) away at angles
2πj / n inside the geofence, and flies to the one with the least expected entropy

    S = −Σ_i α_i log₂ α_i                              (the belief's Shannon entropy, bits)
    E[S' | r_j] = P_F(r_j) · 0 + (1 − P_F(r_j)) [ P_1(r_j) S(α¹_j) + P_0(r_j) S(α⁰_j) ]

which is Vergassola's eq. ΔS(r → r_j) = −P_F S + (1 − P_F)(ρ₀ ΔS₀ + ρ₁ ΔS₁) shifted by
S (the same argmin), with one binary observation (hit / no hit) at r_j:

    P_F(r_j)     = α_{c(r_j)}                   the source sits in r_j's cell ("found")
    ᾱ_i          = α_i / (1 − P_F) off that cell, 0 on it    (not found there)
    P(0 | i, r_j) = (1 − p_fa) γ_i(r_j)           eq. 24′ of the map: no puff detected
    P(1 | i, r_j) = 1 − P(0 | i, r_j)             a hit: some puff detected
    P_0 = Σ_i ᾱ_i P(0 | i, r_j),   P_1 = 1 − P_0
    α^h_j,i      = ᾱ_i P(h | i, r_j) / P_h         Bayes' rule after outcome h

The belief α is the LMLS map the Seeker keeps (``seeker.lmap``, eqs. 21–26), and
γ_i(r_j) its non-detection likelihood of eq. 24 at r_j at the map's time
(``LikelihoodMap.nondetection_at``), so the comparison with the other planners isolates
the planner. The hit probability is the exact complement of eq. 24′ (the chance some
puff is detected): the map's detection update (eq. 23) is not a probability that sums
with eq. 24 to one, and infotaxis needs one.

Detections are scale-free (``ReadingScale``, as ``surge-lmls``'s), the waypoint
budget is ``surge_waypoint_budget``, and the mission ends as the scale-free planners'
does: once a detection was made and the belief's entropy fell to ``info_stop_bits``,
the crossing passes of ``refine.py`` settle the estimate and end the mission; the
estimate is ``variants.scale_free_estimate``. Equal scores (a belief no candidate can
change) are broken at random by the Seeker's generator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from companion.estimator import LikelihoodMap
from companion.planner.geofence import Geofence, Vec
from companion.planner.variants import ScaleFree
from companion.samples import Sample

if TYPE_CHECKING:
    from companion.seeker import Seeker

FloatArray = NDArray[np.float64]
_TIE = 1e-9  # scores this close (bits) are equal


def candidates(fence: Geofence, p: Vec, gamma_m: float, n: int) -> list[Vec]:
    """The waypoints γ from p (clamped into the fence) at angles 2πj/n that fit inside
    the fence; if none fits, the one ``fence.place`` turns the first direction into."""
    start = fence.clamp(p)
    out: list[Vec] = []
    for j in range(n):
        a = 2.0 * math.pi * j / n
        d = np.array([math.cos(a), math.sin(a)])
        if fence.room_m(start, d) >= gamma_m:
            out.append(start + gamma_m * d)
    return out or [fence.place(p, np.array([1.0, 0.0]), gamma_m, gamma_m)]


def entropy_bits(p: FloatArray) -> FloatArray:
    """Shannon entropy −Σ p log₂ p along the last axis (0 log 0 = 0)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = np.where(p > 0.0, p * np.log2(np.where(p > 0.0, p, 1.0)), 0.0)
    return np.asarray(-terms.sum(axis=-1), dtype=np.float64)


@dataclass(frozen=True)
class Outcomes:
    """The outcomes of one observation at each candidate j (module docstring)."""

    p_found: FloatArray  # (J,) P_F
    p_hit: FloatArray  # (J,) P_1 (given not found)
    post_hit: FloatArray  # (J, N) α¹_j
    post_miss: FloatArray  # (J, N) α⁰_j


def outcomes(lmap: LikelihoodMap, points: list[Vec]) -> Outcomes:
    """P_F, P_1 and the posteriors after a hit and a miss at every candidate."""
    alpha = lmap.p.ravel()
    n_y, n_x = lmap.shape
    l_x, l_y = lmap.cell_m
    x0, y0 = lmap.origin_m
    miss = np.empty((len(points), alpha.size))
    found = np.empty(len(points))
    base = np.empty((len(points), alpha.size))
    keep = 1.0 - lmap.cfg.false_alarm
    for j, r in enumerate(points):
        miss[j] = keep * np.exp(lmap.nondetection_at(float(r[0]), float(r[1]))).ravel()
        ix = min(max(int((r[0] - x0) // l_x), 0), n_x - 1)
        iy = min(max(int((r[1] - y0) // l_y), 0), n_y - 1)
        cell = iy * n_x + ix
        found[j] = alpha[cell]
        base[j] = alpha
        base[j, cell] = 0.0
    rest = base.sum(axis=1, keepdims=True)
    base = np.divide(base, rest, out=np.zeros_like(base), where=rest > 0.0)
    joint_miss = base * miss
    p_miss = joint_miss.sum(axis=1)
    p_hit = np.clip(1.0 - p_miss, 0.0, 1.0)
    joint_hit = base - joint_miss
    post_miss = np.divide(joint_miss, p_miss[:, None], out=base.copy(), where=p_miss[:, None] > 0.0)
    post_hit = np.divide(joint_hit, p_hit[:, None], out=base.copy(), where=p_hit[:, None] > 0.0)
    return Outcomes(found, p_hit, post_hit, post_miss)


def expected_entropy(o: Outcomes) -> FloatArray:
    """E[S' | r_j] = (1 − P_F)(P_1 S(α¹) + P_0 S(α⁰)) for every candidate (bits)."""
    inner = o.p_hit * entropy_bits(o.post_hit) + (1.0 - o.p_hit) * entropy_bits(o.post_miss)
    return np.asarray((1.0 - o.p_found) * inner, dtype=np.float64)


class Infotaxis(ScaleFree):
    """The ``infotaxis`` planner variant (module docstring)."""

    name = "infotaxis"
    uses_survey = False

    def observe(self, sample: Sample, detection: bool) -> bool:
        self.learn(sample)
        return False  # legs are one γ: never abandoned

    def objective(self, seeker: Seeker, points: list[Vec], o: Outcomes) -> FloatArray:
        """The score to minimise at every candidate: here E[S' | r_j]."""
        return expected_entropy(o)

    def concentrated(self, seeker: Seeker) -> bool:
        """A detection was made and the belief holds at most ``info_stop_bits`` bits."""
        level = self.scale.level
        if level is None or seeker.psi_max <= level:
            return False
        return float(entropy_bits(seeker.lmap.p.ravel())) <= self._pc.info_stop_bits

    def next_point(self, seeker: Seeker, p: Vec, leg_mean: float) -> Vec | None:
        if self.refiner is not None or self.concentrated(seeker):
            return self.refine(seeker, p)
        pc = self._pc
        points = candidates(seeker.fence, p, pc.gamma_m, pc.info_directions)
        score = self.objective(seeker, points, outcomes(seeker.lmap, points))
        best = np.flatnonzero(score <= float(score.min()) + _TIE)
        j = int(best[0]) if best.size == 1 else int(seeker.rng.choice(best))
        return points[j]
