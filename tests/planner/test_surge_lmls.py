"""surge-lmls: the downwind sweep, the crossing that ends a leg, the surge, the ghost
plume from outside, and the same mission for any sensor scale."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from companion.config import Config, load_config
from companion.planner.geofence import Geofence
from companion.planner.surge_lmls import crosswind_line, downwind_edges
from companion.planner.variants import ends_agree, ends_near_newest
from companion.samples import Sample
from companion.seeker import Seeker, SeekerSettings
from sim.batch import run_mission
from sim.scenarios import make_scenario
from sim.world import build_world

QBALL = load_config("config/qball.toml")
FENCE = Geofence(0.05, 1.95, 0.05, 1.95)


def _xy(points: list[np.ndarray]) -> list[tuple[float, float]]:
    return [(round(float(p[0]), 6), round(float(p[1]), 6)) for p in points]


def test_the_downwind_edge_of_a_wind_along_x_is_the_far_side() -> None:
    assert _xy(downwind_edges(FENCE, np.array([1.0, 0.0]), 0.2)) == [(1.95, 0.05), (1.95, 1.95)]
    assert _xy(downwind_edges(FENCE, np.array([0.0, -1.0]), 0.2)) == [(0.05, 0.05), (1.95, 0.05)]


def test_an_oblique_wind_sweeps_two_edges_through_the_most_downwind_corner() -> None:
    d = np.array([math.cos(math.radians(-135.0)), math.sin(math.radians(-135.0))])
    edge = _xy(downwind_edges(FENCE, d, 0.2))
    assert edge == [(0.05, 1.95), (0.05, 0.05), (1.95, 0.05)]


def test_a_crosswind_line_spans_the_fence_perpendicular_to_the_wind() -> None:
    line = crosswind_line(FENCE, np.array([1.0, 1.0]), np.array([1.0, 1.0]) / math.sqrt(2))
    assert line is not None
    a, b = line
    assert abs(float((b - a) @ np.array([1.0, 1.0]))) < 1e-9  # across the wind
    assert FENCE.contains(*a) and FENCE.contains(*b)
    assert float(np.hypot(*(b - a))) == pytest.approx(1.9 * math.sqrt(2))
    assert crosswind_line(FENCE, np.array([5.0, 5.0]), np.array([1.0, 0.0])) is None


def _seeker(**planner: Any) -> Seeker:
    cfg = QBALL.with_overrides(planner={"name": "surge-lmls", **planner})
    return Seeker(SeekerSettings.from_config(cfg), np.random.default_rng(0))


def _feed(
    seeker: Seeker,
    t0: float,
    xs: np.ndarray,
    y: float,
    readings: list[float],
    swinging: bool = False,
) -> float:
    """Samples at 10 Hz along xs at y, the wind along +x; ``swinging``: from 45 degrees
    either side of +x in turn (mean +x, steadiness |mean| / mean speed = cos 45 degrees)."""
    t = t0
    for i, (x, r) in enumerate(zip(xs, readings, strict=True)):
        v = (0.05 if i % 2 == 0 else -0.05) if swinging else 0.0
        seeker.add_sample(Sample(t, float(x), y, r, 0.05, v))
        t += 0.1
    return t


def _cross(
    seeker: Seeker, t: float, x: float, centre_y: float, swinging: bool = False
) -> tuple[float, float]:
    """A crossing at x, along +y, of a plume centred on centre_y (wind along +x, or
    swinging as in :func:`_feed`), until the seeker abandons the leg on its far side:
    (time, y) there."""
    for i, y in enumerate(np.linspace(centre_y - 0.2, centre_y + 0.3, 34)):
        r = 2.0 * math.exp(-(((y - centre_y) / 0.05) ** 2))
        v = (0.05 if i % 2 == 0 else -0.05) if swinging else 0.0
        seeker.add_sample(Sample(t, x, float(y), r, 0.05, v))
        t += 0.1
        if seeker.wants_new_waypoint:
            return t, float(y)
    raise AssertionError("the crossing did not end the leg")


def test_a_crossing_of_the_plume_abandons_the_sweep_and_surges_upwind_from_its_centre() -> None:
    seeker = _seeker()
    wp = seeker.next_waypoint(1.0, 1.0)
    assert wp is not None and wp.x_m == pytest.approx(1.95)  # the downwind edge first
    rng = np.random.default_rng(5)
    t = _feed(seeker, 0.0, np.full(40, 1.0), 1.0, list(np.abs(rng.normal(0, 0.03, 40))))
    assert not seeker.wants_new_waypoint
    # crossing a plume centred on y = 1.2 while flying along y (readings peak there)
    t, y = _cross(seeker, t, 1.6, 1.2)
    assert seeker.wants_new_waypoint and y < 1.5  # abandoned on the plume's far side
    wp = seeker.next_waypoint(1.6, y)
    assert not seeker.wants_new_waypoint
    assert wp is not None and seeker.variant.mode == "surge"  # type: ignore[attr-defined]
    # upwind (-x) of the crossing's centre (1.6, 1.2), surge_m = 0.4 m
    assert (wp.x_m, wp.y_m) == pytest.approx((1.2, 1.2), abs=0.02)


def _plume_end_at_1_6(seeker: Seeker, swinging: bool = False) -> float:
    """Quiet air, a crossing at x = 1.6 of a plume centred on y = 1.2, and a surge from
    there to (1.2, 1.2) that meets nothing: a plume end at (1.6, 1.2), the casts next.
    The time after it."""
    seeker.next_waypoint(1.0, 1.0)
    rng = np.random.default_rng(5)
    quiet = list(np.abs(rng.normal(0, 0.03, 40)))
    t = _feed(seeker, 0.0, np.full(40, 1.0), 1.0, quiet, swinging)
    t, y = _cross(seeker, t, 1.6, 1.2, swinging)
    wp = seeker.next_waypoint(1.6, y)
    assert wp is not None and (wp.x_m, wp.y_m) == pytest.approx((1.2, 1.2), abs=0.02)
    t = _feed(seeker, t, np.linspace(1.6, 1.2, 27), 1.2, [0.0, 0.01] * 13 + [0.0], swinging)
    seeker.next_waypoint(1.2, 1.2)  # the surge met nothing: the plume ends at (1.6, 1.2)
    assert seeker.variant.mode == "cast"  # type: ignore[attr-defined]
    return t


@pytest.mark.parametrize(("end_surge_m", "second_y", "surge_to_x"), [
    (None, 1.2, 1.1),  # unset: surge_m (0.4 m) from any crossing
    (0.25, 1.2, 1.25),  # from 0.1 m beside the end at (1.6, 1.2): 0.25 m
    (0.25, 0.7, 1.1),  # 0.5 m from it: surge_m
])  # fmt: skip
def test_a_surge_from_beside_a_plume_end_found_already_is_end_surge_m_long(
    end_surge_m: float | None, second_y: float, surge_to_x: float
) -> None:
    """``end_surge_m`` (seeker-wild.md, step 49): a surge that starts within
    ``end_agree_m`` of a plume end found already checks that end with a shorter leg, so
    the casts after it sweep the end sooner."""
    seeker = _seeker(end_surge_m=end_surge_m)
    t = _plume_end_at_1_6(seeker)
    t, y = _cross(seeker, t, 1.5, second_y)
    wp = seeker.next_waypoint(1.6, y)
    assert seeker.variant.mode == "surge"  # type: ignore[attr-defined]
    assert wp is not None and (wp.x_m, wp.y_m) == pytest.approx((surge_to_x, second_y), abs=0.02)


@pytest.mark.parametrize(("pair_m", "second_x", "swinging", "end_count", "mode"), [
    (None, 1.55, True, 2, "cast"),  # unset: a swinging wind asks for three ends
    (0.08, 1.55, True, 2, "probe"),  # two ends 5 cm apart agree: the probe (the crossings jump)
    (0.08, 1.45, True, 2, "cast"),  # 15 cm apart: not
    (0.08, 1.55, False, 3, "cast"),  # a steady wind keeps end_count (here 3)
])  # fmt: skip
def test_in_a_swinging_wind_two_plume_ends_within_swing_pair_agree_m_agree(
    pair_m: float | None, second_x: float, swinging: bool, end_count: int, mode: str
) -> None:
    """``swing_pair_agree_m`` (seeker-wild.md, step 51): the source's own ends lie
    tightly together, so two of them that close need not wait for a third."""
    seeker = _seeker(swing_pair_agree_m=pair_m, end_count=end_count)
    t = _plume_end_at_1_6(seeker, swinging)
    t, y = _cross(seeker, t, second_x, 1.2, swinging)
    wp = seeker.next_waypoint(second_x, y)
    assert wp is not None and seeker.variant.mode == "surge"  # type: ignore[attr-defined]
    _feed(seeker, t, np.linspace(second_x, wp.x_m, 20), 1.2, [0.0, 0.01] * 10, swinging)
    assert (seeker.wind_steadiness <= QBALL.planner.swing_steadiness) == swinging
    seeker.next_waypoint(wp.x_m, 1.2)  # this surge met nothing either: a second end
    assert seeker.variant.mode == mode  # type: ignore[attr-defined]


def test_gas_at_the_upwind_fence_came_from_outside_and_is_not_followed() -> None:
    seeker = _seeker()
    seeker.next_waypoint(1.0, 1.0)
    t = _feed(seeker, 0.0, np.full(40, 1.0), 1.0, [0.0, 0.01] * 20)
    t = _feed(seeker, t, np.full(5, 0.06), 1.0, [2.0] * 5)  # at the upwind edge (x = 0.05)
    _feed(seeker, t, np.full(10, 0.06), 1.0, [0.0] * 10)
    seeker.next_waypoint(0.06, 1.0)
    assert seeker.variant.mode == "search"  # type: ignore[attr-defined]


@pytest.mark.parametrize(("swinging", "edge", "mode"), [
    (True, None, "search"),  # unset: inflow_edge_m in any wind
    (True, 0.0, "surge"),  # a swinging wind: gas at the upwind fence is followed
    (False, 0.0, "search"),  # a steady wind keeps inflow_edge_m
])  # fmt: skip
def test_in_a_swinging_wind_gas_at_the_upwind_fence_is_followed_with_swing_inflow_edge_m(
    swinging: bool, edge: float | None, mode: str
) -> None:
    """A source 0.15 m from the fence sends its plume to the fence when the wind swings
    (seeker-wild.md, step 42); gas there is then not taken for another source's."""
    seeker = _seeker(swing_inflow_edge_m=edge)
    seeker.next_waypoint(1.0, 1.0)
    t = _feed(seeker, 0.0, np.full(40, 1.0), 1.0, [0.0, 0.01] * 20, swinging)
    assert (seeker.wind_steadiness <= QBALL.planner.swing_steadiness) == swinging
    t = _feed(seeker, t, np.full(5, 0.06), 1.0, [2.0] * 5, swinging)  # the upwind edge x = 0.05
    _feed(seeker, t, np.full(10, 0.06), 1.0, [0.0] * 10, swinging)
    seeker.next_waypoint(0.06, 1.0)
    assert seeker.variant.mode == mode  # type: ignore[attr-defined]


def test_the_plume_is_patchy_when_consecutive_plume_samples_jump() -> None:
    smooth, patchy = _seeker(), _seeker()
    rng = np.random.default_rng(2)
    clean = list(np.abs(rng.normal(0, 0.03, 40)))
    _feed(smooth, 0.0, np.full(40, 1.0), 1.0, clean)
    _feed(patchy, 0.0, np.full(40, 1.0), 1.0, clean)
    _feed(smooth, 4.0, np.linspace(1.0, 1.3, 20), 1.0, list(np.linspace(1.0, 2.0, 20)))
    _feed(patchy, 4.0, np.linspace(1.0, 1.3, 20), 1.0, [1.0, 3.0, 0.8, 2.5] * 5)
    assert smooth.variant.intermittency < 0.05  # type: ignore[attr-defined]
    assert patchy.variant.intermittency > 0.5  # type: ignore[attr-defined]


def _after_each_waypoint(seeker: Seeker, record: Callable[[Any, Any], None]) -> None:
    """Call ``record(variant, point)`` after each of the planner's waypoints."""
    variant: Any = seeker.variant
    plan = variant.next_point

    def next_point(s: Seeker, p: np.ndarray, leg_mean: float) -> np.ndarray | None:
        point = plan(s, p, leg_mean)
        record(variant, point)
        return point  # type: ignore[no-any-return]

    variant.next_point = next_point


def _record_modes(seeker: Seeker, modes: list[str]) -> None:
    """Append the planner's mode to ``modes`` after each of its waypoints."""
    _after_each_waypoint(seeker, lambda variant, _point: modes.append(variant.mode))


def _record_waypoints(seeker: Seeker, points: list[tuple[float, float]]) -> None:
    """Append each waypoint (rounded to 1 nm) to ``points``."""

    def record(_variant: Any, point: Any) -> None:
        if point is not None:
            points.append((round(float(point[0]), 9), round(float(point[1]), 9)))

    _after_each_waypoint(seeker, record)


def _modes_and_waypoints(
    model: str, seed: int
) -> tuple[list[str], list[tuple[float, float]], np.ndarray]:
    """The planner's mode after each of its waypoints in one random mission (steady wind),
    the waypoints, and the upwind direction at the end."""
    cfg = QBALL.with_overrides(world={"model": model})
    modes: list[str] = []
    box: dict[str, Seeker] = {}
    scenario = make_scenario(cfg, "random", seed, "constant")
    run_mission(cfg, scenario, "surge-lmls",
                on_seeker=lambda s: (box.setdefault("s", s), _record_modes(s, modes)))  # fmt: skip
    wps = [(w.x_m, w.y_m) for w in box["s"].waypoints]
    return modes, wps, box["s"].upwind()


def test_agreeing_ends_of_a_patchy_plume_are_probed_by_a_zigzag_up_the_axis() -> None:
    modes, wps, upwind = _modes_and_waypoints("filament", 2)
    assert "probe" in modes
    first = modes.index("probe")
    last = len(modes) - 1 - modes[::-1].index("probe")
    assert modes[first - 1] == "surge" and modes[last + 1] == "refine"
    legs = np.array(wps[first:last])  # the last may be moved to keep gamma from the UAV
    u = upwind / np.hypot(*upwind)
    along, across = legs @ u, legs @ np.array([-u[1], u[0]])
    # the legs cross the axis every leg and climb upwind one pitch per leg (every two
    # legs, as the mean wind's direction has moved a little since the zigzag began)
    assert len(legs) >= 6
    sides = np.sign(across - np.mean(across))
    assert np.all(sides[1:] * sides[:-1] < 0)
    pitch = QBALL.planner.approach_pitch_m
    assert np.allclose(along[2:] - along[:-2], 2 * pitch, atol=0.02)


def test_a_smooth_plume_goes_straight_to_the_passes() -> None:
    modes, _, _ = _modes_and_waypoints("builtin", 0)
    assert "refine" in modes and "probe" not in modes


class _Scaled:
    """A world read by a sensor of another scale: every reading times ``factor``."""

    def __init__(self, world: Any, factor: float) -> None:
        self._world, self._factor = world, factor

    def concentration(self, x: float, y: float, t: float) -> float:
        return self._factor * float(self._world.concentration(x, y, t))

    def wind(self, x: float, y: float, t: float) -> tuple[float, float]:
        return self._world.wind(x, y, t)  # type: ignore[no-any-return]


@pytest.mark.parametrize(("model", "seed"), [("builtin", 3), ("filament", 4)])
def test_a_sensor_of_another_scale_flies_the_very_same_mission(model: str, seed: int) -> None:
    cfg: Config = QBALL.with_overrides(world={"model": model})
    scenario = make_scenario(cfg, "random", seed, direction="random")
    plain = run_mission(cfg, scenario, "surge-lmls", world=build_world(cfg, scenario))
    in_ppm = run_mission(
        cfg, scenario, "surge-lmls", world=_Scaled(build_world(cfg, scenario), 1000.0)
    )
    for key in ("waypoints", "stop_reason", "detections"):
        assert in_ppm[key] == plain[key], key
    for key in ("time_s", "path_m"):  # the same legs, to the last rounding
        assert in_ppm[key] == pytest.approx(plain[key], rel=1e-9), key
    assert in_ppm["estimate"]["x"] == pytest.approx(plain["estimate"]["x"], abs=1e-9)
    assert in_ppm["estimate"]["y"] == pytest.approx(plain["estimate"]["y"], abs=1e-9)


def test_the_seeker_holds_no_part_of_the_world_or_the_scenario() -> None:
    seeker = _seeker()
    config_types = (Config, type(QBALL.world), type(QBALL.scenario), type(QBALL.sitl))
    assert not [k for k, v in vars(seeker).items() if isinstance(v, config_types)]
    assert not [k for k, v in vars(seeker.settings).items() if isinstance(v, config_types)]


def test_passes_that_never_meet_the_plume_found_a_ghost_and_the_search_goes_on() -> None:
    """Field profile, tuning seed 912: the UAV climbs a distractor's plume (a puff source
    outside the field) and its ends agree 5 m inside the upwind fence; the passes there
    read clean air. Off, that counts as settled and the mission ends 18 m from the source;
    with ``refine_confirm_hits`` the search goes on."""
    field = load_config("config/field.toml")
    runs = {}
    for hits in (0, 1):
        planner = {"refine_confirm_hits": hits}
        cfg = field.with_overrides(world={"model": "builtin"}, planner=planner)
        scenario = make_scenario(cfg, "random", 912, "constant", "random")
        modes: list[str] = []
        summary = run_mission(
            cfg, scenario, "surge-lmls", on_seeker=lambda s, m=modes: _record_modes(s, m)
        )
        runs[hits] = (summary, modes)
    off, off_modes = runs[0]
    on, on_modes = runs[1]
    assert off["stop_reason"] == "high_reading" and off["error_m"] > 5.0
    assert "search" not in off_modes[off_modes.index("refine") :]
    assert "search" in on_modes[on_modes.index("refine") :]  # the ghost let go
    assert on["error_m"] < 1.5 < off["error_m"], (on["error_m"], off["error_m"])


def test_ends_near_the_newest_count_whether_or_not_they_came_in_a_row() -> None:
    ends = [np.array(p) for p in ((1.0, 1.0), (0.2, 1.7), (1.1, 1.05), (1.05, 0.9))]
    near = ends_near_newest(ends, 3, 0.25)
    assert _xy(near) == [(1.0, 1.0), (1.1, 1.05), (1.05, 0.9)]  # (0.2, 1.7) is left out
    assert not ends_agree(ends, 3, 0.25)  # the last three in a row do not agree
    assert ends_near_newest(ends, 4, 0.25) == []
    assert ends_near_newest(ends[:2], 2, 0.25) == []  # the newest has no partner yet
    assert ends_near_newest([], 2, 0.25) == []


def test_with_mission_agreement_ends_outlive_a_return_to_the_search() -> None:
    """Filament world, random variant wind and direction, tuning seed 6001: a plume is let
    go once (back to the search). With ``"last"`` its ends are forgotten; with
    ``"mission"`` they are kept, the next plume's ends agree with them, and the probe
    starts five waypoints sooner. The plume is let go as gas from outside, so this
    recorded situation flies the inflow band in the swinging wind too (as before step 42),
    and every surge ``surge_m`` long (as before step 49, which changed its course)."""
    cfg = QBALL.with_overrides(
        world={"model": "filament"}, planner={"swing_inflow_edge_m": None, "end_surge_m": None}
    )
    scenario = make_scenario(cfg, "random", 6001, "variant", "random")
    runs = {}
    for rule in ("last", "mission"):
        record: dict[str, Any] = {"modes": [], "ends_on_search": []}

        def hook(seeker: Seeker, rec: dict[str, Any] = record) -> None:
            variant: Any = seeker.variant
            plan = variant.next_point

            def next_point(s: Seeker, p: np.ndarray, leg_mean: float) -> np.ndarray | None:
                before = variant.mode
                point = plan(s, p, leg_mean)
                if variant.mode == "search" and before != "search":
                    rec["ends_on_search"].append(len(variant._ends))
                rec["modes"].append(variant.mode)
                return point  # type: ignore[no-any-return]

            variant.next_point = next_point

        run_mission(cfg.with_overrides(planner={"end_agreement": rule}), scenario,
                    "surge-lmls", on_seeker=hook)  # fmt: skip
        runs[rule] = record
    last, mission = runs["last"], runs["mission"]
    assert last["ends_on_search"] == [0]  # let go once, its ends forgotten ...
    assert len(mission["ends_on_search"]) == 1 and mission["ends_on_search"][0] >= 1  # ... kept
    assert mission["modes"].index("probe") + 5 <= last["modes"].index("probe")


def test_ends_the_passes_found_a_ghosts_are_dropped_even_when_ends_are_kept() -> None:
    """Field profile, tuning seed 912 (the ghost test above) with ``"mission"``: a return
    to the search keeps the ends, but not those of the plume the passes found a ghost's."""
    field = load_config("config/field.toml")
    cfg = field.with_overrides(
        world={"model": "builtin"}, planner={"refine_confirm_hits": 1, "end_agreement": "mission"}
    )
    scenario = make_scenario(cfg, "random", 912, "constant", "random")
    after_refine: list[int] = []

    def hook(seeker: Seeker) -> None:
        variant: Any = seeker.variant
        plan = variant.next_point

        def next_point(s: Seeker, p: np.ndarray, leg_mean: float) -> np.ndarray | None:
            before = variant.mode
            point = plan(s, p, leg_mean)
            if before == "refine" and variant.mode == "search":
                after_refine.append(len(variant._ends))
            return point  # type: ignore[no-any-return]

        variant.next_point = next_point

    summary = run_mission(cfg, scenario, "surge-lmls", on_seeker=hook)
    assert after_refine and after_refine[0] == 0  # the ghost let go, its ends with it
    assert summary["error_m"] < 1.5


@pytest.mark.parametrize(
    ("model", "wind", "seed", "like"),
    [("builtin", "gusty", 6309, "last"), ("filament", "constant", 6001, "mission")],
)
def test_unsteady_agreement_keeps_the_ends_only_in_a_patchy_plume_or_a_swinging_wind(
    model: str, wind: str, seed: int, like: str
) -> None:
    """Tuning seeds where the two rules fly different missions: a smooth plume in a gusty
    wind flies ``"unsteady"`` as ``"last"``; a patchy plume flies it as ``"mission"``."""
    cfg = QBALL.with_overrides(world={"model": model})
    scenario = make_scenario(cfg, "random", seed, wind, "random")
    runs = {
        rule: run_mission(
            cfg.with_overrides(planner={"end_agreement": rule}), scenario, "surge-lmls"
        )
        for rule in ("last", "mission", "unsteady")
    }
    assert runs["last"]["waypoints"] != runs["mission"]["waypoints"]  # the rules differ here
    for key in ("waypoints", "time_s", "stop_reason"):
        assert runs["unsteady"][key] == runs[like][key], key


def test_passes_that_met_a_smooth_plume_on_few_legs_found_a_ghost() -> None:
    """Built-in world, exp2 in a swinging wind, tuning seed 7073: a distractor puffs just
    outside the lower fence, 1.4 m from the source; surges on its puffs end by the arena's
    lower-left corner and three agree there, and the passes meet gas on 5 of their 15
    legs. Off (``refine_confirm_legs = 0``) the mission ends on them 0.63 m from the
    source; with half the legs asked for, the ghost is let go, the search goes on and
    finds the source. Flown as step 32 found it, without ``start_recall_s`` (step 35), whose
    surge from the start takes this mission past the distractor's puffs."""
    cfg = QBALL.with_overrides(world={"model": "builtin"}, planner={"start_recall_s": 0.0})
    scenario = make_scenario(cfg, "exp2", 7073, "variant", None)
    runs = {}
    for legs in (0.0, 0.5):
        modes: list[str] = []
        summary = run_mission(
            cfg.with_overrides(planner={"refine_confirm_legs": legs}),
            scenario,
            "surge-lmls",
            on_seeker=lambda s, m=modes: _record_modes(s, m),
        )
        runs[legs] = (summary, modes)
    (off, off_modes), (on, on_modes) = runs[0.0], runs[0.5]
    assert off["stop_reason"] == "high_reading" and off["error_m"] > 0.5
    assert "search" not in off_modes[off_modes.index("refine") :]
    assert "search" in on_modes[on_modes.index("refine") :]  # the ghost let go
    assert on["error_m"] <= 0.10 < off["error_m"], (on["error_m"], off["error_m"])


def test_in_a_patchy_plume_a_surge_heads_for_the_running_estimate() -> None:
    """``surge_aim_rad``: in the patchy filament plume (exp2, swinging wind, tuning seed
    7408) surges head for the running estimate when it lies near upwind: the mission flies
    other waypoints and finds the source that straight-upwind surges miss by 0.63 m. In the
    built-in world's smooth plume (exp3, steady wind, seed 7400) surges go straight upwind
    and the mission is the same. The recorded situation flies the inflow band in the
    swinging wind too (as before step 42, which changed this mission's course) and every
    surge ``surge_m`` long (as before step 49: with it, straight-upwind surges find this
    source too, 0.06 m)."""
    flown, found = {}, {}
    for model, name, wind, seed in (
        ("filament", "exp2", "variant", 7408),
        ("builtin", "exp3", "constant", 7400),
    ):
        cfg = QBALL.with_overrides(
            world={"model": model}, planner={"swing_inflow_edge_m": None, "end_surge_m": None}
        )
        scenario = make_scenario(cfg, name, seed, wind, None)
        for rad in (0.0, 0.6):
            tracks: list[tuple[float, float]] = []
            summary = run_mission(
                cfg.with_overrides(planner={"surge_aim_rad": rad}),
                scenario,
                "surge-lmls",
                on_seeker=lambda s, t=tracks: _record_waypoints(s, t),
            )
            flown[(model, rad)], found[(model, rad)] = tracks, summary["error_m"]
    assert flown[("filament", 0.0)] != flown[("filament", 0.6)]
    assert found[("filament", 0.6)] <= 0.10 < 0.5 < found[("filament", 0.0)], found
    assert flown[("builtin", 0.0)] == flown[("builtin", 0.6)]


def _start_in_the_plume(
    seeker: Seeker, plume_std: float, clean_std: float, clean_n: int, quiet_n: int
) -> float:
    """2 s of gas at the start (1.0 ± ``plume_std``, before the level is known), then clean
    air (|N(0, clean_std)|, ``clean_n`` samples, then ``quiet_n`` of |N(0, 0.001)|), flying
    along +y; stops when the planner abandons its waypoint. Returns the next sample's time."""
    rng = np.random.default_rng(4)
    seeker.next_waypoint(1.0, 1.0)
    gas = np.maximum(rng.normal(1.0, plume_std, 20), 0.0)
    t = _feed(seeker, 0.0, np.full(20, 1.0), 1.0, list(gas))
    for std, n in ((clean_std, clean_n), (0.001, quiet_n)):
        for r in np.abs(rng.normal(0.0, std, n)):
            y = 1.0 + 0.015 * (t / 0.1 - 19)
            seeker.add_sample(Sample(t, 1.0, y, float(r), 0.05, 0.0))
            t += 0.1
            if seeker.wants_new_waypoint:
                return t
    return t


def test_gas_read_before_the_scale_was_learned_is_the_first_crossing() -> None:
    """``start_recall_s``: a start inside the plume reads gas in the first 2 s, before any
    reading can be a detection. Once clean air has set the level, those readings lie above
    it: the planner abandons the sweep and surges upwind from where they were taken."""
    off = _seeker(start_recall_s=0.0)
    _start_in_the_plume(off, 0.01, 0.03, 40, 0)
    assert not off.wants_new_waypoint and off.variant.mode == "search"  # type: ignore[attr-defined]
    on = _seeker(start_recall_s=3.0)
    t = _start_in_the_plume(on, 0.01, 0.03, 40, 0)
    # a few clean samples set the level (recomputed every 5 samples)
    assert on.wants_new_waypoint and t < 2.0 + 0.7
    wp = on.next_waypoint(1.0, 1.0 + 0.015 * (t / 0.1 - 20))
    assert wp is not None and on.variant.mode == "surge"  # type: ignore[attr-defined]
    # upwind (-x) of the start, where the gas was read: surge_m = 0.4 m
    assert (wp.x_m, wp.y_m) == pytest.approx((0.6, 1.0), abs=0.02)


def test_gas_read_before_the_scale_was_learned_is_forgotten_after_start_recall_s() -> None:
    """Patchy gas and then noisy clean air keep the level above the first readings for
    more than 3 s after it is known; when quiet air brings it down (8.4 s in), they
    are too old to count with ``start_recall_s = 3``, and still count with 60 s."""
    short = _seeker(start_recall_s=3.0)
    _start_in_the_plume(short, 0.3, 0.5, 40, 80)
    assert not short.wants_new_waypoint and short.variant.mode == "search"  # type: ignore[attr-defined]
    long = _seeker(start_recall_s=60.0)
    t = _start_in_the_plume(long, 0.3, 0.5, 40, 80)
    assert long.wants_new_waypoint and t > 2.0 + 3.0  # known at 2 s, then 3 s


def test_a_start_inside_the_plume_surges_at_once_instead_of_after_the_sweep() -> None:
    """In the paper's set-up (built-in exp1, steady wind, tuning seed 7560) the UAV starts
    inside the plume. Without ``start_recall_s`` it sweeps the downwind edges and surges
    21.6 s in; with it, the surge sets off from the start as soon as the level is known,
    and the mission finds the source sooner."""
    cfg = QBALL.with_overrides(world={"model": "builtin"})
    scenario = make_scenario(cfg, "exp1", 7560, "constant", None)
    first, found, took = {}, {}, {}
    for recall in (0.0, 3.0):
        log: list[tuple[str, int, Any]] = []

        def watch(s: Seeker, log: list[tuple[str, int, Any]] = log) -> None:
            _after_each_waypoint(
                s, lambda v, _p: log.append((v.mode, s.samples_taken, v._surge_from))
            )

        summary = run_mission(
            cfg.with_overrides(planner={"start_recall_s": recall}), scenario, "surge-lmls",
            on_seeker=watch,
        )  # fmt: skip
        first[recall] = next(entry for entry in log if entry[0] == "surge")
        found[recall], took[recall] = summary["error_m"], summary["time_s"]
    assert first[0.0][1] > 200  # samples (10 Hz): after the sweep
    assert first[3.0][1] <= 25  # as soon as the level is known (20 samples)
    origin = first[3.0][2]
    assert math.hypot(origin[0] - scenario.start_x_m, origin[1] - scenario.start_y_m) < 0.2
    assert found[3.0] <= 0.10 and found[0.0] <= 0.10, found
    assert took[3.0] < took[0.0] - 10.0, took
