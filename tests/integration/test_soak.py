"""A short soak: a few missions in a row in one process leave nothing behind.

After the first mission (the baseline: libraries loaded, pools started) no later one may
leave more threads, file descriptors, sockets or asyncio tasks. The 30-mission soak with
its memory figures is benchmarks/soak.py.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from companion.config import Config
from sim.soak import leaks, soak_batch, soak_mavsdk

pytestmark = pytest.mark.integration


def test_missions_through_mavsdk_on_one_loop_and_one_stand_in_leak_nothing(
    qball: Config, tmp_path: Path
) -> None:
    cfg = qball.with_overrides(planner={"waypoint_budget": 2})
    snaps = soak_mavsdk(cfg, 3, tmp_path)
    assert [s.status for s in snaps] == ["completed"] * 3
    assert snaps[0].sockets > 0  # mavsdk's, at least: the counts see what they count
    assert leaks(snaps) == [], [s.as_dict() for s in snaps]
    assert all(s.tasks == 0 for s in snaps)


def test_batch_missions_in_one_process_leak_nothing(qball: Config) -> None:
    cfg = qball.with_overrides(planner={"waypoint_budget": 4})
    snaps = soak_batch(cfg, 3)
    assert len(snaps) == 3 and all(s.status in ("completed", "aborted") for s in snaps)
    assert leaks(snaps) == [], [s.as_dict() for s in snaps]
