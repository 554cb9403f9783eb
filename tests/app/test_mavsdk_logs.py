"""mavsdk's log lines into logging: a flood of one warning after a link loss becomes one
line per window (companion/vehicle/mavsdk_logs.py), fed the way mavsdk calls it."""

from __future__ import annotations

import logging

import mavsdk
import pytest

from companion.vehicle.mavsdk_logs import MavsdkLogForwarder


class Clock:
    def __init__(self) -> None:
        self.now_s = 100.0

    def __call__(self) -> float:
        return self.now_s


def test_a_flood_of_sending_message_failed_is_one_warning_a_window(
    caplog: pytest.LogCaptureFixture,
) -> None:
    clock = Clock()
    forward = MavsdkLogForwarder(logging.getLogger("mavsdk"), window_s=10.0, clock=clock)
    with caplog.at_level(logging.DEBUG, logger="mavsdk"):
        for _ in range(500):  # the link is gone: every send fails, for 5 s
            assert forward(mavsdk.LogLevel.WARN, "Sending message failed", "udp.cpp", 1)
            clock.now_s += 0.01
        forward(mavsdk.LogLevel.WARN, "Heartbeats from system 1 timed out", None, 0)
        clock.now_s += 10.0  # a new window: the next one says how many were held back
        forward(mavsdk.LogLevel.WARN, "Sending message failed", "udp.cpp", 1)
        forward(mavsdk.LogLevel.DEBUG, "Discovered component", None, 0)
    lines = [(r.levelno, r.getMessage()) for r in caplog.records]
    assert lines == [
        (logging.WARNING, "Sending message failed"),
        (logging.WARNING, "Heartbeats from system 1 timed out"),
        (logging.WARNING, "Sending message failed (499 more held back in the last 10 s)"),
        (logging.DEBUG, "Discovered component"),
    ]
