"""The Seeker: the paper's whole method as one pure, synchronous, seeded object.

The batch simulator (``sim.batch``) and the asyncio flight app drive the very same
object: they feed it every :class:`~companion.samples.Sample` with :meth:`Seeker.add_sample`
and ask :meth:`Seeker.next_waypoint` at the start and whenever the current waypoint is
reached (or given up). ``None`` means the mission is over; ``stop_reason`` says why.
No I/O, no clock, no asyncio: randomness comes in as a ``numpy.random.Generator``.

The Seeker is built from :class:`SeekerSettings`: the planner, estimator, arena,
sampling and battery settings and nothing else, so nothing of the simulated world or the
scenario (the truth) can reach it. It keeps what every planner observes (the LMLS maps,
the best readings, the mean wind, the leg in progress) and asks its planner variant
(``companion.planner.variants``: one object behind one interface per planner name) for
detections, waypoints and the estimate.

Planners (``planner`` argument, default ``settings.planner.name``):

- ``gs``, ``sa``, ``ts``, ``isa``: the metaheuristics of section 4 alone (eqs. 9–12),
  no survey, fixed steps (see ``companion.planner.integrated``).
- ``isa-lmls``: the paper's method (Fig. 7) with our additions (``variants.IsaLmls``).
- ``surge-lmls``: the seeker in the wild (``planner/surge_lmls.py``).
- ``infotaxis``, ``sai``, ``surge-cast``: the field's peers on the same bench
  (``planner/infotaxis.py``, ``planner/sai.py``, ``planner/surge_cast.py``).

Fig. 7 at every waypoint p_k (phase "seek"): [ψ_k] is the mean reading of the leg
p_{k−1} → p_k, Δψ = ([ψ_k] − [ψ_{k−1}]) / ψ_max (eq. 6 on normalised readings), T_k =
T0 − k ΔT (eq. 8) counted over seek waypoints, λ ~ U(0, 1) against Λ(T) (eq. 7).

Stop conditions, checked in this order: an external stop (``request_stop``), a very
high reading (``planner.stop_reading``, checked on every sample), low battery
(below ``battery_reserve``), the waypoint budget (``planner.waypoint_budget``
waypoints handed out, survey included).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from companion.config import Config, EstimatorConfig, PlannerConfig
from companion.estimator import (
    CredibleRegion,
    LikelihoodMap,
    ReadingTracker,
    SourceEstimate,
)
from companion.planner.geofence import Geofence, Vec, unit
from companion.planner.infotaxis import Infotaxis
from companion.planner.sai import SpaceAwareInfotaxis
from companion.planner.surge_cast import SurgeCast
from companion.planner.surge_lmls import SurgeLmls
from companion.planner.survey import Survey
from companion.planner.variants import IsaLmls, Metaheuristic, PlannerVariant
from companion.samples import Sample, Waypoint

PLANNER_NAMES: tuple[str, ...] = (
    "gs", "sa", "ts", "isa", "isa-lmls", "surge-lmls", "infotaxis", "sai", "surge-cast"
)  # fmt: skip
Phase = Literal["survey", "seek", "done"]
SEEKER_STREAM = 0x5EE4  # a mission's seeker Generator: SeedSequence([scenario seed, SEEKER_STREAM])


def seeker_rng(seed: int) -> np.random.Generator:
    """The Seeker's Generator for a mission seed: the same in the app and the simulator."""
    return np.random.default_rng(np.random.SeedSequence([seed, SEEKER_STREAM]))


Bounds = tuple[float, float, float, float]


@dataclass(frozen=True)
class SeekerSettings:
    """All a Seeker is told: planner, estimator, arena, sampling and battery settings."""

    planner: PlannerConfig
    estimator: EstimatorConfig
    arena_bounds: Bounds  # (x_min, x_max, y_min, y_max), arena frame, m
    geofence_margin_m: float
    sample_rate_hz: float
    battery_reserve: float  # the mission finishes below this charge (fraction of 1)

    @classmethod
    def from_config(cls, cfg: Config) -> SeekerSettings:
        """The Seeker's part of a mission config (never its world or scenario)."""
        return cls(
            planner=cfg.planner,
            estimator=cfg.estimator,
            arena_bounds=cfg.arena.bounds,
            geofence_margin_m=cfg.arena.geofence_margin_m,
            sample_rate_hz=cfg.sensors.sample_rate_hz,
            battery_reserve=cfg.battery.reserve,
        )


def make_variant(name: str, settings: SeekerSettings) -> PlannerVariant:
    """The planner object for a planner name (ValueError naming the known ones)."""
    threshold = settings.estimator.threshold
    if name == "isa-lmls":
        return IsaLmls(settings.planner, threshold)
    if name == "surge-lmls":
        return SurgeLmls(settings.planner)
    if name == "infotaxis":
        return Infotaxis(settings.planner)
    if name == "sai":
        return SpaceAwareInfotaxis(settings.planner)
    if name == "surge-cast":
        return SurgeCast(settings.planner)
    if name in ("gs", "sa", "ts", "isa"):
        return Metaheuristic(name, settings.planner, threshold)
    raise ValueError(f"unknown planner {name!r}; choose one of {', '.join(PLANNER_NAMES)}")


class Seeker:
    """Takes samples, answers the next waypoint and the best source estimate now."""

    def __init__(
        self, settings: SeekerSettings, rng: np.random.Generator, planner: str | None = None
    ) -> None:
        pc = settings.planner
        name = pc.name if planner is None else planner
        self.variant: PlannerVariant = make_variant(name, settings)
        self.planner: str = name
        self.settings = settings
        self.rng = rng
        self.fence = Geofence.from_arena(
            settings.arena_bounds, settings.geofence_margin_m, pc.gamma_m
        )
        self.lmap: LikelihoodMap = LikelihoodMap(settings.estimator, settings.arena_bounds)
        # The credible regions come from a map with the false-alarm floor credible_false_alarm,
        # tempered by credible_kappa (credible_region.py); planners may steer by it too.
        ec = settings.estimator
        self.region_map: LikelihoodMap = (
            self.lmap
            if ec.credible_false_alarm == ec.false_alarm
            else LikelihoodMap(
                ec.model_copy(update={"false_alarm": ec.credible_false_alarm}),
                settings.arena_bounds,
            )
        )
        self.tracker = ReadingTracker()
        self._survey = (
            Survey(pc.survey, self.fence, pc.gamma_m) if self.variant.uses_survey else None
        )
        self.phase: Phase = "survey" if self._survey is not None else "seek"
        self.stop_reason: str | None = None
        self._stopped_in: Phase | None = None
        self.waypoints: list[Waypoint] = []
        self.samples_taken = 0
        self.detections = 0
        # The leg in progress: from the position at the last next_waypoint call.
        self._leg_start: Vec | None = None
        self._leg_sum = 0.0
        self._leg_n = 0
        self._leg_detections = 0
        self._last_reading: float | None = None
        self.heading: Vec | None = None  # θ_k: the direction of the last leg
        self.leg_upwind: Vec | None = None  # -mean wind at the end of a leg with detections
        self.last_leg_detected = False
        self.wind_mean = np.zeros(2)
        self._speed_mean = 0.0
        self._wind_t_s: float | None = None
        self._wind_t0_s: float | None = None
        tail_n = max(1, round(settings.sample_rate_hz * pc.tail_s))
        self.recent: deque[float] = deque(maxlen=tail_n)  # the last readings of the leg
        self.psi_max = 0.0
        self._worst: tuple[float, Vec] | None = None
        self.best_xy: Vec | None = None
        # Map feeding (at most every map_update_interval_s; the gap's highest reading).
        self._map_t_s: float | None = None
        self._pending: tuple[Sample, bool] | None = None
        # Called with every (sample, detection) the maps take: a study can feed maps of
        # its own the very same updates (benchmarks/bench_credible.py).
        self.map_listeners: list[Callable[[Sample, bool], None]] = []
        # The planner abandoned the current waypoint: the driver asks next_waypoint now.
        self.wants_new_waypoint = False

    @property
    def planner_cfg(self) -> PlannerConfig:
        """The planner settings (``settings.planner``)."""
        return self.settings.planner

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
        detection = self.variant.detects(sample.reading)
        self.samples_taken += 1
        self.detections += int(detection)
        self.tracker.add(sample.reading, sample.x_m, sample.y_m)
        if self.variant.observe(sample, detection) and self.phase != "done":
            self.wants_new_waypoint = True
        self._feed_map(sample, detection)
        self._leg_sum += sample.reading
        self._leg_n += 1
        self._leg_detections += int(detection)
        self._update_wind_mean(sample)
        self._last_reading = sample.reading
        self.recent.append(sample.reading)
        if sample.reading > self.psi_max or self.best_xy is None:
            self.psi_max = max(self.psi_max, sample.reading)
            top = self.tracker.top()
            self.best_xy = np.array([top[0][1], top[0][2]])
        if self._worst is None or sample.reading < self._worst[0]:
            self._worst = (sample.reading, np.array([sample.x_m, sample.y_m]))
        if sample.reading >= self.planner_cfg.stop_reading and self.phase != "done":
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
            self.wind_mean = wind
            self._speed_mean = speed
            self._wind_t0_s = sample.t_s
        else:
            dt = max(sample.t_s - self._wind_t_s, 0.0)
            elapsed = sample.t_s - self._wind_t0_s
            a = 1.0 - math.exp(-dt / self.planner_cfg.wind_tau_s)
            if dt > 0.0:
                a = max(a, dt / (elapsed + dt))  # the (n+1)-th sample of a plain mean: 1/(n+1)
            self.wind_mean = self.wind_mean + a * (wind - self.wind_mean)
            self._speed_mean += a * (speed - self._speed_mean)
        self._wind_t_s = sample.t_s

    @property
    def mean_wind_mps(self) -> tuple[float, float]:
        """The mean measured wind (u, v) the planner leans against (``wind_tau_s``)."""
        return (float(self.wind_mean[0]), float(self.wind_mean[1]))

    @property
    def wind_steadiness(self) -> float:
        """|mean wind| / mean wind speed over ``wind_tau_s``: 1 in a steady wind, less the
        more the direction swings (about exp(−σ²/2) for a direction std σ; 1 before any
        wind is measured)."""
        if self._speed_mean <= 0.0:
            return 1.0
        return min(1.0, float(np.hypot(*self.wind_mean)) / self._speed_mean)

    def upwind(self) -> Vec:
        """Against the mean wind; against the last heading (or −x) before any wind."""
        if self.wind_mean[0] != 0.0 or self.wind_mean[1] != 0.0:
            return np.asarray(-self.wind_mean, dtype=np.float64)
        return -(self.heading if self.heading is not None else np.array([1.0, 0.0]))

    @property
    def worst_xy(self) -> Vec | None:
        """Where the lowest reading so far was taken (None before any sample)."""
        return None if self._worst is None else self._worst[1]

    @property
    def surveying(self) -> bool:
        """In the survey, or stopped during it (the estimate then comes from the map)."""
        return self.phase == "survey" or self._stopped_in == "survey"

    def _feed_map(self, sample: Sample, detection: bool) -> None:
        interval = self.planner_cfg.map_update_interval_s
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
        for listener in self.map_listeners:
            listener(sample, detection)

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
        self.wants_new_waypoint = False
        if self.phase == "done":
            return None
        if battery_left is not None and battery_left < self.settings.battery_reserve:
            self._stop("low_battery")
            return None
        if len(self.waypoints) >= self.variant.waypoint_budget:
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
            point = self.variant.next_point(self, p, leg_mean)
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
            self.heading = unit(p - self._leg_start)
        self._leg_start = p
        self.last_leg_detected = self._leg_detections > 0
        self.leg_upwind = (
            unit(-self.wind_mean) if self._leg_detections and np.any(self.wind_mean) else None
        )
        self._leg_sum, self._leg_n, self._leg_detections = 0.0, 0, 0
        return leg_mean

    # -------------------------------------------------------------- estimates
    def credible_p(self) -> np.ndarray:
        """The map the credible regions are taken from: ``region_map``'s p^κ."""
        return self.region_map.tempered_p(self.settings.estimator.credible_kappa)

    def credible_region(self, mass: float) -> CredibleRegion:
        """The smallest set of cells holding ``mass`` of :meth:`credible_p`."""
        return self.region_map.credible_region(mass, self.settings.estimator.credible_kappa)

    def estimate(self) -> SourceEstimate:
        """The best source estimate now (the planner's rule; see ``variants``)."""
        return self.variant.estimate(self)
