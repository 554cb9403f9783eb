"""The field profile (config/field.toml, 30 m x 30 m at 1 m/s) flown end to end through the
stand-in at 5x with GPS-grade positioning (issue 16)."""

from __future__ import annotations

from pathlib import Path

import pytest

from companion.config import Config, load_config
from companion.summary import success_radius_m
from tests.integration.sitl_flight import fly
from tests.integration.test_flights import assert_design_log_format

pytestmark = pytest.mark.integration

FIELD_CONFIG = Path(__file__).resolve().parents[2] / "config" / "field.toml"

#: The batch simulator finds a random source in a random wind within 1.5 m in most
#: missions (docs/benchmarks/field.md), and a flight through the stand-in is not
#: bit-reproducible, so a miss is flown again with the next seed (three at most). A
#: mission that runs to the battery reserve (1 of 100 in field run 5's builtin random
#: gusty cell) is a miss too once it has landed with no failsafe but the battery's and a
#: resumed sensor hold; a broken profile, any other abort or failsafe fails outright.
ATTEMPT_SEEDS = (1, 2, 3)


@pytest.fixture(scope="module")
def field() -> Config:
    """config/field.toml as a user copies it, with the sensors the stand-in serves: the gas
    as NAMED_VALUE_FLOAT "GAS" (the file's own) and the wind as WIND_COV (the file's
    anemometer is a serial port the test machine lacks)."""
    cfg = load_config(FIELD_CONFIG)
    return cfg.with_overrides(sensors={"wind": "mavlink", "wind_frame": "earth"})


def test_the_field_profile_is_flown_and_the_source_found(field: Config, tmp_path: Path) -> None:
    radius = success_radius_m(field.arena.bounds)
    assert radius == pytest.approx(1.5)  # 5 % of the 30 m field's side
    assert field.sitl.positioning == "gps" and field.sitl.gps_error_m > 0.0
    misses = []
    for seed in ATTEMPT_SEEDS:
        cfg = field.with_overrides(scenario={"seed": seed})
        flight = fly(cfg, tmp_path / f"seed{seed}", scenario="random")
        s = flight.summary
        if s["stop_reason"] == "low_battery":
            flight.assert_ended_at_the_reserve(tolerated=("sensor",))
            misses.append((seed, s["stop_reason"], s["error_m"]))
            continue
        assert s["status"] == "completed", (s["status"], s["stop_reason"])
        assert s["planner"] == "surge-lmls"
        if s["error_m"] <= radius:
            break
        misses.append((seed, s["stop_reason"], s["error_m"]))
    else:
        pytest.fail(f"no field flight found the source within {radius} m: {misses}")
    assert s["success"] is True and s["success_radius_m"] == pytest.approx(radius)
    assert flight.result.exit_code == 0
    # a field mission, well inside the battery: 20 min of flight, 20 % reserve
    assert 60.0 < s["time_s"] < 0.8 * 1200.0
    assert s["battery_left"] > field.battery.reserve
    assert s["max_reading"] > field.estimator.threshold  # it met the ppm plume
    scenario = flight.records[0]["scenario"]
    assert scenario["wind_direction_mode"] == "random" and scenario["wind_speed_mps"] == 1.0
    assert flight.after.landed_state == "ON_GROUND" and not flight.after.armed
    # The only failsafe a sound flight may meet here is a stall of the readings: at 5x the
    # 2 s staleness window is 0.4 s of wall time, which a machine busy on every core can
    # miss; the hold must have resumed (the mission then completed, as asserted above).
    actions = flight.actions("sensor")
    assert all(f["name"] == "sensor" for f in flight.failsafes()), flight.failsafes()
    assert actions.count("hold") == actions.count("resume"), actions
    assert_design_log_format(flight.records)
