"""``surge-cast``: the moth's strategy, surge upwind on a hit, cast crosswind when lost.

The classic anemotactic strategy of flying moths (Kennedy & Marsh 1974; as robots fly
it, e.g. MAPIRlab's GasSourceLocalization "SurgeCast"), in its textbook form: none of
``surge-lmls``'s additions (no downwind-edge sweep, no downwind drift of the casts, no
re-acquisition, no ghost or inflow rules). With ŵ the measured mean wind direction
(``seeker.upwind()`` = −ŵ) and ĉ = ŵ turned by 90°:

search  nothing detected (or the plume lost for good): crosswind lines across the fence,
        r_k = r_0 − k s ŵ (s = ``sweep_spacing_m``), each flown end to end from the end
        nearer the UAV, upwind from where the search began, from the downwind edge
        again past the upwind one.
surge   a hit: fly r_hit − ``surge_m`` ŵ, from the hit (a hit in search or cast
        abandons the waypoint: the moth turns upwind at once), or from the most upwind
        hit of a surge that met the plume again.
cast    a surge without a hit: crosswind legs about the last hit r_h,
        r_h + (−1)^i a_i ĉ,  a_i = ``cast_half_m`` (1 + i ``cast_growth``), i < ``cast_max``;
        then search.
stop    ``end_count`` surges in a row that ended within ``end_agree_m`` of each other
        (``swing_end_count`` in a swinging wind) mark the plume's end, where the source
        is: the crossing passes of ``refine.py`` settle the estimate and end the mission,
        as ``surge-lmls``'s do.

Detections are scale-free (``ReadingScale``), the budget is ``surge_waypoint_budget``
and the estimate ``variants.scale_free_estimate``, as for the other scale-free planners.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Literal

import numpy as np

from companion.config import PlannerConfig
from companion.planner.geofence import Vec, rotate, unit
from companion.planner.surge_lmls import crosswind_line
from companion.planner.variants import ScaleFree, agreeing_count, ends_agree
from companion.samples import Sample

if TYPE_CHECKING:
    from companion.seeker import Seeker

Mode = Literal["search", "surge", "cast", "refine"]


class SurgeCast(ScaleFree):
    """The ``surge-cast`` planner variant (module docstring)."""

    name = "surge-cast"
    uses_survey = False

    def __init__(self, pc: PlannerConfig) -> None:
        super().__init__(pc)
        self.mode: Mode = "search"
        self._hits: list[Vec] = []  # this leg's detections
        self._last_hit: Vec | None = None
        self._surge_from: Vec | None = None
        self._cast_i = 0
        self._ends: list[Vec] = []
        self._line: list[Vec] = []  # the search line's points still to fly
        self._line_origin: Vec | None = None
        self._line_k = 0

    def observe(self, sample: Sample, detection: bool) -> bool:
        self.learn(sample)
        if not detection:
            return False
        hit = np.array([sample.x_m, sample.y_m])
        self._last_hit = hit
        self._hits.append(hit)
        return self.mode in ("search", "cast")

    def next_point(self, seeker: Seeker, p: Vec, leg_mean: float) -> Vec | None:
        pc = self._pc
        hits, self._hits = self._hits, []
        if self.mode == "refine":
            return self.refine(seeker, p)
        u = unit(seeker.upwind())
        if hits:
            origin = max(hits, key=lambda h: float(h @ u)) if self.mode == "surge" else hits[-1]
            self.mode, self._surge_from, self._line = "surge", origin, []
            return self._go(seeker, p, origin + pc.surge_m * u)
        if self.mode == "surge":
            self._ends.append((self._surge_from if self._surge_from is not None else p).copy())
            if ends_agree(self._ends, agreeing_count(seeker, pc), pc.end_agree_m):
                self.mode = "refine"
                return self.refine(seeker, p)
            self.mode, self._cast_i = "cast", 0
        if self.mode == "cast":
            if self._cast_i < pc.cast_max:
                return self._cast(seeker, p, u)
            self.mode, self._ends, self._line_origin = "search", [], None
        return self._search(seeker, p, u)

    def _go(self, seeker: Seeker, p: Vec, target: Vec) -> Vec:
        """A waypoint towards target, inside the fence, at least γ away (geofence.place)."""
        d = seeker.fence.clamp(target) - p
        length = float(np.hypot(*d))
        return seeker.fence.place(p, unit(d, fallback=seeker.upwind()), length, self._pc.gamma_m)

    def _cast(self, seeker: Seeker, p: Vec, u: Vec) -> Vec:
        pc = self._pc
        centre = self._last_hit if self._last_hit is not None else p
        i = self._cast_i
        self._cast_i += 1
        side = 1.0 if i % 2 == 0 else -1.0
        half = pc.cast_half_m * (1.0 + i * pc.cast_growth)
        return self._go(seeker, p, centre + side * half * rotate(u, math.pi / 2.0))

    def _search(self, seeker: Seeker, p: Vec, u: Vec) -> Vec:
        fence = seeker.fence
        if self._line_origin is None:
            self._line_origin, self._line_k = fence.clamp(p), 0
        for _ in range(1000):  # lines until one lies in the fence (a few at most)
            while self._line:
                target = self._line.pop(0)
                if float(np.hypot(*(target - p))) >= 0.5 * self._pc.gamma_m:
                    return self._go(seeker, p, target)
            point = self._line_origin + self._line_k * self._pc.sweep_spacing_m * u
            self._line_k += 1
            if not fence.contains(*point):  # past the upwind edge: from downwind again
                self._line_origin = self._downwind_start(seeker, u)
                self._line_k = 0
                continue
            line = crosswind_line(fence, point, -u)
            if line is not None:
                a, b = line
                near_b = float(np.hypot(*(b - p))) < float(np.hypot(*(a - p)))
                self._line = [b, a] if near_b else [a, b]
        return self._go(seeker, p, p + self._pc.gamma_m * u)

    @staticmethod
    def _downwind_start(seeker: Seeker, u: Vec) -> Vec:
        """The fence corner farthest downwind (a first line through it)."""
        f = seeker.fence
        corners = [np.array([x, y]) for x in (f.x_min_m, f.x_max_m) for y in (f.y_min_m, f.y_max_m)]
        return min(corners, key=lambda c: float(c @ u))
