"""Which LMLS snapshots the picture shows, and how deep its colour scale reaches."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from companion.report.log_data import FlightData, MapSnapshot

N_SNAPSHOTS = 6
MIN_DECADES = 2  # the map colour scale spans at least 1e-2 .. 1 of the peak
MAX_DECADES = 12  # and at most 1e-12 .. 1


def snapshot_indices(flight: FlightData, n: int = N_SNAPSHOTS) -> list[int]:
    """Indices into ``flight.maps`` of up to ``n`` snapshots spread evenly in time.

    The targets are ``t0 + (t1 - t0) · i / n`` for i = 1..n over the SURVEY–SEEK window
    (so the last is the end of the search and the first is not the uniform prior);
    each takes the nearest snapshot in the window not already taken.
    """
    if not flight.maps:
        return []
    t0, t1 = flight.search_window_s()
    times = np.array([m.t_s for m in flight.maps])
    inside = np.nonzero((times >= t0 - 1e-9) & (times <= t1 + 1e-9))[0]
    if inside.size == 0:
        inside = np.arange(times.size)
    if inside.size <= n:
        return [int(i) for i in inside]
    targets = t0 + (t1 - t0) * np.arange(1, n + 1) / n
    chosen: list[int] = []
    free = list(inside)
    for target in targets:
        best = min(free, key=lambda i: (abs(times[i] - target), -i))
        chosen.append(int(best))
        free.remove(best)
    return sorted(chosen)


def relative_map(p: np.ndarray) -> np.ndarray:
    """``p / max p`` (all zeros stays zeros)."""
    peak = float(p.max())
    return p / peak if peak > 0 else np.zeros_like(p)


def colour_decades(snaps: Sequence[MapSnapshot]) -> int:
    """How many decades below the peak the map colours span, from the data.

    A posterior after many updates spans hundreds of decades, a smooth early one two:
    the scale reaches the lower quartile of the cells' ``log10(p / max p)`` over the
    panels shown, kept between ``MIN_DECADES`` and ``MAX_DECADES``.
    """
    logs = []
    for snap in snaps:
        rel = relative_map(snap.p)
        logs.append(np.log10(rel[rel > 0]))
    values = np.concatenate(logs) if logs else np.zeros(0)
    if values.size == 0:
        return MIN_DECADES
    depth = -float(np.quantile(values, 0.25))
    return int(np.clip(math.ceil(depth), MIN_DECADES, MAX_DECADES))
