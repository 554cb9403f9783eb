"""A waypoint's deadline counts flying time only (companion/mission/leg_timer.py)."""

from __future__ import annotations

import pytest

from companion.mission.leg_timer import LegTimer


def test_paused_ticks_and_the_jump_after_a_gap_do_not_count() -> None:
    leg = LegTimer(10.0)
    for t in (10.1, 10.2, 10.3):  # flying
        leg.tick(t, paused=False)
    for t in (10.4, 11.0, 20.0):  # held (a stale sensor)
        leg.tick(t, paused=True)
    leg.tick(35.0, paused=False)  # the link came back: mission time jumped in this tick
    leg.tick(35.1, paused=False)
    assert leg.flown_s == pytest.approx(0.3 + 0.1)


def test_a_new_waypoint_starts_a_new_leg() -> None:
    leg = LegTimer(0.0)
    leg.tick(5.0, paused=False)
    leg.start(5.0)
    leg.tick(5.5, paused=False)
    assert leg.flown_s == pytest.approx(0.5)
