"""Route mavsdk's C++ log lines into Python ``logging`` instead of stderr, floods rate-limited.

mavsdk prints every C++ log line to stderr by default; a flight at a high speed factor
floods it. ``route_mavsdk_logs()`` installs one handler (mavsdk keeps a single global
subscriber) that forwards warnings and errors at their level and the rest at DEBUG to
the ``mavsdk`` logger.

After a link loss mavsdk says "Sending message failed" for every message it cannot send
(hundreds of lines a second on a serial or radio link that went away). A warning or
error repeated within ``window_s`` is logged once; the next time it comes after the
window, the line says how many were held back (``MavsdkLogForwarder``).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

import mavsdk

_LEVELS = {
    mavsdk.LogLevel.DEBUG: logging.DEBUG,
    mavsdk.LogLevel.INFO: logging.DEBUG,
    mavsdk.LogLevel.WARN: logging.WARNING,
    mavsdk.LogLevel.ERROR: logging.ERROR,
}
_MAX_KEPT = 256  # distinct messages remembered (mavsdk's texts are few; a bound anyway)


class MavsdkLogForwarder:
    """mavsdk's log callback: forwards to ``logger``, one line per repeated warning a window.

    Called on mavsdk's own threads, hence the lock.
    """

    def __init__(
        self,
        logger: logging.Logger,
        window_s: float = 10.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.logger = logger
        self.window_s = window_s
        self._clock = clock
        self._lock = threading.Lock()
        self._bursts: dict[str, tuple[float, int]] = {}  # message -> (window start, held back)

    def __call__(self, level: mavsdk.LogLevel, message: str, file: str | None, line: int) -> bool:
        py_level = _LEVELS.get(level, logging.DEBUG)
        if py_level < logging.WARNING:
            self.logger.log(py_level, "%s", message)
            return True
        with self._lock:
            held = self._hold_back(message)
        if held is None:
            return True
        if held:
            self.logger.log(
                py_level, "%s (%d more held back in the last %g s)", message, held, self.window_s
            )
        else:
            self.logger.log(py_level, "%s", message)
        return True  # handled: mavsdk prints nothing itself

    def _hold_back(self, message: str) -> int | None:
        """None: a repeat inside its window (say nothing); else how many were held back."""
        now = self._clock()
        burst = self._bursts.get(message)
        if burst is not None and now - burst[0] < self.window_s:
            self._bursts[message] = (burst[0], burst[1] + 1)
            return None
        if burst is None and len(self._bursts) >= _MAX_KEPT:
            self._bursts.clear()
        self._bursts[message] = (now, 0)
        return 0 if burst is None else burst[1]


def route_mavsdk_logs() -> None:
    """Silence mavsdk's own stderr output and forward it to the ``mavsdk`` logger."""
    mavsdk.log_subscribe(MavsdkLogForwarder(logging.getLogger("mavsdk")))
