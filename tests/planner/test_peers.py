"""The field's peers (infotaxis, sai, surge-cast): their objectives, whole missions, the
source found in an easy steady case, and the same mission for any sensor scale."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from companion.config import Config, load_config
from companion.estimator import LikelihoodMap
from companion.planner.geofence import Geofence
from companion.planner.infotaxis import candidates, entropy_bits, expected_entropy, outcomes
from companion.planner.sai import space_aware_cost
from companion.samples import Sample
from companion.seeker import PLANNER_NAMES, Seeker, SeekerSettings
from sim.batch import run_mission
from sim.scenarios import make_scenario
from sim.world import build_world

QBALL = load_config("config/qball.toml")
PEERS = ("infotaxis", "sai", "surge-cast")
FENCE = Geofence(0.05, 1.95, 0.05, 1.95)


def test_the_peers_are_planners_of_the_bench_and_the_config() -> None:
    for name in PEERS:
        assert name in PLANNER_NAMES
        cfg = QBALL.with_overrides(planner={"name": name})
        seeker = Seeker(SeekerSettings.from_config(cfg), np.random.default_rng(0))
        assert seeker.variant.name == name
        assert not seeker.variant.uses_survey


def test_candidates_lie_gamma_away_inside_the_fence() -> None:
    inside = candidates(FENCE, np.array([1.0, 1.0]), 0.3, 8)
    assert len(inside) == 8
    corner = candidates(FENCE, np.array([0.06, 0.06]), 0.3, 8)
    assert 0 < len(corner) < 8  # those pointing out of the fence are left out
    for r in inside + corner:
        assert FENCE.contains(*r)
    assert [float(np.hypot(*(r - [1.0, 1.0]))) for r in inside] == pytest.approx([0.3] * 8)


def test_entropy_of_a_uniform_belief_is_the_log_of_its_cells() -> None:
    assert float(entropy_bits(np.full(256, 1.0 / 256))) == pytest.approx(8.0)
    assert float(entropy_bits(np.array([1.0, 0.0, 0.0]))) == pytest.approx(0.0)


def _map_after_a_detection() -> LikelihoodMap:
    """A map that saw clean air for 20 s at (1.0, 1.0), then one detection there."""
    lmap = LikelihoodMap(QBALL.estimator, QBALL.arena.bounds)
    for k in range(40):
        lmap.update(0.5 * k, 1.0, 1.0, 0.05, 0.0, False)
    lmap.update(20.0, 1.0, 1.0, 0.05, 0.0, True)
    return lmap


def test_an_observation_where_the_belief_holds_mass_teaches_more() -> None:
    lmap = _map_after_a_detection()
    # the detection at (1, 1) in a wind along +x puts the source upwind (x < 1)
    up, down = np.array([0.7, 1.0]), np.array([1.3, 1.0])
    o = outcomes(lmap, [up, down])
    h_now = float(entropy_bits(lmap.p.ravel()))
    drop = h_now - expected_entropy(o)
    assert drop[0] > drop[1] >= -1e-9
    for post in (o.post_hit, o.post_miss):
        assert post.sum(axis=1) == pytest.approx([1.0, 1.0])


def test_space_aware_cost_grows_with_the_distance_to_the_belief() -> None:
    post = np.zeros((2, 10))
    post[:, 3] = 0.5
    post[:, 4] = 0.5
    near, far = np.full(10, 2.0), np.full(10, 20.0)
    cost = space_aware_cost(post, np.stack([near, far]))
    assert cost[0] < cost[1]
    assert cost[1] == pytest.approx(math.log2(20.0 + 2.0**0 - 0.5))


def _summary(name: str, model: str, seed: int, world: Any = None, **wind: Any) -> dict[str, Any]:
    cfg: Config = QBALL.with_overrides(world={"model": model, **wind})
    scenario = make_scenario(cfg, "random", seed, "constant", "towards-start")
    return run_mission(cfg, scenario, name, world=world)


@pytest.mark.parametrize("name", PEERS)
def test_every_peer_completes_its_missions_in_both_worlds(name: str) -> None:
    for model, seed in (("builtin", 5000), ("filament", 5001)):
        s = _summary(name, model, seed)
        assert s["stop_reason"] in ("high_reading", "waypoint_budget", "low_battery")
        assert 1 <= s["waypoints"] <= QBALL.planner.surge_waypoint_budget
        assert math.isfinite(s["estimate"]["x"]) and math.isfinite(s["estimate"]["y"])


@pytest.mark.parametrize("name", PEERS)
def test_every_peer_finds_the_source_in_an_easy_steady_case(name: str) -> None:
    errors = [_summary(name, "builtin", seed)["error_m"] for seed in (5000, 5001, 5002)]
    assert sum(e <= 0.10 for e in errors) >= 2, errors


class _Scaled:
    """A world read by a sensor of another scale: every reading times ``factor``."""

    def __init__(self, world: Any, factor: float) -> None:
        self._world, self._factor = world, factor

    def concentration(self, x: float, y: float, t: float) -> float:
        return self._factor * float(self._world.concentration(x, y, t))

    def wind(self, x: float, y: float, t: float) -> tuple[float, float]:
        return self._world.wind(x, y, t)  # type: ignore[no-any-return]


@pytest.mark.parametrize("name", PEERS)
def test_a_sensor_of_another_scale_flies_the_very_same_mission(name: str) -> None:
    cfg: Config = QBALL.with_overrides(world={"model": "filament"})
    scenario = make_scenario(cfg, "random", 4, direction="random")
    flown: list[list[tuple[float, float]]] = []
    for factor in (1.0, 1000.0):
        waypoints: list[tuple[float, float]] = []

        def record(seeker: Seeker, out: list[tuple[float, float]] = waypoints) -> None:
            inner = seeker.next_waypoint

            def next_waypoint(x_m: float, y_m: float, battery_left: float | None = None) -> Any:
                wp = inner(x_m, y_m, battery_left)
                if wp is not None:
                    out.append((wp.x_m, wp.y_m))
                return wp

            seeker.next_waypoint = next_waypoint  # type: ignore[method-assign]

        world = _Scaled(build_world(cfg, scenario), factor)
        run_mission(cfg, scenario, name, world=world, on_seeker=record)
        flown.append(waypoints)
    assert len(flown[0]) > 3
    assert len(flown[1]) == len(flown[0])
    assert np.abs(np.array(flown[1]) - np.array(flown[0])).max() <= 1e-9


def test_surge_cast_surges_upwind_from_a_hit_at_once() -> None:
    cfg = QBALL.with_overrides(planner={"name": "surge-cast"})
    seeker = Seeker(SeekerSettings.from_config(cfg), np.random.default_rng(0))
    seeker.next_waypoint(1.0, 1.0)
    rng = np.random.default_rng(5)
    t = 0.0
    for r in np.abs(rng.normal(0.0, 0.03, 40)):  # clean air: the scale is learned
        seeker.add_sample(Sample(t, 1.0, 1.0, float(r), 0.05, 0.0))  # wind along +x
        t += 0.1
    assert not seeker.wants_new_waypoint
    seeker.add_sample(Sample(t, 1.2, 1.1, 2.0, 0.05, 0.0))
    assert seeker.wants_new_waypoint  # a hit abandons the search leg
    wp = seeker.next_waypoint(1.2, 1.1)
    assert wp is not None and seeker.variant.mode == "surge"  # type: ignore[attr-defined]
    assert (wp.x_m, wp.y_m) == pytest.approx((1.2 - QBALL.planner.surge_m, 1.1), abs=1e-6)
