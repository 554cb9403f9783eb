"""The paper's three experiments flown end to end: app → mavsdk → stand-in at 5x."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from companion.config import Config
from companion.report.log_data import load_flight
from tests.integration.sitl_flight import fly

pytestmark = pytest.mark.integration


#: The method finds the source (error <= 0.10 m) in about 90-98 % of missions (exp3, the
#: highly variant wind, is the hardest; docs/benchmarks/seeker.md), and a flight through
#: the stand-in is not bit-reproducible. So a miss is flown again once with the next seed:
#: a working method then fails this test about 1 % of the time on exp3, and a broken one
#: (or any abort, failsafe or overrun) fails it outright.
ATTEMPT_SEEDS = (1, 2)
FILAMENT_ATTEMPT_SEEDS = (1, 2, 3, 4, 5)


@pytest.mark.parametrize("scenario", ["exp1", "exp2", "exp3"])
def test_the_experiment_is_flown_and_the_source_found(
    scenario: str, qball: Config, tmp_path: Path
) -> None:
    misses = []
    for seed in ATTEMPT_SEEDS:
        cfg = qball.with_overrides(scenario={"seed": seed})
        flight = fly(cfg, tmp_path / f"seed{seed}", scenario=scenario)
        s = flight.summary
        assert s["status"] == "completed", (s["status"], s["stop_reason"])
        if s["error_m"] <= 0.10:
            break
        misses.append((seed, s["stop_reason"], s["error_m"]))
    else:
        pytest.fail(f"{scenario}: no flight found the source within 0.10 m: {misses}")
    assert flight.result.exit_code == 0, (s["status"], s["stop_reason"], s.get("error_m"))
    assert flight.records[0]["type"] == "config" and flight.records[-1]["type"] == "summary"
    phases = flight.phases()
    assert phases[:4] == ["connect", "preflight", "takeoff", "survey"]
    assert "seek" in phases and phases[-2:] == ["finish", "land"]
    assert 5 < s["waypoints"] <= qball.planner.waypoint_budget  # the survey, then the search
    assert s["loop_lag_p50_ms"] is not None and s["loop_lag_p99_ms"] is not None
    assert flight.after.landed_state == "ON_GROUND" and not flight.after.armed
    assert not flight.failsafes()
    assert_design_log_format(flight.records)
    assert load_flight(flight.result.log_path).summary is not None  # the report reads it


REQUIRED = {
    "phase": {"phase"},
    "sample": {"x", "y", "reading", "detection", "wind_u", "wind_v"},
    "waypoint": {"k", "x", "y"},
    "estimate": {"x", "y"},
    "map": {"shape", "cell_m", "origin_m", "p"},
    "summary": {
        "status",
        "estimate",
        "credible_50",
        "credible_90",
        "waypoints",
        "time_s",
        "path_m",
        "battery_left",
        "mean_reading",
        "utility",
        "time_to_localize_s",
        "source",
        "error_m",
        "loop_lag_p50_ms",
        "loop_lag_p99_ms",
    },
}


def assert_design_log_format(records: list[dict[str, Any]]) -> None:
    """DESIGN.md's flight log: config first, summary last, the named fields, time ordered."""
    assert records[0]["type"] == "config" and "config" in records[0]
    assert [r["type"] for r in records].count("summary") == 1
    for r in records:
        missing = REQUIRED.get(r["type"], set()) - set(r)
        assert not missing, (r["type"], missing)
    times = [float(r["t"]) for r in records]
    assert times == sorted(times)
    maps = [r for r in records if r["type"] == "map"]
    waypoints = [r for r in records if r["type"] == "waypoint"]
    assert len(maps) >= len(waypoints)  # at least one snapshot per waypoint
    n_y, n_x = maps[-1]["shape"]
    p = np.asarray(maps[-1]["p"], dtype=float)
    assert p.shape == (n_y, n_x)
    assert p.sum() == pytest.approx(1.0)


@pytest.mark.parametrize("scenario", ["exp1"])
def test_the_new_planner_finds_the_source_in_the_filament_world(
    scenario: str, qball: Config, tmp_path: Path
) -> None:
    """surge-lmls through mavsdk and the stand-in in the intermittent filament plume; the
    stand-in's world is built from the same [world] model the batch simulator uses.

    There it finds exp1's source (a gusty wind) in 92 % of missions in evaluation 6 (87–89 %
    before; docs/benchmarks/seeker-wild.md), and a CI run once missed with two seeds (0.117
    and 0.141 m). In a patchy plume a mission may also run to the battery reserve: 8 of that
    cell's 100, and seed 1 through the stand-in, which is not bit-reproducible, did so at
    164 s where the batch finds the source at 83 s. That ending is the planner's own (the
    Seeker stops at ``battery.reserve`` and the runner finishes and lands), so it counts as a
    miss once the vehicle is down and disarmed with no other failsafe. An attempt then
    fails about 15 % of the time (8 % not found, 7 % found at the reserve), and five seeds
    make a spurious failure about one run in 13 000, while a broken planner, any other
    abort or failsafe, or a battery end that does not land still fails outright."""
    misses = []
    for seed in FILAMENT_ATTEMPT_SEEDS:
        cfg = qball.with_overrides(
            world={"model": "filament"}, planner={"name": "surge-lmls"}, scenario={"seed": seed}
        )
        flight = fly(cfg, tmp_path / f"seed{seed}", scenario=scenario)
        s = flight.summary
        if s["stop_reason"] == "low_battery":
            flight.assert_ended_at_the_reserve()
            misses.append((seed, s["stop_reason"], s["error_m"]))
            continue
        assert s["status"] == "completed", (s["status"], s["stop_reason"])
        assert s["planner"] == "surge-lmls"
        if s["error_m"] <= 0.10:
            break
        misses.append((seed, s["stop_reason"], s["error_m"]))
    else:
        pytest.fail(f"{scenario}: no filament flight found the source within 0.10 m: {misses}")
    assert flight.records[0]["config"]["world"]["model"] == "filament"
    assert flight.result.exit_code == 0
    assert flight.after.landed_state == "ON_GROUND" and not flight.after.armed
    assert not flight.failsafes()
    assert_design_log_format(flight.records)
