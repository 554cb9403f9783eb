"""The end of the search: passes over the source estimate (our addition to Fig. 7).

The paper's estimate is the centroid of the three highest readings, so the UAV must
fly right over the source. Once a very high reading is found (``refine_reading``), the
integrated planner flies passes over the current estimate b, alternating two kinds,
each after a reposition leg to its start:

    across the wind:  b − n H  →  b + n H          (n ⊥ the mean wind, H = refine_half_m)
    upwind:           b − u H  →  b + u γ          (u = −wind direction)

A pass samples the reading profile along a line through b; a higher reading on it
moves b. Across-wind passes centre b on the plume's axis, upwind passes climb the axis
to its end at the source, where the reading collapses (nothing is upwind of a source).
An upwind pass that ends still in the plume (its last readings at least
``refine_collapse`` times the highest reading) is followed by a surge, one more γ
upwind, until the plume ends.

The search ends when ``refine_settled_pairs`` pairs of passes in a row each moved b less
than ``refine_settle_m`` and ended their upwind pass in clean air, or after
``refine_max_passes`` passes. Every waypoint keeps the rules: at least γ from the UAV
and inside the geofence (a pass that would leave the fence is shortened; one shorter
than γ is turned in 45° steps).
"""

from __future__ import annotations

import math

import numpy as np

from companion.planner.geofence import Geofence, Vec, rotate, unit


class CrossingRefiner:
    """Hands out reposition and pass waypoints over the moving estimate b."""

    def __init__(
        self,
        fence: Geofence,
        gamma_m: float,
        half_m: float,
        max_passes: int,
        settle_m: float,
        collapse: float,
        settled_pairs: int = 1,
    ) -> None:
        if half_m <= 0.0:
            raise ValueError("refine_half_m must be > 0")
        self.fence = fence
        self.gamma_m = gamma_m
        self.half_m = half_m
        self.max_passes = max_passes
        self.settle_m = settle_m
        self.collapse = collapse
        self.settled_pairs = settled_pairs
        self._settled_run = 0
        self.passes = 0
        self.settled = False
        self._pending_end: Vec | None = None  # the pass's end, after its reposition leg
        self._b_at_pair_start: Vec | None = None
        self._next_kind = "across"

    @property
    def done(self) -> bool:
        return self.settled or self.passes >= self.max_passes

    def next_point(
        self, position: Vec, estimate: Vec, upwind: Vec, tail_ratio: float
    ) -> Vec | None:
        """The next waypoint, or None when the refinement is over.

        ``estimate`` is b (the three best readings' centroid), ``upwind`` a unit vector
        against the mean wind, ``tail_ratio`` the mean of the last readings of the leg
        just flown over the highest reading so far.
        """
        if self._pending_end is not None:
            end = self._pending_end  # the reposition leg is flown: now the pass
            self._pending_end = None
            self.passes += 1
            return end
        u = unit(upwind)
        if self._b_at_pair_start is None:
            self._b_at_pair_start = estimate.copy()
        elif self._next_kind == "across" and tail_ratio >= self.collapse and not self.done:
            # The upwind pass ended still in the plume: surge on upwind, one γ at a time.
            self.passes += 1
            return self.fence.place(position, u, self.gamma_m, self.gamma_m)
        elif self._next_kind == "across":  # a pair of passes just ended
            moved = float(np.hypot(*(estimate - self._b_at_pair_start)))
            self._b_at_pair_start = estimate.copy()
            if moved < self.settle_m and tail_ratio < self.collapse:
                self._settled_run += 1
            else:
                self._settled_run = 0
            self.settled = self._settled_run >= self.settled_pairs
        if self.done:
            return None
        if self._next_kind == "across":
            d = rotate(u, math.pi / 2.0)
            behind, ahead = self.half_m, self.half_m
            self._next_kind = "upwind"
        else:
            d = u
            behind, ahead = self.half_m, self.gamma_m
            self._next_kind = "across"
        start, end = self._pass(position, estimate, d, behind, ahead)
        if float(np.hypot(*(start - position))) >= self.gamma_m * (1.0 - 1e-9):
            self._pending_end = end
            return start
        self.passes += 1
        return end  # the UAV is at the pass's start already: fly the pass now

    def _pass(
        self, position: Vec, b: Vec, d: Vec, behind_m: float, ahead_m: float
    ) -> tuple[Vec, Vec]:
        """(start, end) of a pass through b along d (start behind b, end ahead of it).

        A pass across the wind may run either way (the start is its nearer end). The
        start must be at least γ from the UAV (a reposition leg): if it is not, the pass
        is lengthened behind b (up to 0.3 m more), then d is turned in 45° steps. If no
        such pass fits in the fence, the pass starts where the UAV is.
        """
        b = self.fence.clamp(b)
        symmetric = behind_m == ahead_m
        for turn in range(8):
            dd = rotate(d, (1 if turn % 2 else -1) * ((turn + 1) // 2) * math.pi / 4.0)
            ahead = min(ahead_m, self.fence.room_m(b, dd))
            room_behind = self.fence.room_m(b, -dd)
            for extra in np.arange(0.0, 0.301, 0.05):
                behind = min(behind_m + extra, room_behind)
                if ahead + behind < self.gamma_m:
                    continue
                start, end = b - dd * behind, b + dd * ahead
                if symmetric and np.hypot(*(end - position)) < np.hypot(*(start - position)):
                    start, end = end, start
                if float(np.hypot(*(start - position))) >= self.gamma_m:
                    return start, end
        end = self.fence.place(position, b - position, self.gamma_m, self.gamma_m)
        return position, end
