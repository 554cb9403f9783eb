"""Height above the take-off point, and the local NED down where it is zero.

The autopilot's relative altitude (GLOBAL_POSITION_INT.relative_alt, metres above home;
PX4 and ArduPilot set home where they arm) is the height. Setpoints travel in local NED,
so the adapter needs the down coordinate of that zero, the *datum*: each pair of a height
and the local down measured within ``PAIR_S`` of each other gives one sample
``down + height``; the datum is the median of the last ``WINDOW`` samples, so a pair taken
a little apart while climbing, or one odd reading, does not move it, and a new home
(set at arming) takes over within half a window.
"""

from __future__ import annotations

import math
import statistics
from collections import deque

PAIR_S = 0.2  # a height and a local down this close in time make one datum sample
WINDOW = 15  # samples in the median (about 0.5 s at 30 Hz)


class HeightDatum:
    def __init__(self, window: int = WINDOW) -> None:
        self._samples: deque[float] = deque(maxlen=window)
        self._down_m = math.nan
        self._down_at_s = -math.inf

    def on_down(self, down_m: float, now_s: float) -> None:
        """A local NED down from LOCAL_POSITION_NED, received at ``now_s`` (monotonic)."""
        if math.isfinite(down_m):
            self._down_m, self._down_at_s = down_m, now_s

    def on_height(self, height_m: float, now_s: float) -> None:
        """A height above take-off, received at ``now_s``; pairs it with the last down."""
        if math.isfinite(height_m) and now_s - self._down_at_s <= PAIR_S:
            self._samples.append(self._down_m + height_m)

    @property
    def ground_down_m(self) -> float:
        """Local NED down of the take-off point (NaN until a pair was seen)."""
        return statistics.median(self._samples) if self._samples else math.nan
