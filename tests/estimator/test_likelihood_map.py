"""The fast LMLS against the slow reference, and the map's behaviour on simple flights."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.config import EstimatorConfig, default_config_path, load_config
from companion.estimator import LikelihoodMap
from tests.estimator.flights import model_flight, random_flight
from tests.estimator.reference_lmls import ReferenceLMLS

SMALL = (0.0, 0.8, 0.0, 0.6)  # 8 × 6 cells of 0.1 m: the reference stays fast
QBALL = (0.0, 2.0, 0.0, 2.0)
WHOLE_HISTORY = {"history_window_s": 1e9, "history_max_entries": 10_000, "thin_factor": 1}


def _run(lmap: LikelihoodMap | ReferenceLMLS, flight: list) -> None:
    for step in flight:
        lmap.update(*step)


@pytest.mark.parametrize("seed", range(6))
def test_fast_map_equals_reference_when_window_covers_whole_history(seed: int) -> None:
    rng = np.random.default_rng(seed)
    cfg = EstimatorConfig(**WHOLE_HISTORY, mu=[0.95, 0.5, 1.0][seed % 3])
    flight = random_flight(45, SMALL, rng)
    fast = LikelihoodMap(cfg, SMALL)
    ref = ReferenceLMLS(cfg, SMALL)
    worst = 0.0
    for step in flight:
        fast.update(*step)
        ref.update(*step)
        worst = max(worst, float(np.abs(fast.p - ref.p).max()))
    assert worst <= 1e-9


def test_fast_map_equals_reference_in_strong_wind_where_puffs_leave_the_grid() -> None:
    rng = np.random.default_rng(11)
    cfg = EstimatorConfig(**WHOLE_HISTORY)
    flight = random_flight(40, SMALL, rng, wind_mps=(0.3, -0.2), detect_share=0.5)
    fast = LikelihoodMap(cfg, SMALL)
    ref = ReferenceLMLS(cfg, SMALL)
    _run(fast, flight)
    _run(ref, flight)
    assert np.abs(fast.p - ref.p).max() <= 1e-9


@pytest.mark.parametrize(
    ("model", "p_fa"), [("beta", 1e-4), ("beta", 0.2), ("complement", 0.0), ("complement", 1e-3)]
)
def test_fast_map_equals_reference_with_a_false_alarm_probability(model: str, p_fa: float) -> None:
    rng = np.random.default_rng(8)
    cfg = EstimatorConfig(**WHOLE_HISTORY, false_alarm=p_fa, detection_model=model)
    flight = random_flight(40, SMALL, rng, detect_share=0.5)
    fast = LikelihoodMap(cfg, SMALL)
    ref = ReferenceLMLS(cfg, SMALL)
    _run(fast, flight)
    _run(ref, flight)
    assert np.abs(fast.p - ref.p).max() <= 1e-9


def test_windowed_fast_map_with_false_alarms_equals_windowed_reference() -> None:
    rng = np.random.default_rng(6)
    cfg = EstimatorConfig(history_window_s=6.0, thin_factor=1, false_alarm=1e-3)
    flight = random_flight(45, SMALL, rng, detect_share=0.5)
    fast = LikelihoodMap(cfg, SMALL)
    ref = ReferenceLMLS(cfg, SMALL, window_s=6.0)
    _run(fast, flight)
    _run(ref, flight)
    assert np.abs(fast.p - ref.p).max() <= 1e-9


@pytest.mark.parametrize("model", ["beta", "complement"])
def test_false_alarm_probability_keeps_cells_no_puff_reaches_alive(model: str) -> None:
    bounds = (0.0, 4.0, 0.0, 4.0)
    for p_fa, expect_dead in ((0.0, True), (1e-4, False)):
        cfg = EstimatorConfig(false_alarm=p_fa, detection_model=model)
        lmap = LikelihoodMap(cfg, bounds)
        for k in range(10):  # hover in a corner; a false alarm at the end
            lmap.update(0.5 * k, 0.3, 0.3, 0.0, 0.0, k == 9)
        assert bool(np.any(lmap.p == 0.0)) is expect_dead
        assert math.isclose(float(lmap.p.sum()), 1.0, abs_tol=1e-12)


@pytest.mark.parametrize("p_fa", [0.0, 1e-3])
def test_fast_map_equals_reference_with_a_prehistory(p_fa: float) -> None:
    rng = np.random.default_rng(9)
    cfg = EstimatorConfig(**WHOLE_HISTORY, false_alarm=p_fa, prehistory_s=7.0)
    flight = random_flight(35, SMALL, rng, detect_share=0.5)
    fast = LikelihoodMap(cfg, SMALL)
    ref = ReferenceLMLS(cfg, SMALL)
    _run(fast, flight)
    _run(ref, flight)
    assert np.abs(fast.p - ref.p).max() <= 1e-9


def test_prehistory_lets_an_early_detection_point_upwind() -> None:
    bounds = (0.0, 4.0, 0.0, 4.0)
    wind = (0.05, 0.0)
    upwind = {}
    for pre_s in (0.0, 60.0):
        lmap = LikelihoodMap(EstimatorConfig(prehistory_s=pre_s), bounds)
        lmap.update(0.0, 3.0, 2.0, *wind, False)
        lmap.update(0.5, 3.0, 2.0, *wind, True)  # plume released before the flight
        ix = int(np.searchsorted(lmap.centers_x, 1.5))  # 1.5 m upwind of the UAV
        iy = int(np.searchsorted(lmap.centers_y, 2.0)) - 1
        upwind[pre_s] = float(lmap.p[iy, ix])
    assert upwind[0.0] < 1e-12 < upwind[60.0]
    assert upwind[60.0] > 1.0 / (40 * 40) / 10  # not far below its prior


def test_windowed_fast_map_equals_windowed_reference() -> None:
    rng = np.random.default_rng(5)
    cfg = EstimatorConfig(history_window_s=6.0, thin_factor=1)
    flight = random_flight(45, SMALL, rng)
    fast = LikelihoodMap(cfg, SMALL)
    ref = ReferenceLMLS(cfg, SMALL, window_s=6.0)
    _run(fast, flight)
    _run(ref, flight)
    assert np.abs(fast.p - ref.p).max() <= 1e-9


# Measured on model_flight, 800 samples (400 s) at 2 Hz in the Qball arena, source at
# (0.5, 1.0), mean wind 0.02, 0.05 and 0.1 m/s, seeds 0–5: the largest total-variation
# distance at any time of the flight between the qball.toml map (300 s window, releases
# older than 20 s thinned 4:1) and the whole, unthinned history was 0.0070 (0.05 m/s).
# A plain 60 s window without thinning reached 1.0 in 0.02 m/s wind (docs/benchmarks/lmls.md).
TV_BOUND = 0.01


@pytest.mark.parametrize("wind_mps", [0.02, 0.05, 0.1])
@pytest.mark.parametrize("seed", [0, 2])
def test_windowed_map_stays_within_stated_total_variation_of_whole_history(
    seed: int, wind_mps: float
) -> None:
    qball = load_config(default_config_path()).estimator
    rng = np.random.default_rng(seed)
    flight = model_flight(800, 2.0, (0.5, 1.0), qball, rng, wind_mps=(wind_mps, 0.0))
    windowed = LikelihoodMap(qball, QBALL)
    whole = LikelihoodMap(qball.model_copy(update=WHOLE_HISTORY), QBALL)
    worst = 0.0
    for step in flight:
        windowed.update(*step)
        whole.update(*step)
        worst = max(worst, 0.5 * float(np.abs(windowed.p - whole.p).sum()))
    assert windowed.history_releases <= 601 + qball.thin_factor  # the window dropped some ...
    assert windowed.history_len < 0.6 * windowed.history_releases  # ... and thinning merged
    assert worst <= TV_BOUND


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 60),
    mu=st.floats(0.01, 1.0),
    wind=st.floats(-2.0, 2.0),
    dt_hi=st.floats(0.01, 5.0),
    detect_share=st.floats(0.0, 1.0),
)
def test_map_always_sums_to_one_and_stays_finite(
    seed: int, n: int, mu: float, wind: float, dt_hi: float, detect_share: float
) -> None:
    rng = np.random.default_rng(seed)
    cfg = EstimatorConfig(mu=mu, history_window_s=20.0)
    bounds = (-1.0, 1.5, 0.0, 1.2)
    flight = random_flight(
        n, bounds, rng, dt_s=(0.0, dt_hi), wind_mps=(wind, -wind), detect_share=detect_share
    )
    lmap = LikelihoodMap(cfg, bounds)
    for step in flight:
        lmap.update(*step)
        p = lmap.p
        assert np.all(np.isfinite(p))
        assert np.all(p >= 0.0)
        assert math.isclose(float(p.sum()), 1.0, rel_tol=0.0, abs_tol=1e-12)  # the whole grid


def _hover(
    lmap: LikelihoodMap, x: float, y: float, wind: tuple[float, float], n: int, detection: bool
) -> None:
    for k in range(n):
        lmap.update(0.5 * k, x, y, wind[0], wind[1], detection)


def test_detections_downwind_move_mass_upwind() -> None:
    cfg = load_config(default_config_path()).estimator
    lmap = LikelihoodMap(cfg, QBALL)
    uav_x, uav_y = 1.5, 1.0
    _hover(lmap, uav_x, uav_y, (0.1, 0.0), 40, detection=True)  # wind blows towards +x
    p = lmap.p
    upwind = p[:, lmap.centers_x < uav_x].sum()
    assert upwind > 0.95
    mx, my = lmap.most_probable()
    assert mx < uav_x
    assert abs(my - uav_y) <= 0.1  # on the wind line through the UAV
    mean_x = float((p.sum(axis=0) * lmap.centers_x).sum())
    assert mean_x < uav_x - 0.1


def test_non_detections_remove_mass_near_the_uav() -> None:
    cfg = load_config(default_config_path()).estimator
    lmap = LikelihoodMap(cfg, QBALL)
    prior = lmap.p.copy()
    uav_x, uav_y = 0.8, 1.2
    _hover(lmap, uav_x, uav_y, (0.0, 0.0), 20, detection=False)
    xx, yy = np.meshgrid(lmap.centers_x, lmap.centers_y)
    near = np.hypot(xx - uav_x, yy - uav_y) < 0.15
    far = np.hypot(xx - uav_x, yy - uav_y) > 0.8
    assert lmap.p[near].sum() < 0.2 * prior[near].sum()
    assert lmap.p[far].sum() > prior[far].sum()
    # far cells are untouched relative to each other
    ratio = lmap.p[far] / prior[far]
    assert np.ptp(ratio) <= 1e-9 * ratio.max()


def test_first_detection_without_history_keeps_the_prior() -> None:
    lmap = LikelihoodMap(EstimatorConfig(), QBALL)
    before = lmap.p.copy()
    lmap.update(0.0, 1.0, 1.0, 0.1, 0.0, True)
    np.testing.assert_array_equal(lmap.p, before)


def test_detection_no_cell_can_explain_keeps_the_map_and_no_nan() -> None:
    lmap = LikelihoodMap(EstimatorConfig(), QBALL)
    _hover(lmap, 1.0, 1.0, (0.0, 0.0), 6, detection=False)
    before = lmap.p.copy()
    lmap.update(3.0, 500.0, 500.0, 0.0, 0.0, True)  # far outside: β = 0 in every cell
    assert np.all(np.isfinite(lmap.p))
    np.testing.assert_array_equal(lmap.p, before)
    assert lmap.skipped == 1


def test_mu_one_zeroes_cells_a_fresh_puff_certainly_covers() -> None:
    lmap = LikelihoodMap(EstimatorConfig(mu=1.0), QBALL)
    lmap.update(0.0, 1.05, 1.05, 0.0, 0.0, False)
    lmap.update(0.1, 1.05, 1.05, 0.0, 0.0, False)  # τ = 0.1 s: S clips to 1 at the UAV
    iy, ix = 10, 10
    assert lmap.p[iy, ix] == 0.0
    assert math.isclose(float(lmap.p.sum()), 1.0, abs_tol=1e-12)


@pytest.mark.parametrize("field", ["t_s", "x_m", "y_m", "wind_u_mps", "wind_v_mps"])
@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_update_rejects_non_finite_inputs(field: str, bad: float) -> None:
    lmap = LikelihoodMap(EstimatorConfig(), QBALL)
    args = {"t_s": 1.0, "x_m": 1.0, "y_m": 1.0, "wind_u_mps": 0.1, "wind_v_mps": 0.0}
    args[field] = bad
    with pytest.raises(ValueError, match=field):
        lmap.update(**args, detection=False)
    assert lmap.updates == 0


def test_update_rejects_time_going_backwards() -> None:
    lmap = LikelihoodMap(EstimatorConfig(), QBALL)
    lmap.update(5.0, 1.0, 1.0, 0.0, 0.0, False)
    with pytest.raises(ValueError, match="backwards"):
        lmap.update(4.0, 1.0, 1.0, 0.0, 0.0, False)


@pytest.mark.parametrize(
    "bounds", [(0.0, 0.0, 0.0, 1.0), (1.0, 0.0, 0.0, 1.0), (0.0, 1.0, 0.0, math.nan)]
)
def test_constructor_rejects_bad_bounds(bounds: tuple[float, float, float, float]) -> None:
    with pytest.raises(ValueError):
        LikelihoodMap(EstimatorConfig(), bounds)


def test_grid_geometry_tiles_the_bounds() -> None:
    lmap = LikelihoodMap(EstimatorConfig(cell_m=0.1), (1.0, 3.0, -0.5, 0.75))
    assert lmap.shape == (12, 20)  # round(1.25 / 0.1) = 12 rows of 1.25/12 m
    l_x, l_y = lmap.cell_m
    assert math.isclose(l_x, 0.1) and math.isclose(l_y, 1.25 / 12)
    assert lmap.origin_m == (1.0, -0.5)
    assert math.isclose(lmap.centers_x[0], 1.05) and math.isclose(lmap.centers_x[-1], 2.95)
    assert math.isclose(lmap.centers_y[-1] + l_y / 2, 0.75)
    assert math.isclose(float(lmap.p.sum()), 1.0)


def test_p_is_read_only() -> None:
    lmap = LikelihoodMap(EstimatorConfig(), QBALL)
    with pytest.raises(ValueError):
        lmap.p[0, 0] = 1.0


def test_history_memory_is_bounded_by_window_not_flight() -> None:
    cfg = EstimatorConfig(history_window_s=10.0, history_max_entries=15)
    lmap = LikelihoodMap(cfg, (0.0, 0.5, 0.0, 0.5))
    sizes = set()
    for k in range(1500):
        lmap.update(0.5 * k, 0.25, 0.25, 0.05, 0.0, k % 7 == 0)
        sizes.add(lmap.history_bytes)
        assert lmap.history_len <= 15
    assert len(sizes) == 1
    wide = LikelihoodMap(EstimatorConfig(history_window_s=10.0), (0.0, 0.5, 0.0, 0.5))
    for k in range(200):
        wide.update(0.5 * k, 0.25, 0.25, 0.05, 0.0, False)
    assert wide.history_len == 21  # releases at t_q − 10 s … t_q


def test_map_record_has_the_log_fields() -> None:
    lmap = LikelihoodMap(EstimatorConfig(), QBALL)
    rec = lmap.to_record()
    assert rec["shape"] == [20, 20]
    assert rec["origin_m"] == [0.0, 0.0]
    p = np.array(rec["p"])
    assert p.shape == (20, 20) and math.isclose(float(p.sum()), 1.0)
