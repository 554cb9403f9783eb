"""The source estimate (paper section 5.2, DESIGN.md "Source estimate").

The centroid of the three positions with the highest readings, if some reading was
significant and the initial survey is over; otherwise the centre of the most probable
LMLS cell. Only the three best readings are ever kept, so memory does not grow.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from companion.estimator.likelihood_map import LikelihoodMap

Reading = tuple[float, float, float]  # (value, x_m, y_m)


class ReadingTracker:
    """Keeps the three highest readings seen, with where they were taken."""

    def __init__(self, keep: int = 3) -> None:
        if keep < 1:
            raise ValueError(f"keep must be at least 1, got {keep}")
        self._keep = keep
        self._best: list[Reading] = []  # highest first

    def add(self, reading: float, x_m: float, y_m: float) -> None:
        """Offer one reading; NaN or infinite values are rejected with ValueError."""
        for name, value in (("reading", reading), ("x_m", x_m), ("y_m", y_m)):
            if not math.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value!r}")
        if len(self._best) == self._keep and reading <= self._best[-1][0]:
            return  # ties keep the earlier reading
        self._best.append((float(reading), float(x_m), float(y_m)))
        self._best.sort(key=lambda r: -r[0])  # stable: earlier first among equals
        del self._best[self._keep :]

    def top(self) -> list[Reading]:
        """The kept readings as (value, x_m, y_m), highest first."""
        return list(self._best)

    def centroid(self) -> tuple[float, float]:
        """The kept readings' centroid (x_m, y_m): the paper's estimate. Needs a reading."""
        if not self._best:
            raise ValueError("no reading kept yet")
        n = len(self._best)
        return sum(r[1] for r in self._best) / n, sum(r[2] for r in self._best) / n

    def __len__(self) -> int:
        return len(self._best)


@dataclass(frozen=True)
class SourceEstimate:
    """Where the source probably is (arena frame, m) and which rule gave it."""

    x_m: float
    y_m: float
    method: Literal["readings", "map"]


def estimate_source(
    tracker: ReadingTracker, lmap: LikelihoodMap, *, significant: float, surveying: bool
) -> SourceEstimate:
    """Centroid of the best three readings if one exceeded ``significant`` and the survey
    is over; else the centre of the most probable LMLS cell."""
    best = tracker.top()
    if not surveying and best and best[0][0] > significant:
        x_m, y_m = tracker.centroid()
        return SourceEstimate(x_m=x_m, y_m=y_m, method="readings")
    x_m, y_m = lmap.most_probable()
    return SourceEstimate(x_m=x_m, y_m=y_m, method="map")
