"""The app (``companion fly``) on real PX4 SIH and real ArduCopter SITL (issue #11).

exp1-exp3, SIGTERM mid-mission, a 5 s link cut and two missions in a row, each on a
freshly booted autopilot. Targets (issue #11, "Show"): every mission completes within
0.10 m, true speed p95 <= 0.18 m/s, true height within 0.1 m of the mission's height over
SEARCH, no failsafe. Each test records its row (tests/real_sitl/missions.py) before it
asserts, so a failing run still leaves its numbers.
"""

from __future__ import annotations

import os
import re
import time
from pathlib import Path
from typing import Any

import pytest

from companion.config import default_config_path
from tests.real_sitl.autopilots import RealAutopilot
from tests.real_sitl.missions import FlyRun, record_row, write_config

pytestmark = [pytest.mark.real_sitl, pytest.mark.timeout(1800)]

MISSION_HEIGHT_M = 0.7  # config/qball.toml [arena] altitude_m
MISSION_TIMEOUT_S = 600.0
QBALL = default_config_path().read_text(encoding="utf-8")
HAS_VEHICLE_ORIGIN = re.search(r"(?m)^origin = ", QBALL) is not None
HAS_POSITION_ACCURACY = "position_accuracy_m" in QBALL  # the app checks positioning fit


def config_for(autopilot: RealAutopilot, path: Path, **extra: str) -> Path:
    overrides: dict[str, str] = {}
    additions: dict[str, dict[str, str]] = {}
    # Both spawn at local NED (0, 0): put the arena's start (1, 1) there.
    overrides.update(origin_north_m="-1.0", origin_east_m="-1.0")
    if autopilot.name == "arducopter" and HAS_POSITION_ACCURACY:
        # ArduPilot SITL flies on its (simulated) GPS, h_acc 0.30 m: accept it, as the
        # app's refusal says a user may, to see how the mission flies on it.
        additions["failsafe"] = {"position_accuracy_m": "0.35"}
    overrides.update(extra)
    for section, key, value in extra_settings(os.environ.get("PLUME_SEEKER_REAL_SITL_SET", "")):
        if re.search(rf"(?m)^{re.escape(key)} = ", QBALL):
            overrides[key] = value  # a key the shipped config sets (each is there once)
        else:
            additions.setdefault(section, {})[key] = value
    return write_config(path, overrides, additions)


def extra_settings(spec: str) -> list[tuple[str, str, str]]:
    """``"vehicle.max_speed_mps=0.12;failsafe.position_accuracy_m=0.2"`` as (section, key,
    value): a probe's settings on top of the shipped config (PLUME_SEEKER_REAL_SITL_SET)."""
    out = []
    for item in filter(None, (part.strip() for part in spec.split(";"))):
        name, _, value = item.partition("=")
        section, _, key = name.strip().rpartition(".")
        if not (section and key and value.strip()):
            raise ValueError(f"PLUME_SEEKER_REAL_SITL_SET: {item!r} is not section.key=value")
        out.append((section, key, value.strip()))
    return out


def fly(
    autopilot: RealAutopilot, tmp_path: Path, scenario: str, label: str, **extra: str
) -> FlyRun:
    cfg = config_for(autopilot, tmp_path / f"{label}.toml", **extra)
    return FlyRun(autopilot, cfg, tmp_path / "flights", scenario, label)


def assert_on_target(row: dict[str, Any]) -> None:
    assert row["rc"] == 0 and row["status"] == "completed", row
    assert row["error_m"] is not None and row["error_m"] <= 0.10, row
    assert not row["failsafes"], row
    assert row["true_p95_speed_mps"] <= 0.18, row
    assert abs(row["true_min_height_m"] - MISSION_HEIGHT_M) <= 0.1, row
    assert abs(row["true_max_height_m"] - MISSION_HEIGHT_M) <= 0.1, row


def wait_landed(autopilot: RealAutopilot, timeout_s: float = 60.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        last = autopilot.truth.last()
        monitor = autopilot.monitor
        on_ground = last is not None and last.height_m < 0.05
        if on_ground and monitor is not None and monitor.armed is False:
            return True
        time.sleep(0.2)
    return False


def reach_survey(run: FlyRun) -> bool:
    """Wait until 5 s into the survey; False when the app never got there."""
    try:
        run.wait_phase("survey", 180.0)
    except AssertionError:
        return False
    time.sleep(5.0)
    return True


@pytest.mark.parametrize("scenario", ["exp1", "exp2", "exp3"])
def test_experiment_completes_on_target(
    autopilot: RealAutopilot, tmp_path: Path, scenario: str
) -> None:
    run = fly(autopilot, tmp_path, scenario, scenario)
    run.finish(MISSION_TIMEOUT_S)
    row = run.row()
    row["landed_disarmed"] = wait_landed(autopilot)
    record_row(row, run)
    assert_on_target(row)
    assert row["landed_disarmed"], row


def test_sigterm_mid_mission_lands_and_writes_the_summary(
    autopilot: RealAutopilot, tmp_path: Path
) -> None:
    run = fly(autopilot, tmp_path, "exp1", "sigterm")
    reached = reach_survey(run)
    run.sigterm()
    t_signal = time.monotonic()
    run.finish(120.0)
    row = run.row()
    row["landed_disarmed"] = wait_landed(autopilot)
    row["signal_to_exit_s"] = run.t_end - t_signal
    record_row(row, run)
    assert reached, row
    assert row["rc"] == 1, row
    assert row["status"] == "aborted" and row["stop_reason"] == "sigterm", row
    assert row["landed_disarmed"], row


def test_a_5_s_link_cut_in_the_survey_and_the_mission_still_completes(
    autopilot: RealAutopilot, tmp_path: Path
) -> None:
    run = fly(autopilot, tmp_path, "exp1", "link-cut-5s")
    reached = reach_survey(run)
    if reached:
        autopilot.cut_link(5.0)
    run.finish(MISSION_TIMEOUT_S)
    row = run.row()
    assert autopilot.relay is not None
    row["dropped_datagrams"] = autopilot.relay.dropped
    record_row(row, run)
    assert reached, row
    assert row["dropped_datagrams"] > 0, row  # the cut happened
    assert row["rc"] == 0 and row["status"] == "completed", row
    assert row["error_m"] is not None and row["error_m"] <= 0.10, row


def test_two_missions_in_a_row_on_one_boot(autopilot: RealAutopilot, tmp_path: Path) -> None:
    rows = []
    for k in (1, 2):
        # The second starts where the first landed: place the arena there when the app
        # can ([arena] origin = "vehicle"), as a user would.
        again = {"origin": '"vehicle"'} if k == 2 and HAS_VEHICLE_ORIGIN else {}
        run = fly(autopilot, tmp_path, "exp1", f"two-in-a-row-{k}", **again)
        run.finish(MISSION_TIMEOUT_S)
        row = run.row()
        row["landed_disarmed"] = wait_landed(autopilot)
        record_row(row, run)
        rows.append(row)
    for row in rows:
        assert row["rc"] == 0 and row["status"] == "completed", row
