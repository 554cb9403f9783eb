"""Route mavsdk's C++ log lines into Python ``logging`` instead of stderr.

mavsdk prints every C++ log line to stderr by default; a flight at a high speed factor
floods it. ``route_mavsdk_logs()`` installs one handler (mavsdk keeps a single global
subscriber) that forwards warnings and errors at their level and the rest at DEBUG to
the ``mavsdk`` logger.
"""

from __future__ import annotations

import logging

import mavsdk


def route_mavsdk_logs() -> None:
    """Silence mavsdk's own stderr output and forward it to the ``mavsdk`` logger."""
    logger = logging.getLogger("mavsdk")
    levels = {
        mavsdk.LogLevel.DEBUG: logging.DEBUG,
        mavsdk.LogLevel.INFO: logging.DEBUG,
        mavsdk.LogLevel.WARN: logging.WARNING,
        mavsdk.LogLevel.ERROR: logging.ERROR,
    }

    def forward(level: mavsdk.LogLevel, message: str, file: str | None, line: int) -> bool:
        logger.log(levels.get(level, logging.DEBUG), "%s", message)
        return True  # handled: mavsdk prints nothing itself

    mavsdk.log_subscribe(forward)
