"""One mission in the batch simulator: point-mass UAV + battery + world + Seeker.

The UAV flies straight at constant speed ``vehicle.max_speed_mps`` from waypoint to
waypoint (the paper's UAV model, section 4.2: a point mass whose velocity the wind does
not change; the wind only costs charge, eqs. 13–16). Time advances in sample periods
(``1 / sensors.sample_rate_hz``): in each period the UAV moves speed · dt along its
route, possibly reaching a waypoint and turning to the next within the period, then
reads the gas and wind at its new position. The very same :class:`~companion.seeker.Seeker`
the flight app uses takes every sample and hands out the waypoints.

Deterministic: the world is seeded by the scenario's seed, the seeker's Generator by
``companion.seeker.seeker_rng(seed)``. With a :class:`FlightLogWriter` the mission
writes DESIGN.md's flight log (config, phase, sample, waypoint, estimate, map, summary).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from companion.config import Config
from companion.flight_log import FlightLogWriter
from companion.samples import Sample
from companion.seeker import Seeker, SeekerSettings, seeker_rng
from companion.summary import (
    MissionMetrics,
    UtilityWeights,
    estimate_record,
    map_record,
    success_radius_m,
    summary_record,
)
from sim.scenarios import Scenario
from sim.uav import Battery
from sim.world import World, build_world

MAX_MISSION_S = 3600.0  # a guard: no batch mission runs longer than this (simulated)


def mission_status(stop_reason: str | None) -> str:
    """``completed`` when the planner ended the mission, ``aborted`` otherwise."""
    if stop_reason is None or stop_reason.startswith("external:") or stop_reason == "low_battery":
        return "aborted"
    return "completed"


class _Log:
    """The optional flight log with the map-snapshot cadence (no-op without a writer)."""

    def __init__(self, writer: FlightLogWriter | None, map_interval_s: float) -> None:
        self.writer = writer
        self._map_interval_s = map_interval_s
        self._last_map_t: float | None = None

    def write(self, record_type: str, t: float, **fields: Any) -> None:
        if self.writer is not None:
            self.writer.write(record_type, t, **fields)

    def map(self, t: float, seeker: Seeker, force: bool = False) -> None:
        if self.writer is None:
            return
        due = self._last_map_t is None or t - self._last_map_t >= self._map_interval_s
        if force or due:
            self.writer.write("map", t, **map_record(seeker))
            self._last_map_t = t


def run_mission(
    cfg: Config,
    scenario: Scenario,
    planner: str | None = None,
    *,
    log: FlightLogWriter | None = None,
    world: World | None = None,
    weights: UtilityWeights | None = None,
    on_seeker: Callable[[Seeker], None] | None = None,
) -> dict[str, Any]:
    """Fly one mission; returns the summary record (DESIGN.md's fields).

    ``on_seeker`` is called with the mission's Seeker before the first sample (a study
    can attach map listeners to it).
    """
    world = build_world(cfg, scenario) if world is None else world
    seeker = Seeker(SeekerSettings.from_config(cfg), seeker_rng(scenario.seed), planner)
    if on_seeker is not None:
        on_seeker(seeker)
    battery = Battery(cfg.battery)
    metrics = MissionMetrics(scenario.source_xy, success_radius_m(cfg.arena.bounds))
    speed = cfg.vehicle.max_speed_mps
    dt = 1.0 / cfg.sensors.sample_rate_hz
    out = _Log(log, cfg.estimator.map_log_interval_s)
    resolved = cfg.model_dump(mode="json")
    out.write("config", 0.0, config=resolved, scenario=scenario.to_record())
    phase = seeker.phase
    out.write("phase", 0.0, phase=phase)

    p = np.array(scenario.start_xy, dtype=np.float64)
    t = 0.0

    def take_sample(t_s: float) -> None:
        wu, wv = world.wind(float(p[0]), float(p[1]), t_s)
        reading = world.concentration(float(p[0]), float(p[1]), t_s)
        sample = Sample(t_s, float(p[0]), float(p[1]), reading, wu, wv)
        detection = seeker.add_sample(sample)
        metrics.on_sample(sample)
        est = seeker.estimate()
        metrics.on_estimate(t_s, est.x_m, est.y_m)
        out.write(
            "sample", t_s, x=sample.x_m, y=sample.y_m, reading=reading,
            detection=detection, wind_u=wu, wind_v=wv,
        )  # fmt: skip
        out.map(t_s, seeker)

    def ask_waypoint(t_s: float) -> np.ndarray | None:
        nonlocal phase
        wp = seeker.next_waypoint(float(p[0]), float(p[1]), battery.charge)
        if seeker.phase != phase:
            phase = seeker.phase
            out.write("phase", t_s, phase=phase)
        if wp is None:
            return None
        est = seeker.estimate()
        out.write("waypoint", t_s, k=wp.k, x=wp.x_m, y=wp.y_m, phase=wp.phase)
        out.write("estimate", t_s, **estimate_record(est.x_m, est.y_m, est.method))
        out.map(t_s, seeker, force=True)
        return np.array([wp.x_m, wp.y_m])

    take_sample(t)
    target = ask_waypoint(t) if seeker.phase != "done" else None
    n = 0
    while target is not None and t < MAX_MISSION_S:
        left_s = dt
        t_period = n * dt
        while target is not None and left_s > 1e-12:
            d = target - p
            dist = float(math.hypot(d[0], d[1]))
            if dist <= 1e-9:
                target = ask_waypoint(t_period + (dt - left_s))
                continue
            travel = min(dist, speed * left_s)
            heading = (float(d[0] / dist), float(d[1] / dist))
            t_now = t_period + (dt - left_s)
            wind = world.wind(float(p[0]), float(p[1]), t_now)
            battery.consume(travel, speed, heading, wind)
            p = target.copy() if travel >= dist else p + d / dist * travel
            left_s -= travel / speed
        n += 1
        t = n * dt if target is not None else t_period + (dt - left_s)
        if target is None:
            metrics.on_position(t, float(p[0]), float(p[1]))
            break
        take_sample(t)
        if seeker.phase == "done":
            break
        if seeker.wants_new_waypoint:  # the planner abandoned this waypoint
            target = ask_waypoint(t)
            if target is None:
                break
        if battery.charge < cfg.battery.reserve:
            seeker.next_waypoint(float(p[0]), float(p[1]), battery.charge)  # -> low_battery
            break
    if seeker.phase != "done":
        seeker.request_stop("time_limit")
    if seeker.phase != phase:
        out.write("phase", t, phase=seeker.phase)
    seeker.flush_map()
    status = mission_status(seeker.stop_reason)
    summary = summary_record(seeker, metrics, battery.charge, status, weights)
    summary["scenario"] = scenario.name
    summary["wind"] = scenario.wind_kind
    summary["seed"] = scenario.seed
    est = summary["estimate"]
    out.write("estimate", t, **estimate_record(est["x"], est["y"], est["method"]))
    out.map(t, seeker, force=True)
    out.write("summary", t, **summary)
    return summary
