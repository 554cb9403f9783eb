"""The mission's phases and how a flight can end.

CONNECT → PREFLIGHT → TAKEOFF → SURVEY → SEEK → FINISH → LAND (or HOLD). A failsafe or a
signal jumps straight to FINISH with an ``Ending`` that says how to leave the air.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass


class Phase(enum.Enum):
    CONNECT = "connect"
    PREFLIGHT = "preflight"
    TAKEOFF = "takeoff"
    SURVEY = "survey"
    SEEK = "seek"
    FINISH = "finish"
    LAND = "land"
    HOLD = "hold"


class EndAction(enum.Enum):
    """What the vehicle does once the mission is over."""

    LAND = "land"  # land and disarm
    HOLD = "hold"  # stop offboard: the autopilot hovers in HOLD
    DISARM = "disarm"  # still on the ground: disarm if armed
    NONE = "none"  # hands off: a pilot (or the autopilot) has the vehicle


class Status(enum.Enum):
    """The summary's ``status``, the batch simulator's words: ``completed`` when the
    planner ended the mission, ``aborted`` when a failsafe, a signal or a refused command
    ended it early, ``failed`` when it never got going (no link, not healthy)."""

    DONE = "completed"
    ABORTED = "aborted"
    FAILED = "failed"


@dataclass(frozen=True, slots=True)
class Ending:
    """Why and how the mission ends."""

    status: Status
    reason: str
    action: EndAction


class EndMission(Exception):
    """Unwinds the flight loops to FINISH with an ``Ending``."""

    def __init__(self, ending: Ending) -> None:
        super().__init__(ending.reason)
        self.ending = ending
