"""The Seeker: stop conditions, phases, determinism, input checks, waypoint rules."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.config import Config, default_config_path, load_config
from companion.planner.geofence import Geofence
from companion.samples import Sample
from companion.seeker import PLANNER_NAMES, Seeker, SeekerSettings

QBALL = load_config(default_config_path())


def _cfg(**planner: object) -> Config:
    return QBALL.with_overrides(planner=planner) if planner else QBALL


def _fly(seeker: Seeker, readings: np.ndarray, steps_per_leg: int = 5) -> list[tuple[float, float]]:
    """Drive the seeker along straight legs; reading i is given at sample i."""
    p = np.array([QBALL.arena.start_x_m, QBALL.arena.start_y_m])
    t = 0.0
    i = 0
    seeker.add_sample(Sample(t, p[0], p[1], float(readings[i % len(readings)]), -0.03, -0.03))
    wps = []
    wp = seeker.next_waypoint(p[0], p[1])
    while wp is not None and i < 10_000:
        target = np.array([wp.x_m, wp.y_m])
        wps.append((wp.x_m, wp.y_m))
        start = p.copy()
        for s in range(1, steps_per_leg + 1):
            i += 1
            t += 0.2
            p = start + (target - start) * s / steps_per_leg
            seeker.add_sample(
                Sample(t, p[0], p[1], float(readings[i % len(readings)]), -0.03, -0.03)
            )
            if seeker.phase == "done":
                return wps
        wp = seeker.next_waypoint(p[0], p[1])
    return wps


@pytest.mark.parametrize("planner", PLANNER_NAMES)
def test_the_waypoint_budget_ends_the_mission(planner: str) -> None:
    budget = {"surge_waypoint_budget": 7, "waypoint_budget": 7}  # the scale-free ones: surge_*
    seeker = Seeker(SeekerSettings.from_config(_cfg(**budget)), np.random.default_rng(1), planner)
    wps = _fly(seeker, np.full(50, 0.1))
    assert len(wps) == 7
    assert seeker.stop_reason == "waypoint_budget" and seeker.phase == "done"
    assert seeker.next_waypoint(1.0, 1.0) is None


def test_a_very_high_reading_ends_the_mission_at_once() -> None:
    seeker = Seeker(SeekerSettings.from_config(_cfg(stop_reading=5.0)), np.random.default_rng(1))
    readings = np.array([0.1] * 12 + [6.0] + [0.1] * 100)
    _fly(seeker, readings)
    assert seeker.stop_reason == "high_reading"
    assert seeker.samples_taken == 13


def test_low_battery_ends_the_mission() -> None:
    seeker = Seeker(SeekerSettings.from_config(QBALL), np.random.default_rng(1))
    assert seeker.next_waypoint(1.0, 1.0, battery_left=0.9) is not None
    assert seeker.next_waypoint(1.3, 1.0, battery_left=QBALL.battery.reserve - 0.01) is None
    assert seeker.stop_reason == "low_battery"


def test_an_external_stop_ends_the_mission_and_keeps_the_first_reason() -> None:
    seeker = Seeker(SeekerSettings.from_config(QBALL), np.random.default_rng(1))
    seeker.next_waypoint(1.0, 1.0)
    seeker.request_stop("operator")
    seeker.request_stop("failsafe")
    assert seeker.stop_reason == "external:operator"
    assert seeker.next_waypoint(1.3, 1.0) is None


def test_isa_lmls_surveys_first_then_seeks() -> None:
    seeker = Seeker(SeekerSettings.from_config(QBALL), np.random.default_rng(1))
    assert seeker.phase == "survey"
    _fly(seeker, np.full(50, 0.1))
    phases = [w.phase for w in seeker.waypoints]
    n_survey = len(QBALL.planner.survey)
    assert phases[:n_survey] == ["survey"] * n_survey
    assert set(phases[n_survey:]) == {"seek"}
    for wp, point in zip(seeker.waypoints, QBALL.planner.survey, strict=False):
        assert (wp.x_m, wp.y_m) == pytest.approx(point)


@pytest.mark.parametrize("planner", ["gs", "sa", "ts", "isa"])
def test_section_4_planners_skip_the_survey(planner: str) -> None:
    seeker = Seeker(SeekerSettings.from_config(QBALL), np.random.default_rng(1), planner)
    assert seeker.phase == "seek"
    wp = seeker.next_waypoint(1.0, 1.0)
    assert wp is not None and wp.phase == "seek"


def test_the_same_seed_gives_the_same_waypoints_and_another_seed_others() -> None:
    rng = np.random.default_rng(42)
    readings = rng.uniform(0.0, 2.0, 400)
    runs = []
    for seed in (5, 5, 6):
        seeker = Seeker(SeekerSettings.from_config(QBALL), np.random.default_rng(seed), "sa")
        runs.append(_fly(seeker, readings))
    assert runs[0] == runs[1]
    assert runs[0] != runs[2]


def test_non_finite_samples_are_rejected() -> None:
    seeker = Seeker(SeekerSettings.from_config(QBALL), np.random.default_rng(1))
    for bad in (
        Sample(0.0, 1.0, 1.0, math.nan, 0.0, 0.0),
        Sample(0.0, math.inf, 1.0, 0.5, 0.0, 0.0),
        Sample(0.0, 1.0, 1.0, 0.5, math.nan, 0.0),
    ):
        with pytest.raises(ValueError):
            seeker.add_sample(bad)
    assert seeker.samples_taken == 0


def test_an_unknown_planner_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown planner"):
        Seeker(SeekerSettings.from_config(QBALL), np.random.default_rng(1), "astar")


def test_detection_is_a_reading_above_the_threshold() -> None:
    seeker = Seeker(SeekerSettings.from_config(QBALL), np.random.default_rng(1))
    th = QBALL.estimator.threshold
    assert seeker.add_sample(Sample(0.0, 1.0, 1.0, th + 0.01, 0.0, 0.0)) is True
    assert seeker.add_sample(Sample(0.1, 1.0, 1.0, th, 0.0, 0.0)) is False


def test_the_estimate_comes_from_the_map_during_the_survey_then_from_the_readings() -> None:
    seeker = Seeker(SeekerSettings.from_config(QBALL), np.random.default_rng(1))
    seeker.add_sample(Sample(0.0, 1.2, 1.1, 2.0, -0.03, -0.03))
    assert seeker.estimate().method == "map"
    _fly(seeker, np.full(30, 0.1))  # survey done, then seek
    est = seeker.estimate()
    assert est.method == "readings"
    top = seeker.tracker.top()
    assert (est.x_m, est.y_m) == pytest.approx(
        (sum(r[1] for r in top) / 3, sum(r[2] for r in top) / 3)
    )


def test_the_lmls_is_fed_at_most_every_map_update_interval() -> None:
    seeker = Seeker(
        SeekerSettings.from_config(_cfg(map_update_interval_s=0.5)), np.random.default_rng(1)
    )
    for i in range(51):  # 5 s at 10 Hz
        seeker.add_sample(Sample(0.1 * i, 1.0, 1.0, 0.1, -0.03, 0.0))
    assert 9 <= seeker.lmap.updates <= 11


@settings(max_examples=25, deadline=None)
@given(
    planner=st.sampled_from(PLANNER_NAMES),
    seed=st.integers(0, 10_000),
    level=st.floats(0.0, 5.0),
)
def test_waypoints_are_gamma_apart_and_inside_the_fence(
    planner: str, seed: int, level: float
) -> None:
    cfg = QBALL
    fence = Geofence.from_arena(cfg.arena.bounds, cfg.arena.geofence_margin_m, cfg.planner.gamma_m)
    readings = np.random.default_rng(seed).uniform(0.0, level + 1e-3, 300)
    seeker = Seeker(SeekerSettings.from_config(cfg), np.random.default_rng(seed), planner)
    wps = _fly(seeker, readings)
    prev = (cfg.arena.start_x_m, cfg.arena.start_y_m)
    for x, y in wps:
        assert fence.contains(x, y)
        assert math.hypot(x - prev[0], y - prev[1]) >= cfg.planner.gamma_m - 1e-9
        prev = (x, y)


def test_the_mean_wind_is_the_plain_mean_until_wind_tau_has_passed() -> None:
    seeker = Seeker(SeekerSettings.from_config(_cfg(wind_tau_s=10.0)), np.random.default_rng(0))
    seeker.add_sample(Sample(0.0, 1.0, 1.0, 0.0, 1.0, 0.0))  # a first gust ...
    for k in range(1, 10):  # ... then calm: the mean is 1/10, not ~0.9 of the gust
        seeker.add_sample(Sample(0.1 * k, 1.0, 1.0, 0.0, 0.0, 0.0))
    u, v = seeker.mean_wind_mps
    assert u == pytest.approx(0.1, abs=1e-9)
    assert v == pytest.approx(0.0, abs=1e-12)


def test_the_mean_wind_forgets_what_is_much_older_than_wind_tau() -> None:
    seeker = Seeker(SeekerSettings.from_config(_cfg(wind_tau_s=5.0)), np.random.default_rng(0))
    for k in range(100):  # 10 s of wind along +x
        seeker.add_sample(Sample(0.1 * k, 1.0, 1.0, 0.0, 0.1, 0.0))
    for k in range(100, 600):  # then 50 s (10 tau) along +y
        seeker.add_sample(Sample(0.1 * k, 1.0, 1.0, 0.0, 0.0, 0.1))
    u, v = seeker.mean_wind_mps
    assert abs(u) < 1e-4
    assert v == pytest.approx(0.1, abs=1e-4)
