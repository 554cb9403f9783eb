"""The Seeker: the paper's whole method as one pure, synchronous, seeded object.

The batch simulator (``sim.batch``) and the asyncio flight app drive the very same
object: they feed it every :class:`~companion.samples.Sample` with :meth:`Seeker.add_sample`
and ask :meth:`Seeker.next_waypoint` at the start and whenever the current waypoint is
reached (or given up). ``None`` means the mission is over; ``stop_reason`` says why.
No I/O, no clock, no asyncio: randomness comes in as a ``numpy.random.Generator``.

Planners (``planner`` argument, default ``cfg.planner.name``):

- ``gs``, ``sa``, ``ts``, ``isa``: the metaheuristics of section 4 alone (eqs. 9–12),
  no survey, fixed steps (see ``companion.planner.integrated``).
- ``isa-lmls``: the paper's method (Fig. 7): the deterministic survey P0 → P1, then ISA
  whose lost-gradient moves head for the LMLS heuristic h (eqs. 27–28). Our additions,
  each in its own module: in a swinging wind a high reading starts a zigzag up the
  plume's axis (``planner.approach``), and h comes from the map with the false-alarm
  floor (``region_map``, the credible regions' map); a very high reading starts the passes
  over the estimate (``planner.refine``), centred on the plume's upwind end
  (``planner.plume_end``).

Fig. 7 at every waypoint p_k (phase "seek"): [ψ_k] is the mean reading of the leg
p_{k−1} → p_k, Δψ = ([ψ_k] − [ψ_{k−1}]) / ψ_max (eq. 6 on normalised readings), T_k =
T0 − k ΔT (eq. 8) counted over seek waypoints, λ ~ U(0, 1) against Λ(T) (eq. 7).

Stop conditions, checked in this order: an external stop (``request_stop``), a very
high reading (``cfg.planner.stop_reading``, checked on every sample), low battery
(below ``cfg.battery.reserve``), the waypoint budget (``cfg.planner.waypoint_budget``
waypoints handed out, survey included).
"""

from __future__ import annotations

import math
from collections import deque
from typing import Literal

import numpy as np

from companion.config import Config
from companion.estimator import (
    CredibleRegion,
    LikelihoodMap,
    ReadingTracker,
    SourceEstimate,
    estimate_source,
)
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
from companion.planner.geofence import Geofence, Vec, unit
from companion.planner.integrated import (
    deviation,
    integrated_move,
    integrated_step_m,
    metaheuristic_step_m,
    normalised_leg_mean,
)
from companion.planner.plume_end import StrongReadings, pass_centre
from companion.planner.refine import CrossingRefiner
from companion.planner.survey import Survey
from companion.samples import Sample, Waypoint

PLANNER_NAMES: tuple[str, ...] = ("gs", "sa", "ts", "isa", "isa-lmls")
Phase = Literal["survey", "seek", "done"]


def make_rule(name: str, cfg: Config) -> DirectionRule:
    """The direction rule of a section-4 planner (``isa-lmls`` uses ISA's)."""
    pc = cfg.planner
    if name == "gs":
        return GreedySearch()
    if name == "sa":
        return SimulatedAnnealing()
    if name == "ts":
        return TabuSearch(tabu_length=pc.tabu_length, cone_deg=pc.tabu_cone_deg)
    if name in ("isa", "isa-lmls"):
        return ImprovedSimulatedAnnealing(pull=pc.isa_pull)
    raise ValueError(f"unknown planner {name!r}; choose one of {', '.join(PLANNER_NAMES)}")


class Seeker:
    """Takes samples, answers the next waypoint and the best source estimate now."""

    def __init__(self, cfg: Config, rng: np.random.Generator, planner: str | None = None) -> None:
        name = cfg.planner.name if planner is None else planner
        self.planner: str = name
        self._rule = make_rule(name, cfg)
        self.cfg = cfg
        self._rng = rng
        pc = cfg.planner
        self.fence = Geofence.from_arena(cfg.arena.bounds, cfg.arena.geofence_margin_m, pc.gamma_m)
        self.lmap: LikelihoodMap = LikelihoodMap(cfg.estimator, cfg.arena.bounds)
        # The credible regions come from a map with the false-alarm floor credible_false_alarm,
        # tempered by credible_kappa (credible_region.py); in a swinging wind h comes from it
        # too, in a steady one from the paper's map (_seek_point).
        ec = cfg.estimator
        self.region_map: LikelihoodMap = (
            self.lmap
            if ec.credible_false_alarm == ec.false_alarm
            else LikelihoodMap(
                ec.model_copy(update={"false_alarm": ec.credible_false_alarm}), cfg.arena.bounds
            )
        )
        self.tracker = ReadingTracker()
        self._survey = Survey(pc.survey, self.fence, pc.gamma_m) if name == "isa-lmls" else None
        self.phase: Phase = "survey" if self._survey is not None else "seek"
        self.stop_reason: str | None = None
        self._stopped_in: Phase | None = None
        self.waypoints: list[Waypoint] = []
        self.samples_taken = 0
        self.detections = 0
        self._seek_steps = 0
        # The leg in progress: from the position at the last next_waypoint call.
        self._leg_start: Vec | None = None
        self._leg_sum = 0.0
        self._leg_n = 0
        self._leg_detections = 0
        self._leg_wind = np.zeros(2)
        self._last_reading: float | None = None
        self._prev_leg_mean: float | None = None
        self._heading: Vec | None = None
        self._leg_upwind: Vec | None = None  # -mean wind of a leg with detections
        self._refiner: CrossingRefiner | None = None
        self._approach: UpwindZigzag | None = None
        self._last_leg_detected = False
        self._strong = (
            StrongReadings(pc.refine_end_fraction)
            if name == "isa-lmls" and pc.refine_end_fraction > 0.0
            else None
        )
        self._wind_mean = np.zeros(2)
        self._speed_mean = 0.0
        self._wind_t_s: float | None = None
        self._wind_t0_s: float | None = None
        tail_n = max(1, round(cfg.sensors.sample_rate_hz * pc.tail_s))
        self._recent: deque[float] = deque(maxlen=tail_n)  # the last readings of the leg
        self._psi_max = 0.0
        self._worst: tuple[float, Vec] | None = None
        self._best_xy: Vec | None = None
        # Map feeding (at most every map_update_interval_s; the gap's highest reading).
        self._map_t_s: float | None = None
        self._pending: tuple[Sample, bool] | None = None

    # ------------------------------------------------------------------ input
    def add_sample(self, sample: Sample) -> bool:
        """Feed one sample to the map and the reading history; returns the detection.

        Readings or positions that are not finite are rejected with ``ValueError``.
        A reading at or above ``stop_reading`` ends the mission (``high_reading``).
        """
        for field_name in ("t_s", "x_m", "y_m", "reading", "wind_u_mps", "wind_v_mps"):
            value = getattr(sample, field_name)
            if not math.isfinite(value):
                raise ValueError(f"sample.{field_name} must be finite, got {value!r}")
        detection = sample.reading > self.cfg.estimator.threshold
        self.samples_taken += 1
        self.detections += int(detection)
        self.tracker.add(sample.reading, sample.x_m, sample.y_m)
        if self._strong is not None:
            self._strong.add(sample.reading, sample.x_m, sample.y_m)
        self._feed_map(sample, detection)
        self._leg_sum += sample.reading
        self._leg_n += 1
        self._leg_detections += int(detection)
        self._leg_wind += (sample.wind_u_mps, sample.wind_v_mps)
        self._update_wind_mean(sample)
        self._last_reading = sample.reading
        self._recent.append(sample.reading)
        if sample.reading > self._psi_max or self._best_xy is None:
            self._psi_max = max(self._psi_max, sample.reading)
            top = self.tracker.top()
            self._best_xy = np.array([top[0][1], top[0][2]])
        if self._worst is None or sample.reading < self._worst[0]:
            self._worst = (sample.reading, np.array([sample.x_m, sample.y_m]))
        if sample.reading >= self.cfg.planner.stop_reading and self.phase != "done":
            self._stop("high_reading")
        return detection

    def _update_wind_mean(self, sample: Sample) -> None:
        """Mean of the measured wind (and of its speed) over the last ``wind_tau_s``.

        Until ``wind_tau_s`` has passed since the first sample, the weight of a new
        sample is at least dt / (elapsed + dt), so the mean is the plain mean of all the
        wind seen so far (at a steady sample rate) rather than one dominated by the first
        gust.
        """
        wind = np.array([sample.wind_u_mps, sample.wind_v_mps])
        speed = math.hypot(sample.wind_u_mps, sample.wind_v_mps)
        if self._wind_t_s is None or self._wind_t0_s is None:
            self._wind_mean = wind
            self._speed_mean = speed
            self._wind_t0_s = sample.t_s
        else:
            dt = max(sample.t_s - self._wind_t_s, 0.0)
            elapsed = sample.t_s - self._wind_t0_s
            a = 1.0 - math.exp(-dt / self.cfg.planner.wind_tau_s)
            if dt > 0.0:
                a = max(a, dt / (elapsed + dt))  # the (n+1)-th sample of a plain mean: 1/(n+1)
            self._wind_mean = self._wind_mean + a * (wind - self._wind_mean)
            self._speed_mean += a * (speed - self._speed_mean)
        self._wind_t_s = sample.t_s

    @property
    def mean_wind_mps(self) -> tuple[float, float]:
        """The mean measured wind (u, v) the planner leans against (``wind_tau_s``)."""
        return (float(self._wind_mean[0]), float(self._wind_mean[1]))

    @property
    def wind_steadiness(self) -> float:
        """|mean wind| / mean wind speed over ``wind_tau_s``: 1 in a steady wind, less the
        more the direction swings (about exp(−σ²/2) for a direction std σ; 1 before any
        wind is measured)."""
        if self._speed_mean <= 0.0:
            return 1.0
        return min(1.0, float(np.hypot(*self._wind_mean)) / self._speed_mean)

    def _heading_or_x(self) -> Vec:
        return self._heading if self._heading is not None else np.array([1.0, 0.0])

    def _feed_map(self, sample: Sample, detection: bool) -> None:
        interval = self.cfg.planner.map_update_interval_s
        if interval <= 0.0:
            self._update_map(sample, detection)
            return
        if self._pending is None or sample.reading > self._pending[0].reading:
            self._pending = (sample, detection)
        if self._map_t_s is None or sample.t_s - self._map_t_s >= interval:
            self.flush_map()
            self._map_t_s = sample.t_s  # the next gap starts now

    def flush_map(self) -> None:
        """Feed the map the sample held back by ``map_update_interval_s``, if any."""
        if self._pending is not None:
            sample, detection = self._pending
            self._pending = None
            self._update_map(sample, detection)

    def _update_map(self, sample: Sample, detection: bool) -> None:
        fields = (sample.t_s, sample.x_m, sample.y_m, sample.wind_u_mps, sample.wind_v_mps)
        self.lmap.update(*fields, detection)
        if self.region_map is not self.lmap:
            self.region_map.update(*fields, detection)

    def request_stop(self, reason: str) -> None:
        """An external stop (emergency, operator, failsafe): the mission is over."""
        if self.phase != "done":
            self._stop(f"external:{reason}")

    def _stop(self, reason: str) -> None:
        self.stop_reason = reason
        self._stopped_in = self.phase
        self.phase = "done"

    # ----------------------------------------------------------------- output
    def next_waypoint(
        self, x_m: float, y_m: float, battery_left: float | None = None
    ) -> Waypoint | None:
        """The next waypoint from the UAV's position (x_m, y_m), or None: mission over."""
        if not (math.isfinite(x_m) and math.isfinite(y_m)):
            raise ValueError(f"position must be finite, got ({x_m!r}, {y_m!r})")
        if self.phase == "done":
            return None
        if battery_left is not None and battery_left < self.cfg.battery.reserve:
            self._stop("low_battery")
            return None
        if len(self.waypoints) >= self.cfg.planner.waypoint_budget:
            self._stop("waypoint_budget")
            return None
        p = np.array([x_m, y_m], dtype=np.float64)
        leg_mean = self._close_leg(p)
        point: Vec | None = None
        if self._survey is not None and self.phase == "survey":
            point = self._survey.next_point(p)
            if point is None:
                self.phase = "seek"
        if point is None:
            point = self._seek_point(p, leg_mean)
        if point is None:
            self._stop("high_reading")  # the crossing passes after a very high reading
            return None
        k = len(self.waypoints)
        wp = Waypoint(k=k, x_m=float(point[0]), y_m=float(point[1]), phase=self.phase)
        self.waypoints.append(wp)
        return wp

    def _close_leg(self, p: Vec) -> float:
        """End the leg that arrives at p: its mean reading [ψ_k], heading θ_k; start the next."""
        if self._leg_n > 0:
            leg_mean = self._leg_sum / self._leg_n
        elif self._last_reading is not None:
            leg_mean = self._last_reading
        else:
            leg_mean = 0.0
        if self._leg_start is not None and float(np.hypot(*(p - self._leg_start))) > 1e-6:
            self._heading = unit(p - self._leg_start)
        self._leg_start = p
        self._last_leg_detected = self._leg_detections > 0
        self._leg_upwind = (
            unit(-self._wind_mean) if self._leg_detections and np.any(self._wind_mean) else None
        )
        self._leg_sum, self._leg_n, self._leg_detections = 0.0, 0, 0
        self._leg_wind = np.zeros(2)
        return leg_mean

    def _seek_point(self, p: Vec, leg_mean: float) -> Vec | None:
        pc = self.cfg.planner
        refine = self.planner == "isa-lmls" and self._psi_max >= pc.refine_reading
        if refine and self._refiner is None:
            self._refiner = CrossingRefiner(
                self.fence, pc.gamma_m, pc.refine_half_m, pc.refine_max_passes,
                pc.refine_settle_m, pc.refine_collapse, pc.refine_settled_pairs,
            )  # fmt: skip
        if self._refiner is not None:
            top = self.tracker.top()
            b = np.array([sum(r[1] for r in top), sum(r[2] for r in top)]) / len(top)
            upwind = -self._wind_mean if np.any(self._wind_mean) else -self._heading_or_x()
            if self._strong is not None:  # fly over the plume's upwind end (plume_end.py)
                b = pass_centre(b, upwind, self._strong.positions(), pc.refine_end_across_m)
            tail = float(np.mean(self._recent)) if self._recent else 0.0
            tail_ratio = tail / self._psi_max if self._psi_max > 0.0 else 0.0
            return self._refiner.next_point(p, b, upwind, tail_ratio)
        point = self._approach_point(p)
        if point is not None:
            return point
        prev = self._prev_leg_mean
        self._prev_leg_mean = leg_mean
        heading = self._heading if self._heading is not None else random_direction(self._rng)
        delta_psi = 0.0 if prev is None else normalised_gradient(leg_mean, prev, self._psi_max)
        ctx = StepContext(
            position=p,
            heading=heading,
            delta_psi=delta_psi,
            temperature=temperature(pc.t0, pc.delta_t, self._seek_steps, pc.t_min),
            best_xy=self._best_xy,
            worst_xy=None if self._worst is None else self._worst[1],
        )
        self._seek_steps += 1
        if self.planner == "isa-lmls":
            # In a swinging wind the paper's map has zeroed the source's cell in most
            # missions (docs/benchmarks/lmls.md, "Calibration"): h comes from the map with
            # the false-alarm floor there, which keeps it, and leans upwind less.
            swinging = self.wind_steadiness <= pc.swing_steadiness
            h_map = self.region_map if swinging else self.lmap
            lean = pc.swing_heuristic_upwind_pull if swinging else pc.heuristic_upwind_pull
            h = np.array(h_map.most_probable())
            move = integrated_move(
                ctx, h, pc.epsilon, pc.isa_pull, self._rng, self._leg_upwind, pc.upwind_pull, lean
            )
            psi_norm = normalised_leg_mean(leg_mean, self._psi_max, pc.step_cap)
            step = move.direction * integrated_step_m(pc.gamma_m, psi_norm)
            step = step + deviation(pc.beta_m, self._rng)  # + β (eqs. 27–28)
        else:
            move = self._rule.choose(ctx, pc.epsilon, self._rng)
            step = move.direction * metaheuristic_step_m(pc.gamma_m, pc.zeta, move)
        length = float(np.hypot(*step))
        return self.fence.place(p, unit(step, fallback=move.direction), length, pc.gamma_m)

    def _approach_point(self, p: Vec) -> Vec | None:
        """The next zigzag leg after a high reading (approach.py), or None: not (or no more)."""
        pc = self.cfg.planner
        if self.planner != "isa-lmls" or self._best_xy is None:
            return None
        if self._approach is None:
            if self._psi_max < pc.approach_reading or not np.any(self._wind_mean):
                return None
            if self.wind_steadiness > pc.swing_steadiness:
                return None  # a steady wind: ISA climbs the plume without the zigzag
            self._approach = UpwindZigzag(
                self.fence, pc.gamma_m, pc.approach_half_m, pc.approach_pitch_m,
                pc.approach_max_legs, pc.approach_clean_legs,
            )  # fmt: skip
        return self._approach.next_point(
            p, self._best_xy, -self._wind_mean, self._last_leg_detected
        )

    # -------------------------------------------------------------- estimates
    def credible_p(self) -> np.ndarray:
        """The map the credible regions are taken from: ``region_map``'s p^κ."""
        return self.region_map.tempered_p(self.cfg.estimator.credible_kappa)

    def credible_region(self, mass: float) -> CredibleRegion:
        """The smallest set of cells holding ``mass`` of :meth:`credible_p`."""
        return self.region_map.credible_region(mass, self.cfg.estimator.credible_kappa)

    def estimate(self) -> SourceEstimate:
        """The best source estimate now: the three best readings' centroid, else the map."""
        surveying = self.phase == "survey" or self._stopped_in == "survey"
        return estimate_source(
            self.tracker, self.lmap, significant=self.cfg.estimator.threshold, surveying=surveying
        )
