"""The approach: a fine zigzag up the plume once a high reading is found (our addition).

In highly variant wind (exp3: 45° direction std, 3 s correlation) the plume's core swings
across a wide cone and reads "very high" (``refine_reading``) only within a few
centimetres of the source, so ISA's long steps (γ to ``step_cap`` γ) pass the source
without ever reading high, and the passes over the estimate never start. Once a reading
of ``approach_reading`` ("high", between the plume and "very high") is seen, the UAV
instead zigzags upwind across the plume's axis, each leg a short step further upwind:

    leg i ends at   o_u + i δ  along u,   c ± H   across it        (u = −wind direction)

o_u is the upwind coordinate of the best reading when the approach starts, δ the pitch
(``approach_pitch_m``), H the half width (``approach_half_m``) and c the across-wind
coordinate of the best reading *now*, so the zigzag re-centres on the axis as it climbs.
Legs alternate sides (each one crosses the axis), so the axis is swept every δ and the
source, where the plume begins, is passed within δ/2 on some leg.

The approach ends when ``approach_clean_legs`` legs in a row read nothing (the zigzag is
upwind of the source: nothing is upwind of a source), after ``approach_max_legs`` legs,
or as soon as a very high reading starts the passes over the estimate (the Seeker checks
that first). It runs once per mission; afterwards ISA carries on. Every waypoint is at
least γ from the UAV and inside the geofence (2 H ≥ γ is required).

The Seeker starts it only in a swinging wind: when the wind's steadiness, |mean wind| /
mean wind speed over ``wind_tau_s`` (about exp(−σ²/2) for a direction std σ), is at most
``swing_steadiness`` (1: in any wind). In a steady or gusty wind (10° std: 0.98)
the plume's core holds still, ISA climbs it to a very high reading on its own, and the
zigzag only costs waypoints (exp1, seeds 0–99: 98% without it, 93% with it).
"""

from __future__ import annotations

import math

import numpy as np

from companion.planner.geofence import Geofence, Vec, rotate, unit


class UpwindZigzag:
    """Hands out the legs of one zigzag up the plume's axis."""

    def __init__(
        self,
        fence: Geofence,
        gamma_m: float,
        half_m: float,
        pitch_m: float,
        max_legs: int,
        clean_legs: int,
    ) -> None:
        if 2.0 * half_m < gamma_m:
            raise ValueError(
                f"approach_half_m must be at least gamma/2 ({gamma_m / 2:.3f} m), got {half_m}"
            )
        if pitch_m <= 0.0:
            raise ValueError(f"approach_pitch_m must be > 0, got {pitch_m}")
        self.fence = fence
        self.gamma_m = gamma_m
        self.half_m = half_m
        self.pitch_m = pitch_m
        self.max_legs = max_legs
        self.clean_legs = clean_legs
        self.legs = 0
        self.done = False
        self._clean_run = 0
        self._upwind: Vec | None = None
        self._along_m = 0.0

    def next_point(
        self, position: Vec, best_xy: Vec, upwind: Vec, last_leg_detected: bool
    ) -> Vec | None:
        """The end of the next leg, or None when the approach is over.

        ``best_xy`` is where the highest reading so far was taken, ``upwind`` points
        against the mean wind (fixed at the first call), ``last_leg_detected`` says
        whether the leg just flown had a detection (ignored at the first call).
        """
        if self.done:
            return None
        if self._upwind is None:
            self._upwind = unit(upwind)
            self._along_m = float(best_xy @ self._upwind)
        elif last_leg_detected:
            self._clean_run = 0
        else:
            self._clean_run += 1
        if self._clean_run >= self.clean_legs or self.legs >= self.max_legs:
            self.done = True
            return None
        u = self._upwind
        n = rotate(u, math.pi / 2.0)
        centre = float(best_xy @ n)
        side = 1.0 if float(position @ n) < centre else -1.0  # cross the axis every leg
        self._along_m += self.pitch_m
        self.legs += 1
        point = self.fence.clamp(u * self._along_m + n * (centre + side * self.half_m))
        if float(np.hypot(*(point - position))) < self.gamma_m:
            away = unit(point - position, fallback=u)
            point = self.fence.place(position, away, self.gamma_m, self.gamma_m)
        return point
