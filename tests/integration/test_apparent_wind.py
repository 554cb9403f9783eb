"""A mast anemometer on a moving drone reads the wind minus the drone's velocity; the
samples the Seeker gets carry the wind over the ground (the stand-in at 5x, a virtual
anemometer that reads as one riding the vehicle would)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from companion.config import Config
from tests.integration.sitl_flight import fly

pytestmark = pytest.mark.integration


def test_samples_carry_the_true_wind_while_the_anemometer_rides_the_vehicle(
    qball: Config, tmp_path: Path
) -> None:
    cfg = qball.with_overrides(
        planner={"waypoint_budget": 3},
        sensors={"wind_frame": "body-relative"},  # the virtual anemometer rides the vehicle
        world={"wind": {"kind": "constant", "speed_mps": 0.05}},
    )
    flight = fly(cfg, tmp_path)
    scenario = flight.records[0]["scenario"]
    speed, heading = scenario["wind_speed_mps"], math.radians(scenario["wind_direction_deg"])
    true_wind = np.array([speed * math.cos(heading), speed * math.sin(heading)])
    samples = [r for r in flight.records if r["type"] == "sample"]
    t = np.array([r["reading_t"] for r in samples])
    xy = np.array([[r["x"], r["y"]] for r in samples])
    wind = np.array([[r["wind_u"], r["wind_v"]] for r in samples])
    # Where the vehicle was flying (0.15 m/s, three times the wind), the anemometer read
    # the wind minus that: an error of ~0.15 m/s had nothing added it back.
    # The ground speed over a second around each sample (a busy machine delivers the
    # position late now and then, so sample-to-sample steps stall and jump).
    before = np.searchsorted(t, t - 0.5)
    after = np.minimum(np.searchsorted(t, t + 0.5, side="right") - 1, len(t) - 1)
    span_s = t[after] - t[before]
    ground_speed = np.hypot(*(xy[after] - xy[before]).T) / np.maximum(span_s, 1e-9)
    moving = (ground_speed > 0.1) & (span_s > 0.5)
    assert moving.sum() >= 20, (len(t), ground_speed)
    error = np.hypot(*(wind[moving] - true_wind).T)
    assert float(np.median(error)) < 0.03
    assert flight.summary["status"] == "completed"
