"""``surge-lmls``: find the plume from anywhere, climb it, and do not stop on a spike.

The paper's method assumes the first leg meets the plume and stops on absolute reading
levels. This planner assumes neither (issue "the seeker in the wild"). Its modes:

search   Nothing detected yet. Every plume from a source inside the arena leaves it
         through the arena's downwind edges, so the UAV sweeps the geofence's edges
         whose outward normal n has n · ŵ > ``sweep_min_cos`` (ŵ the measured mean wind
         direction), from the end nearer to it; then, still nothing, crosswind lines
         ``sweep_spacing_m`` further upwind each time, across the whole fence.
         A start inside the plume reads gas before the sensor's scale is learned,
         when nothing can be a detection yet: with ``start_recall_s``, those first
         readings are judged again against the level for that long once it is known,
         and those above it count as the first crossing (the surge sets off from them).
surge    After a detection: a leg ``surge_m`` upwind (−ŵ) from the last detection. A
         surge that met the plume again surges on from its last detection. From within
         ``end_agree_m`` of a plume end found already the leg is ``end_surge_m`` long,
         so that the casts after it sweep that end sooner. In a patchy
         plume, with ``surge_aim_rad``, the leg heads for the running estimate instead
         when that lies within ``surge_aim_rad`` of upwind and beyond ``surge_aim_min_m``.
cast     A surge without a detection: crosswind legs centred on the last detection,
         alternating sides, half widths ``cast_half_m`` · (1 + i · ``cast_growth``),
         each ``cast_drift_m`` further downwind (the plume was lost upwind of here).
         A detection ends the cast (surge).
reacquire  ``cast_max`` casts without one: the UAV flies back ``reacquire_back_m``
         downwind of the last plume end and climbs again; after ``reacquire_max`` such
         losses it takes the plume for a ghost (a passing puff) and searches on.
probe    ``end_count`` surges in a row that ended within ``end_agree_m`` of each other
         (``swing_end_count`` in a swinging wind, whose meanders fake plume ends, or two
         within ``swing_pair_agree_m``, where the source's own ends lie; with
         ``end_agreement = "mission"``, or ``"unsteady"`` in a swinging wind or a patchy
         plume, the newest end and any earlier ones of the mission, kept through returns
         to the search): the plume ends there. In a patchy plume
         (:attr:`SurgeLmls.intermittency`, the median relative jump between consecutive
         plume samples, above
         ``end_probe_jump``) the near field is a thin meandering thread that the passes
         below cross too rarely, and the estimate settled 5–20 cm downwind of the source
         (docs/benchmarks/seeker-wild.md). So the UAV first zigzags up the axis
         (``approach.py``'s zigzag, at most ``end_probe_legs`` legs) from
         ``end_probe_back_m`` downwind of the agreed end until two legs read nothing.
refine   The passes of ``refine.py`` settle the estimate there, centred on the plume's
         upwind end (``plume_end.py``), and end the mission, unless they found a ghost's
         ends (:meth:`SurgeLmls._ghost`): then the search goes on.

A plume met within ``inflow_edge_m`` of the fence's upwind edge came in from outside
the arena (another source upwind of it): it is not followed. In a swinging wind the band
is ``swing_inflow_edge_m`` (shipped: 0, no band): the mean wind lags the wind that carried
the gas there, and a source beside the fence sends its plume to the fence.

Detections come from :class:`~companion.estimator.reading_scale.ReadingScale` (the
sensor's floor and noise learned in flight), so the planner makes the same decisions
for any linear scale of the sensor. A detection in search, cast or reacquire abandons
the current waypoint (``observe`` returns True), so a long sweep leg does not fly on
past the plume. The LMLS maps take these detections as the paper's do; the estimate is
the paper's (the three best readings' centroid, once a detection was made), moved to the
plume's upwind end (``surge_estimate = "plume-end"``) and, in a patchy plume, pulled onto
the strong readings' recent-wind lines (``"wind-lines"``, ``wind_lines.py``).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Literal

import numpy as np

from companion.config import PlannerConfig
from companion.estimator import SourceEstimate
from companion.estimator.wind_lines import WindLines
from companion.planner.approach import UpwindZigzag
from companion.planner.geofence import Geofence, Vec, rotate, unit
from companion.planner.variants import (
    ScaleFree,
    agreeing_count,
    ends_near_newest,
    scale_free_estimate,
    swinging,
)
from companion.samples import Sample

if TYPE_CHECKING:
    from companion.seeker import Seeker

Mode = Literal["search", "surge", "cast", "reacquire", "probe", "refine"]


def downwind_edges(fence: Geofence, wind_dir: Vec, min_cos: float) -> list[Vec]:
    """The fence's downwind boundary as a polyline (2 or 3 points, arena frame).

    The edges whose outward normal n has n · wind_dir > min_cos; two such edges meet at
    the fence's most downwind corner, which is then the polyline's middle point.
    """
    x0, x1, y0, y1 = fence.x_min_m, fence.x_max_m, fence.y_min_m, fence.y_max_m
    wx, wy = float(wind_dir[0]), float(wind_dir[1])
    vertical = None  # the x = const edge facing the wind, if any
    if wx > min_cos:
        vertical = x1
    elif wx < -min_cos:
        vertical = x0
    horizontal = None
    if wy > min_cos:
        horizontal = y1
    elif wy < -min_cos:
        horizontal = y0
    if vertical is not None and horizontal is not None:
        far_y = y0 if horizontal == y1 else y1
        far_x = x0 if vertical == x1 else x1
        return [np.array([vertical, far_y]), np.array([vertical, horizontal]),
                np.array([far_x, horizontal])]  # fmt: skip
    if vertical is not None:
        return [np.array([vertical, y0]), np.array([vertical, y1])]
    if horizontal is not None:
        return [np.array([x0, horizontal]), np.array([x1, horizontal])]
    # no wind measured: the whole fence (a rare, calm start)
    return [np.array([x0, y0]), np.array([x1, y0]), np.array([x1, y1]), np.array([x0, y1])]


def crosswind_line(fence: Geofence, point: Vec, wind_dir: Vec) -> tuple[Vec, Vec] | None:
    """The chord of the fence through ``point`` perpendicular to wind_dir, or None."""
    d = rotate(unit(wind_dir), math.pi / 2.0)
    lo, hi = -math.inf, math.inf
    for axis, a, b in ((0, fence.x_min_m, fence.x_max_m), (1, fence.y_min_m, fence.y_max_m)):
        if abs(d[axis]) < 1e-12:
            if not a <= point[axis] <= b:
                return None
            continue
        t0, t1 = (a - point[axis]) / d[axis], (b - point[axis]) / d[axis]
        lo, hi = max(lo, min(t0, t1)), min(hi, max(t0, t1))
    if hi - lo < 1e-6:
        return None
    return point + lo * d, point + hi * d


def _nearer_end_first(path: list[Vec], p: Vec) -> list[Vec]:
    """The polyline flown from whichever of its ends is nearer to p."""
    if float(np.hypot(*(path[-1] - p))) < float(np.hypot(*(path[0] - p))):
        return path[::-1]
    return path


class SurgeLmls(ScaleFree):
    """The ``surge-lmls`` planner variant (module docstring)."""

    name = "surge-lmls"
    uses_survey = False

    def __init__(self, pc: PlannerConfig) -> None:
        super().__init__(pc)
        self.mode: Mode = "search"
        self._sweep: list[Vec] = []
        self._sweep_rounds = 0
        self._line_offset_m = 0.0
        self._last_hit: Vec | None = None
        self._leg_hits: list[tuple[float, float, float]] = []  # (reading, x, y) this leg
        self._since_hit = 0  # samples since the leg's last detection
        self._surge_from: Vec | None = None  # where the surge in flight started
        self._cast_i = 0
        self._cast_centre: Vec | None = None
        self._ends: list[Vec] = []
        self._lost_n = 0  # times the casts lost the plume since the last search
        self._probe: UpwindZigzag | None = None
        self._prev_reading, self._prev_detection = 0.0, False
        self._passes = (0, 0, 0)  # since the passes began: (legs, legs that met gas, detections)
        self._early: list[tuple[float, float, float]] = []  # (reading, x, y) before the level
        self._level_since_s: float | None = None  # when the level was first known
        self._jumps: list[float] = []  # |r_t - r_t-1| / max of two plume samples in a row
        self._median_jump = (0, 0.0)  # (len(_jumps), their median) when last asked
        self._lines = (
            WindLines(pc.lines_window_s, pc.lines_fraction)
            if pc.surge_estimate == "wind-lines"
            else None
        )

    # ------------------------------------------------------------------ input
    def observe(self, sample: Sample, detection: bool) -> bool:
        """Learn the scale; remember detections. True: abandon the current waypoint.

        In search, cast and reacquire a crossing of the plume ends the leg: some
        detections, then ``exit_samples`` samples in a row without one (the UAV is out
        of the plume on its far side, so the crossing's centre is known).
        """
        unscaled = self.scale.level is None  # nothing could be a detection yet
        self.learn(sample)
        if unscaled and self._pc.start_recall_s > 0.0:
            self._early.append((sample.reading, sample.x_m, sample.y_m))
        if self._lines is not None:
            self._lines.add(
                sample.t_s, sample.x_m, sample.y_m, sample.reading,
                sample.wind_u_mps, sample.wind_v_mps,
            )  # fmt: skip
        if detection and self._prev_detection:  # two plume samples in a row: how alike?
            a, b = sample.reading, self._prev_reading
            self._jumps.append(abs(a - b) / max(a, b))
        self._prev_reading, self._prev_detection = sample.reading, detection
        if detection:
            self._last_hit = np.array([sample.x_m, sample.y_m])
            self._leg_hits.append((sample.reading, sample.x_m, sample.y_m))
            self._since_hit = 0
            self._early = []
            return False
        self._since_hit += 1
        crossed = bool(self._leg_hits) and self._since_hit == self._pc.exit_samples
        if crossed and self.mode in ("search", "cast", "reacquire"):
            return True
        return self._recall(sample)

    def _recall(self, sample: Sample) -> bool:
        """The readings taken before the level was known (``_early``) that lie above it,
        within ``start_recall_s`` of its first being known and while still searching:
        they become this leg's hits, a crossing found late. True: abandon the waypoint
        (the surge sets off from them). A detection has emptied ``_early`` already
        (:meth:`observe`). The level falls as the first clean air comes in; a later, lower
        level would let old noise through, hence the time limit (seeker-wild.md, step 35)."""
        if not self._early or self.scale.level is None:
            return False
        if self._level_since_s is None:
            self._level_since_s = sample.t_s
        late = sample.t_s - self._level_since_s > self._pc.start_recall_s
        if late or self.mode != "search":
            self._early = []
            return False
        level = self.scale.level
        hits = [h for h in self._early if h[0] > level]
        if not hits:
            return False
        self._early, self._leg_hits = [], hits
        self._last_hit = np.array(hits[-1][1:])
        return True

    # ----------------------------------------------------------------- output
    def next_point(self, seeker: Seeker, p: Vec, leg_mean: float) -> Vec | None:
        hits, self._leg_hits = self._leg_hits, []
        if self.mode == "probe":
            point = self._probe_point(seeker, p, bool(hits))
            if point is not None:
                return point
            self._enter_refine()
        if self.mode == "refine":
            legs, met, detections = self._passes
            self._passes = (legs + 1, met + bool(hits), detections + len(hits))
            return self._refine(seeker, p)
        if hits:
            origin = self._surge_origin(seeker, hits)
            u = unit(seeker.upwind())
            if not self._inflow(seeker, origin, u):
                self.mode, self._surge_from = "surge", origin
                length_m = self._surge_length(origin)
                return self._go(seeker, p, origin + length_m * self._surge_dir(seeker, origin, u))
            # Gas at the fence's upwind edge came in from outside the arena (a source
            # there, not the one sought): ignore it and go on searching.
            return self._search_again(seeker, p)
        if self.mode == "search":
            return self._search(seeker, p)
        if self.mode == "surge":  # the surge met nothing: the plume ends near its start
            end = self._surge_from if self._surge_from is not None else p
            self._ends.append(end.copy())
            agreeing = self._agreeing_ends(seeker)
            if agreeing:
                return self._start_probe(seeker, p, np.mean(agreeing, axis=0))
            self.mode, self._cast_i, self._cast_centre = "cast", 0, p.copy()
        if self.mode == "reacquire":  # back downwind, nothing there yet: cast here
            self.mode, self._cast_i, self._cast_centre = "cast", 0, p.copy()
        if self._cast_i < self._pc.cast_max:
            return self._cast(seeker, p)
        return self._lost(seeker, p)

    def _inflow(self, seeker: Seeker, origin: Vec, u: Vec) -> bool:
        """Gas met at ``origin`` came in from outside the arena: it lies within
        ``inflow_edge_m`` of the fence upwind (``u``), or in a swinging wind (steadiness
        <= ``swing_steadiness``) within ``swing_inflow_edge_m`` when that is set. There
        the mean wind lags the wind that carried the gas by tens of degrees, and a source
        0.15 m from the fence sends its plume to hits the rule took for gas from outside
        (seeker-wild.md, steps 39 and 42)."""
        pc = self._pc
        edge = pc.inflow_edge_m
        if pc.swing_inflow_edge_m is not None and swinging(seeker, pc):
            edge = pc.swing_inflow_edge_m
        return seeker.fence.room_m(seeker.fence.clamp(origin), u) < edge

    def _surge_origin(self, seeker: Seeker, hits: list[tuple[float, float, float]]) -> Vec:
        """Where a surge starts: after a surge, its most upwind detection; after a
        crossing, the detections' centroid weighted by reading above the floor (the
        plume's axis on that crossing)."""
        xy = np.array([(x, y) for _, x, y in hits])
        if self.mode == "surge":
            return np.asarray(xy[int(np.argmax(xy @ unit(seeker.upwind())))], dtype=np.float64)
        floor = self.scale.floor if self.scale.floor is not None else 0.0
        w = np.array([r - floor for r, _, _ in hits])
        w = np.maximum(w, 1e-12)
        return np.asarray(w @ xy / w.sum(), dtype=np.float64)

    def _surge_length(self, origin: Vec) -> float:
        """How far a surge from ``origin`` goes: ``surge_m``, or ``end_surge_m`` when a
        plume end found already lies within ``end_agree_m`` (seeker-wild.md, step 49).
        Such a surge checks that end. When it meets nothing, the casts start nearer it:
        they drift ``cast_drift_m`` downwind per leg from where the surge stopped, so after
        a 0.4 m surge only the fourth leg crossed the end again. At the source that took
        15–20 s per end, and a swinging wind asks for three ends."""
        pc = self._pc
        if pc.end_surge_m is None:
            return pc.surge_m
        near = any(float(np.hypot(*(e - origin))) <= pc.end_agree_m for e in self._ends)
        return pc.end_surge_m if near else pc.surge_m

    def _surge_dir(self, seeker: Seeker, origin: Vec, u: Vec) -> Vec:
        """Where a surge from ``origin`` heads: upwind (``u``), or with ``surge_aim_rad`` in
        a patchy plume towards the running estimate when that lies farther than
        ``surge_aim_min_m`` and within ``surge_aim_rad`` of upwind (seeker-wild.md, step 34)."""
        pc = self._pc
        if pc.surge_aim_rad <= 0.0 or not self.patchy:
            return u
        est = self.estimate(seeker)
        if est.method != "readings":
            return u
        d = np.array([est.x_m, est.y_m]) - origin
        dist = float(np.hypot(*d))
        if dist <= pc.surge_aim_min_m or float(d @ u) < dist * math.cos(pc.surge_aim_rad):
            return u
        return np.asarray(d / dist, dtype=np.float64)

    def _agreeing_ends(self, seeker: Seeker) -> list[Vec]:
        """The plume ends that agree, or none: ``end_count`` of them (``swing_end_count``
        in a swinging wind, steadiness <= ``swing_steadiness``) within ``end_agree_m`` of
        the newest; any of the mission's when :meth:`_keeps_ends`, else the last ones in
        a row. In a swinging wind, with ``swing_pair_agree_m``, also two ends that close.

        The source's own ends lie tightly together: the surge that loses the plume at its
        tip set off from the most upwind detection. Ends lost in a meander or a puff gap
        scatter. On tuning seeds 8575–8629 (four swinging-wind cells, 558 ends) the 250
        ends within 0.15 m of the source lay a median 3 cm across the wind from it, the
        other 308 a median 24 cm (0.52 m from it). Among ends scattered that widely, two
        within 8 cm of each other are of the same order of rarity as three within 25 cm
        (about (0.08/0.5)² against (0.25/0.5)⁴), and they come a whole cast cycle sooner.
        config/qball.toml leaves it off: with 0.08 m, 1000 tuning missions in a swinging
        wind found 5 fewer for 4–5 s (seeker-wild.md, step 51)."""
        pc = self._pc
        count = agreeing_count(seeker, pc)
        pool = self._ends if self._keeps_ends(seeker) else self._ends[-count:]
        agreeing = ends_near_newest(pool, count, pc.end_agree_m)
        if agreeing or pc.swing_pair_agree_m is None or not swinging(seeker, pc):
            return agreeing
        return ends_near_newest(pool, 2, pc.swing_pair_agree_m)

    def _gamma(self) -> float:
        return self._pc.gamma_m

    def _go(self, seeker: Seeker, p: Vec, target: Vec) -> Vec:
        """A waypoint towards target, inside the fence, at least γ away (geofence.place)."""
        target = seeker.fence.clamp(target)
        d = target - p
        return seeker.fence.place(
            p, unit(d, fallback=seeker.upwind()), float(np.hypot(*d)), self._gamma()
        )

    def _cast(self, seeker: Seeker, p: Vec) -> Vec:
        pc = self._pc
        centre = self._cast_centre if self._cast_centre is not None else p
        u = unit(seeker.upwind())
        across = rotate(u, math.pi / 2.0)
        i = self._cast_i
        self._cast_i += 1
        side = 1.0 if i % 2 == 0 else -1.0
        half = pc.cast_half_m * (1.0 + i * pc.cast_growth)
        target = centre + side * half * across - (i + 1) * pc.cast_drift_m * u
        return self._go(seeker, p, target)

    def _lost(self, seeker: Seeker, p: Vec) -> Vec | None:
        """The casts found nothing: climb again from downwind of the last plume end."""
        end = self._ends[-1] if self._ends else self._last_hit
        self._lost_n += 1
        if self._lost_n > self._pc.reacquire_max:  # a ghost: back to the search
            return self._search_again(seeker, p)
        self.mode = "reacquire"
        base = p if end is None else end
        return self._go(seeker, p, base - self._pc.reacquire_back_m * unit(seeker.upwind()))

    def _search_again(self, seeker: Seeker, p: Vec) -> Vec:
        """The plume followed was lost or came from outside: search on. Its ends are
        forgotten unless :meth:`_keeps_ends`: then they are kept for the next plume's ends
        to agree with (a plume lost in a swinging wind is often the source's; ends that
        the passes found to be a ghost's are dropped in :meth:`_refine`)."""
        self.mode, self._lost_n = "search", 0
        if not self._keeps_ends(seeker):
            self._ends = []
        return self._search(seeker, p)

    def _keeps_ends(self, seeker: Seeker) -> bool:
        """Whether the mission's ends all count (``end_agreement``): always with
        ``"mission"``; with ``"unsteady"`` in a swinging wind or a patchy plume, whose
        surges end in meanders and puff gaps. In a smooth plume and a steady wind two ends
        agree, and one new end beside an end kept from a plume let go (often a
        distractor's) stopped missions in the wrong place (seeker-wild.md, evaluation 5)."""
        rule = self._pc.end_agreement
        if rule != "unsteady":
            return rule == "mission"
        return swinging(seeker, self._pc) or self.patchy

    def _search(self, seeker: Seeker, p: Vec) -> Vec:
        pc = self._pc
        fence = seeker.fence
        wind_dir = unit(-seeker.upwind())
        while True:
            while self._sweep:
                target = self._sweep.pop(0)
                if float(np.hypot(*(target - p))) >= self._gamma() * 0.5:
                    return self._go(seeker, p, target)
            if self._sweep_rounds < pc.sweep_rounds:  # the downwind edges, nearer end first
                self._sweep_rounds += 1
                self._sweep = _nearer_end_first(
                    downwind_edges(fence, wind_dir, pc.sweep_min_cos), p
                )
                continue
            # crosswind lines further and further upwind of the most downwind fence corner
            corners = [np.array([x, y]) for x in (fence.x_min_m, fence.x_max_m)
                       for y in (fence.y_min_m, fence.y_max_m)]  # fmt: skip
            far = max(corners, key=lambda c: float(c @ wind_dir))
            self._line_offset_m += pc.sweep_spacing_m
            span = max(float((far - c) @ wind_dir) for c in corners)
            if self._line_offset_m > span:
                self._line_offset_m = pc.sweep_spacing_m  # start over from downwind
            line = crosswind_line(fence, far - self._line_offset_m * wind_dir, wind_dir)
            if line is not None:
                self._sweep = _nearer_end_first(list(line), p)

    @property
    def intermittency(self) -> float:
        """The median relative jump between two plume samples in a row (0: none yet)."""
        n = len(self._jumps)
        if n != self._median_jump[0]:
            self._median_jump = (n, float(np.median(self._jumps)))
        return self._median_jump[1]

    @property
    def patchy(self) -> bool:
        """The plume is patchy: :attr:`intermittency` above ``end_probe_jump``."""
        return self.intermittency > self._pc.end_probe_jump

    def estimate(self, seeker: Seeker) -> SourceEstimate:
        """:func:`scale_free_estimate`; with ``surge_estimate = "wind-lines"`` pulled onto
        the strong readings' wind lines once the plume is patchy (``end_probe_jump``): in
        a smooth plume the best readings lie on the source's axis already."""
        lines = self._lines if self.patchy else None
        return scale_free_estimate(seeker, self.scale, self._strong, self._pc, lines)

    def _start_probe(self, seeker: Seeker, p: Vec, end: Vec) -> Vec | None:
        """The plume ends at ``end``: the first leg of the zigzag up the axis from
        ``end_probe_back_m`` downwind of it (if ``end_probe_legs``), else the passes."""
        pc = self._pc
        if pc.end_probe_legs == 0 or not self.patchy:
            self._enter_refine()
            return self._refine(seeker, p)
        self.mode = "probe"
        self._probe = UpwindZigzag(
            seeker.fence, pc.gamma_m, pc.approach_half_m, pc.approach_pitch_m,
            pc.end_probe_legs, pc.approach_clean_legs,
        )  # fmt: skip
        u = unit(seeker.upwind())
        return self._probe.next_point(p, end - pc.end_probe_back_m * u, u, False)

    def _probe_point(self, seeker: Seeker, p: Vec, leg_detected: bool) -> Vec | None:
        """The next leg of the zigzag up the axis (approach.py), or None when it is over."""
        assert self._probe is not None
        centre = np.array(seeker.tracker.centroid())
        return self._probe.next_point(p, centre, unit(seeker.upwind()), leg_detected)

    def _enter_refine(self) -> None:
        self.mode, self.refiner, self._passes = "refine", None, (0, 0, 0)

    def _refine(self, seeker: Seeker, p: Vec) -> Vec | None:
        """The next pass; None: the mission ends, unless :meth:`_ghost`: back to the
        search."""
        point = self.refine(seeker, p)
        if point is None and self._ghost():
            self._ends = []  # a ghost's: forgotten whatever ``end_agreement`` keeps
            return self._search_again(seeker, p)
        return point

    def _ghost(self) -> bool:
        """The passes found a ghost's ends (a distractor's passing puffs), not a plume's:
        they met gas fewer than ``refine_confirm_hits`` times, or, in a smooth plume
        (not :attr:`patchy`), on fewer than ``refine_confirm_legs`` of their legs. A
        smooth plume's end is met on most passes over it (on tuning seeds 7050–7149 a
        found source's passes met it on at least half of their legs in 1258 of 1260
        missions, on three in four in 95 %); a puff passing through is met on one or
        two legs, and then is gone (seeker-wild.md, step 32)."""
        pc = self._pc
        legs, met, detections = self._passes
        if detections < pc.refine_confirm_hits:
            return True
        return not self.patchy and met < pc.refine_confirm_legs * legs
