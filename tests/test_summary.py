"""Mission metrics, the utility of eqs. 17–20 and the summary record."""

from __future__ import annotations

import math

import numpy as np
import pytest

from companion.config import default_config_path, load_config
from companion.samples import Sample
from companion.seeker import Seeker, SeekerSettings
from companion.summary import (
    SUCCESS_RADIUS_M,
    MissionMetrics,
    UtilityWeights,
    map_record,
    success_radius_m,
    summary_record,
    utility,
)

QBALL = load_config(default_config_path())


def test_utility_is_eqs_17_to_20_worked_by_hand() -> None:
    w = UtilityWeights(eta_ec=1.0, eta_ds=0.5, eta_pl=0.25)
    # U = 1.0 * 0.6 + 0.25 * (1.5 / 3.0) - 0.5 * 0.2 = 0.6 + 0.125 - 0.1
    assert utility(0.6, 1.5, 3.0, 0.2, w) == pytest.approx(0.625)
    assert utility(0.6, 0.0, 0.0, 0.2, w) == pytest.approx(0.5)  # nothing read: P_a = 0


def test_utility_weights_must_rank_energy_over_distance_over_pollutant() -> None:
    with pytest.raises(ValueError):
        UtilityWeights(eta_ec=0.5, eta_ds=1.0, eta_pl=0.1)
    with pytest.raises(ValueError):
        UtilityWeights(eta_ec=1.0, eta_ds=0.1, eta_pl=0.2)
    assert "eqs. 17-20" in UtilityWeights().describe()


def test_metrics_add_up_path_time_and_mean_reading() -> None:
    m = MissionMetrics(source_xy=(1.0, 1.0))
    for t, x, r in [(0.0, 0.0, 1.0), (1.0, 0.3, 2.0), (2.0, 0.3, 3.0)]:
        m.on_sample(Sample(t, x, 0.0, r, 0.0, 0.0))
    m.on_position(3.0, 0.3, 0.4)
    assert m.path_m == pytest.approx(0.7)
    assert m.time_s == 3.0
    assert m.mean_reading == pytest.approx(2.0)
    assert m.max_reading == 3.0


def test_time_to_localize_is_when_the_estimate_last_came_within_ten_cm() -> None:
    m = MissionMetrics(source_xy=(1.0, 1.0))
    m.on_estimate(1.0, 1.05, 1.0)  # in
    m.on_estimate(2.0, 1.3, 1.0)  # out again
    m.on_estimate(3.0, 1.02, 1.0)  # in, and stays
    m.on_estimate(4.0, 0.99, 1.01)
    assert m.time_to_localize_s == 3.0
    m.on_estimate(5.0, 2.0, 2.0)
    assert m.time_to_localize_s is None


def test_summary_record_holds_design_md_fields() -> None:
    seeker = Seeker(SeekerSettings.from_config(QBALL), np.random.default_rng(1))
    m = MissionMetrics(source_xy=(1.8, 1.8))
    for i in range(20):
        s = Sample(0.1 * i, 1.0 + 0.01 * i, 1.0, 0.5, -0.03, -0.03)
        seeker.add_sample(s)
        m.on_sample(s)
    rec = summary_record(seeker, m, battery_left=0.8, status="completed")
    for key in (
        "status", "estimate", "credible_50", "credible_90", "waypoints", "time_s", "path_m",
        "battery_left", "mean_reading", "utility", "time_to_localize_s", "source", "error_m",
        "success",
    ):  # fmt: skip
        assert key in rec, key
    est = rec["estimate"]
    assert rec["error_m"] == pytest.approx(math.hypot(est["x"] - 1.8, est["y"] - 1.8))
    assert rec["credible_50"]["cells"] <= rec["credible_90"]["cells"]
    assert len(rec["credible_90"]["bbox_m"]) == 4


def test_summary_without_truth_has_no_error() -> None:
    seeker = Seeker(SeekerSettings.from_config(QBALL), np.random.default_rng(1))
    rec = summary_record(seeker, MissionMetrics(), battery_left=1.0, status="aborted")
    assert rec["error_m"] is None and rec["success"] is None and "source" not in rec


def test_map_record_is_a_full_snapshot_that_sums_to_one() -> None:
    seeker = Seeker(SeekerSettings.from_config(QBALL), np.random.default_rng(1))
    rec = map_record(seeker)
    n_y, n_x = rec["shape"]
    assert len(rec["p"]) == n_y and len(rec["p"][0]) == n_x
    assert sum(map(sum, rec["p"])) == pytest.approx(1.0)
    assert rec["cell_m"] == [0.1, 0.1] and rec["origin_m"] == [0.0, 0.0]


def test_the_success_radius_is_five_percent_of_the_arenas_shorter_side() -> None:
    assert success_radius_m(QBALL.arena.bounds) == SUCCESS_RADIUS_M == 0.10  # the Qball's
    assert success_radius_m((0.0, 30.0, 0.0, 30.0)) == pytest.approx(1.5)  # the field's
    assert success_radius_m((0.0, 40.0, 10.0, 30.0)) == pytest.approx(1.0)


def test_a_field_metrics_counts_an_estimate_within_its_own_radius() -> None:
    m = MissionMetrics(source_xy=(10.0, 10.0), success_radius_m=1.5)
    m.on_estimate(1.0, 11.2, 10.5)  # 1.3 m off: in at field scale, out at the Qball's
    assert m.time_to_localize_s == 1.0
    seeker = Seeker(SeekerSettings.from_config(QBALL), np.random.default_rng(1))
    rec = summary_record(seeker, m, battery_left=0.8, status="completed")
    assert rec["success_radius_m"] == 1.5
    assert rec["success"] is (rec["error_m"] <= 1.5)
    with pytest.raises(ValueError):
        MissionMetrics(success_radius_m=0.0)
