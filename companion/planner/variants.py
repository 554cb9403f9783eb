"""The planner variants behind one interface: what the Seeker asks a planner.

The :class:`~companion.seeker.Seeker` keeps what every planner observes (the samples'
map, the best readings, the mean wind, the leg in progress, the stop rules) and asks its
:class:`PlannerVariant` three things:

- ``detects(reading)``: is this reading a detection (the map's D of eqs. 21–24)?
- ``observe(sample, detection)``: every sample, for a planner's own memory; True
  abandons the current waypoint (the drivers then ask ``next_point`` at once);
- ``waypoint_budget``: how many waypoints the mission may take;
- ``next_point(seeker, p, leg_mean)``: the next waypoint from p after the seek leg whose
  mean reading was ``leg_mean`` (``None``: the planner has finished the mission);
- ``estimate(seeker)``: the best source estimate now.

Variants here:

- :class:`Metaheuristic` (``gs``, ``sa``, ``ts``, ``isa``): the metaheuristics of
  section 4 alone (eqs. 9–12), fixed steps, no survey.
- :class:`IsaLmls` (``isa-lmls``): the paper's method (Fig. 7): ISA whose lost-gradient
  moves head for the LMLS heuristic h (eqs. 27–28), after the deterministic survey. Our
  additions, each in its own module: in a swinging wind a high reading starts a zigzag up
  the plume's axis (``approach.py``) and h comes from the map with the false-alarm floor
  (the credible regions' map); a very high reading starts the passes over the estimate
  (``refine.py``), centred on the plume's upwind end (``plume_end.py``).

Every variant sees the world only through the Seeker's observations: no config of the
world or the scenario ever reaches it.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Protocol

import numpy as np

from companion.config import PlannerConfig
from companion.estimator import SourceEstimate, estimate_source
from companion.estimator.reading_scale import ReadingScale
from companion.estimator.wind_lines import WindLines
from companion.planner.annealing import temperature
from companion.planner.approach import UpwindZigzag
from companion.planner.directions import (
    DirectionRule,
    GreedySearch,
    ImprovedSimulatedAnnealing,
    SimulatedAnnealing,
    StepContext,
    TabuSearch,
    normalised_gradient,
    random_direction,
)
from companion.planner.geofence import Vec, unit
from companion.planner.integrated import (
    deviation,
    integrated_move,
    integrated_step_m,
    metaheuristic_step_m,
    normalised_leg_mean,
)
from companion.planner.plume_end import StrongReadings, pass_centre
from companion.planner.refine import CrossingRefiner
from companion.samples import Sample

if TYPE_CHECKING:
    from companion.seeker import Seeker


class PlannerVariant(Protocol):
    """What the Seeker asks a planner (see the module docstring)."""

    name: str
    uses_survey: bool  # fly the deterministic survey P0 -> P1 first

    @property
    def waypoint_budget(self) -> int: ...

    def detects(self, reading: float) -> bool: ...

    def observe(self, sample: Sample, detection: bool) -> bool: ...

    def next_point(self, seeker: Seeker, p: Vec, leg_mean: float) -> Vec | None: ...

    def estimate(self, seeker: Seeker) -> SourceEstimate: ...


class _FixedThreshold:
    """Detection on a fixed threshold of the raw reading (the paper's, DESIGN.md)."""

    def __init__(self, threshold: float, waypoint_budget: int) -> None:
        self.threshold = threshold
        self._budget = waypoint_budget

    @property
    def waypoint_budget(self) -> int:
        return self._budget

    def detects(self, reading: float) -> bool:
        return reading > self.threshold

    def observe(self, sample: Sample, detection: bool) -> bool:
        return False

    def estimate(self, seeker: Seeker) -> SourceEstimate:
        """The three best readings' centroid once one exceeded the threshold, else the map."""
        return estimate_source(
            seeker.tracker, seeker.lmap, significant=self.threshold, surveying=seeker.surveying
        )


def make_rule(name: str, pc: PlannerConfig) -> DirectionRule:
    """The direction rule of a section-4 planner (``isa-lmls`` uses ISA's)."""
    if name == "gs":
        return GreedySearch()
    if name == "sa":
        return SimulatedAnnealing()
    if name == "ts":
        return TabuSearch(tabu_length=pc.tabu_length, cone_deg=pc.tabu_cone_deg)
    if name in ("isa", "isa-lmls"):
        return ImprovedSimulatedAnnealing(pull=pc.isa_pull)
    raise ValueError(f"unknown direction rule {name!r}")


def _step_context(
    seeker: Seeker, p: Vec, leg_mean: float, prev: float | None, k: int
) -> StepContext:
    """Fig. 7's state at waypoint p_k: heading θ_k, Δψ (eq. 6 normalised), T_k (eq. 8)."""
    pc = seeker.planner_cfg
    heading = seeker.heading if seeker.heading is not None else random_direction(seeker.rng)
    delta_psi = 0.0 if prev is None else normalised_gradient(leg_mean, prev, seeker.psi_max)
    return StepContext(
        position=p,
        heading=heading,
        delta_psi=delta_psi,
        temperature=temperature(pc.t0, pc.delta_t, k, pc.t_min),
        best_xy=seeker.best_xy,
        worst_xy=seeker.worst_xy,
    )


def make_refiner(seeker: Seeker, pc: PlannerConfig) -> CrossingRefiner:
    """The crossing passes of ``refine.py`` with the ``refine_*`` settings."""
    return CrossingRefiner(
        seeker.fence, pc.gamma_m, pc.refine_half_m, pc.refine_max_passes,
        pc.refine_settle_m, pc.refine_collapse, pc.refine_settled_pairs,
    )  # fmt: skip


def strong_readings(pc: PlannerConfig) -> StrongReadings | None:
    """The store of the plume's strongest readings (``plume_end.py``), or None when
    ``refine_end_fraction`` is 0 (the passes then centre on the best readings)."""
    return StrongReadings(pc.refine_end_fraction) if pc.refine_end_fraction > 0 else None


def refine_point(
    seeker: Seeker,
    p: Vec,
    refiner: CrossingRefiner,
    strong: StrongReadings | None,
    end_across_m: float,
) -> Vec | None:
    """The next crossing pass over the best readings' centroid b (refine.py), b moved to
    the plume's upwind end when ``strong`` keeps the strong readings (plume_end.py)."""
    b = np.array(seeker.tracker.centroid())
    upwind = seeker.upwind()
    if strong is not None:
        b = pass_centre(b, upwind, strong.positions(), end_across_m)
    recent = seeker.recent
    tail = float(np.mean(recent)) if recent else 0.0
    tail_ratio = tail / seeker.psi_max if seeker.psi_max > 0.0 else 0.0
    return refiner.next_point(p, b, upwind, tail_ratio)


def ends_agree(ends: list[Vec], count: int, agree_m: float) -> bool:
    """The last ``count`` plume ends all lie within ``agree_m`` of the newest."""
    last = ends[-count:]
    if len(last) < count:
        return False
    return all(float(np.hypot(*(e - last[-1]))) <= agree_m for e in last)


def swinging(seeker: Seeker, pc: PlannerConfig) -> bool:
    """A swinging wind: the Seeker's ``wind_steadiness`` at most ``swing_steadiness``."""
    return seeker.wind_steadiness <= pc.swing_steadiness


def agreeing_count(seeker: Seeker, pc: PlannerConfig) -> int:
    """How many plume ends must agree: ``swing_end_count`` in a swinging wind, whose
    meanders fake plume ends, else ``end_count``."""
    return pc.swing_end_count if swinging(seeker, pc) else pc.end_count


def ends_near_newest(ends: list[Vec], count: int, agree_m: float) -> list[Vec]:
    """The newest plume end and every earlier one within ``agree_m`` of it, if they are
    at least ``count``; else none. Unlike :func:`ends_agree`, ends that are not in a row
    count: a surge lost in a puff gap between two good ends does not reset the tally."""
    if not ends:
        return []
    near = [e for e in ends if float(np.hypot(*(e - ends[-1]))) <= agree_m]
    return near if len(near) >= count else []


def scale_free_estimate(
    seeker: Seeker,
    scale: ReadingScale,
    strong: StrongReadings | None,
    pc: PlannerConfig,
    lines: WindLines | None = None,
) -> SourceEstimate:
    """The scale-free planners' source estimate: the three best readings' centroid once a
    reading passed the learned detection level (``ReadingScale``), else the map; with
    ``surge_estimate = "plume-end"`` (or ``"wind-lines"``) that centroid moved upwind to
    the plume's upwind end (``plume_end.pass_centre``), where an intermittent plume's
    source is; given ``lines``, that point pulled onto the strong readings' recent-wind
    lines (``wind_lines.py``)."""
    level = scale.level
    est = estimate_source(
        seeker.tracker, seeker.lmap,
        significant=math.inf if level is None else level, surveying=False,
    )  # fmt: skip
    if est.method != "readings" or pc.surge_estimate == "readings" or strong is None:
        return est
    b = np.array([est.x_m, est.y_m])
    c = pass_centre(b, seeker.upwind(), strong.positions(), pc.refine_end_across_m)
    if lines is not None and len(lines) > 0:
        c = lines.nearest_point(c, pc.lines_prior)
    return SourceEstimate(x_m=float(c[0]), y_m=float(c[1]), method="readings")


class ScaleFree:
    """What the scale-free planners share (``surge-lmls`` and the peers): detections on
    the learned level of :class:`ReadingScale` (the same decisions for any linear sensor
    scale), the store of strong readings, the refine passes that end the mission, the
    ``surge_waypoint_budget`` and :func:`scale_free_estimate`."""

    def __init__(self, pc: PlannerConfig) -> None:
        self._pc = pc
        self.scale = ReadingScale(pc.scale_k, pc.scale_min_samples, pc.scale_floor_quantile)
        self._strong = strong_readings(pc)
        self.refiner: CrossingRefiner | None = None

    @property
    def waypoint_budget(self) -> int:
        return self._pc.surge_waypoint_budget

    def detects(self, reading: float) -> bool:
        return self.scale.detects(reading)

    def learn(self, sample: Sample) -> None:
        """Take a sample into the scale and the strong readings."""
        self.scale.add(sample.reading)
        if self._strong is not None:
            self._strong.add(sample.reading, sample.x_m, sample.y_m)

    def refine(self, seeker: Seeker, p: Vec) -> Vec | None:
        """The next crossing pass (``refine_point``); None: the passes ended the mission."""
        if self.refiner is None:
            self.refiner = make_refiner(seeker, self._pc)
        return refine_point(seeker, p, self.refiner, self._strong, self._pc.refine_end_across_m)

    def estimate(self, seeker: Seeker) -> SourceEstimate:
        return scale_free_estimate(seeker, self.scale, self._strong, self._pc)


class Metaheuristic(_FixedThreshold):
    """``gs``, ``sa``, ``ts``, ``isa``: a section-4 direction rule with fixed steps."""

    uses_survey = False

    def __init__(self, name: str, pc: PlannerConfig, threshold: float) -> None:
        super().__init__(threshold, pc.waypoint_budget)
        self.name = name
        self._rule = make_rule(name, pc)
        self._prev_leg_mean: float | None = None
        self._steps = 0

    def next_point(self, seeker: Seeker, p: Vec, leg_mean: float) -> Vec | None:
        pc = seeker.planner_cfg
        ctx = _step_context(seeker, p, leg_mean, self._prev_leg_mean, self._steps)
        self._prev_leg_mean = leg_mean
        self._steps += 1
        move = self._rule.choose(ctx, pc.epsilon, seeker.rng)
        step = move.direction * metaheuristic_step_m(pc.gamma_m, pc.zeta, move)
        length = float(np.hypot(*step))
        return seeker.fence.place(p, unit(step, fallback=move.direction), length, pc.gamma_m)


class IsaLmls(_FixedThreshold):
    """``isa-lmls``: the paper's Fig. 7 with our three additions (module docstring)."""

    name = "isa-lmls"
    uses_survey = True

    def __init__(self, pc: PlannerConfig, threshold: float) -> None:
        super().__init__(threshold, pc.waypoint_budget)
        self._pc = pc
        self._rule = make_rule("isa-lmls", pc)
        self._prev_leg_mean: float | None = None
        self._steps = 0
        self.refiner: CrossingRefiner | None = None
        self.approach: UpwindZigzag | None = None
        self._strong = strong_readings(pc)

    def observe(self, sample: Sample, detection: bool) -> bool:
        if self._strong is not None:
            self._strong.add(sample.reading, sample.x_m, sample.y_m)
        return False

    def next_point(self, seeker: Seeker, p: Vec, leg_mean: float) -> Vec | None:
        pc = self._pc
        if self.refiner is None and seeker.psi_max >= pc.refine_reading:
            self.refiner = make_refiner(seeker, pc)
        if self.refiner is not None:
            return self._refine_point(seeker, p, self.refiner)
        point = self._approach_point(seeker, p)
        if point is not None:
            return point
        ctx = _step_context(seeker, p, leg_mean, self._prev_leg_mean, self._steps)
        self._prev_leg_mean = leg_mean
        self._steps += 1
        # In a swinging wind the paper's map has zeroed the source's cell in most
        # missions (docs/benchmarks/lmls.md, "Calibration"): h comes from the map with
        # the false-alarm floor there, which keeps it, and leans upwind less.
        swings = swinging(seeker, pc)
        h_map = seeker.region_map if swings else seeker.lmap
        lean = pc.swing_heuristic_upwind_pull if swings else pc.heuristic_upwind_pull
        h = np.array(h_map.most_probable())
        move = integrated_move(
            ctx, h, pc.epsilon, pc.isa_pull, seeker.rng, seeker.leg_upwind, pc.upwind_pull, lean
        )
        psi_norm = normalised_leg_mean(leg_mean, seeker.psi_max, pc.step_cap)
        step = move.direction * integrated_step_m(pc.gamma_m, psi_norm)
        step = step + deviation(pc.beta_m, seeker.rng)  # + β (eqs. 27–28)
        length = float(np.hypot(*step))
        return seeker.fence.place(p, unit(step, fallback=move.direction), length, pc.gamma_m)

    def _refine_point(self, seeker: Seeker, p: Vec, refiner: CrossingRefiner) -> Vec | None:
        return refine_point(seeker, p, refiner, self._strong, self._pc.refine_end_across_m)

    def _approach_point(self, seeker: Seeker, p: Vec) -> Vec | None:
        """The next zigzag leg after a high reading (approach.py), or None: not (or no more)."""
        pc = self._pc
        if seeker.best_xy is None:
            return None
        if self.approach is None:
            if seeker.psi_max < pc.approach_reading or not np.any(seeker.wind_mean):
                return None
            if not swinging(seeker, pc):
                return None  # a steady wind: ISA climbs the plume without the zigzag
            self.approach = UpwindZigzag(
                seeker.fence, pc.gamma_m, pc.approach_half_m, pc.approach_pitch_m,
                pc.approach_max_legs, pc.approach_clean_legs,
            )  # fmt: skip
        return self.approach.next_point(
            p, seeker.best_xy, -seeker.wind_mean, seeker.last_leg_detected
        )
