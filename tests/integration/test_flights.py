"""The paper's three experiments flown end to end: app → mavsdk → stand-in at 5x."""

from __future__ import annotations

from pathlib import Path

import pytest

from companion.config import Config
from tests.integration.sitl_flight import fly

pytestmark = pytest.mark.integration


@pytest.mark.parametrize("scenario", ["exp1", "exp2", "exp3"])
def test_the_experiment_is_flown_and_the_source_found(
    scenario: str, qball: Config, tmp_path: Path
) -> None:
    flight = fly(qball, tmp_path, scenario=scenario)
    s = flight.summary
    assert flight.wall_s <= 60.0
    assert flight.result.exit_code == 0, (s["status"], s["stop_reason"], s.get("error_m"))
    assert s["status"] == "completed"
    assert s["error_m"] <= 0.10
    assert flight.records[0]["type"] == "config" and flight.records[-1]["type"] == "summary"
    phases = flight.phases()
    assert phases[:4] == ["connect", "preflight", "takeoff", "survey"]
    assert "seek" in phases and phases[-2:] == ["finish", "land"]
    assert 5 < s["waypoints"] <= qball.planner.waypoint_budget  # the survey, then the search
    assert s["loop_lag_p50_ms"] is not None and s["loop_lag_p99_ms"] is not None
    assert flight.after.landed_state == "ON_GROUND" and not flight.after.armed
    assert not flight.failsafes()


def test_an_offboard_climb_takeoff_and_a_hold_finish(qball: Config, tmp_path: Path) -> None:
    cfg = qball.with_overrides(
        planner={"waypoint_budget": 1},
        vehicle={"takeoff": "offboard"},
        failsafe={"finish_action": "hold"},
    )
    flight = fly(cfg, tmp_path)
    assert flight.summary["status"] == "completed"
    texts = [r["text"] for r in flight.records if r.get("name") == "autopilot_text"]
    assert "INFO: Taking off" not in texts  # no NAV_TAKEOFF: it climbed in OFFBOARD
    assert flight.phases()[-2:] == ["finish", "hold"]
    assert flight.after.mode == "HOLD" and flight.after.armed
    assert -flight.after.down_m == pytest.approx(qball.arena.altitude_m, abs=0.1)
