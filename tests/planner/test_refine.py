"""The passes over the estimate after a very high reading (planner/refine.py)."""

from __future__ import annotations

import math

import numpy as np

from companion.planner.geofence import Geofence
from companion.planner.refine import CrossingRefiner

FENCE = Geofence.from_arena((0.0, 2.0, 0.0, 2.0), margin_m=0.05, gamma_m=0.3)
UPWIND = np.array([1.0, 0.0])  # wind blows towards -x


def _distance_to_segment(q: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    t = float(np.clip(np.dot(q - a, ab) / np.dot(ab, ab), 0.0, 1.0))
    return float(np.linalg.norm(q - (a + t * ab)))


def _refiner(max_passes: int = 10) -> CrossingRefiner:
    return CrossingRefiner(FENCE, 0.3, 0.22, max_passes, settle_m=0.01, collapse=0.15)


def test_every_pass_crosses_the_estimate_and_alternates_across_and_upwind() -> None:
    ref = _refiner()
    b = np.array([1.0, 1.0])
    p = np.array([0.6, 1.0])
    kinds = []
    for i in range(4):
        b = np.array([1.0 + 0.03 * i, 1.0])  # the estimate keeps moving: no settling
        start = ref.next_point(p, b, UPWIND, tail_ratio=0.0)
        assert start is not None and math.hypot(*(start - p)) >= 0.3 - 1e-9
        end = ref.next_point(start, b, UPWIND, tail_ratio=0.0)
        assert end is not None and math.hypot(*(end - start)) >= 0.3 - 1e-9
        assert _distance_to_segment(b, start, end) < 1e-9
        d = (end - start) / np.linalg.norm(end - start)
        kinds.append("upwind" if abs(d[0]) > 0.9 else "across")
        p = end
    assert kinds == ["across", "upwind", "across", "upwind"]


def test_refinement_stops_once_a_pair_of_passes_leaves_the_estimate_still() -> None:
    ref = _refiner()
    b = np.array([1.0, 1.0])
    p = np.array([0.6, 1.0])
    waypoints = 0
    while (q := ref.next_point(p, b, UPWIND, tail_ratio=0.0)) is not None:
        p = q
        waypoints += 1
        assert waypoints < 50
    assert ref.settled and ref.passes == 2  # one across and one upwind pass


def test_refinement_surges_upwind_while_the_plume_goes_on() -> None:
    ref = _refiner()
    b = np.array([0.5, 1.0])
    p = np.array([0.2, 1.0])
    # across pass (reposition + pass), then the upwind pass (reposition + pass)
    for _ in range(4):
        q = ref.next_point(p, b, UPWIND, tail_ratio=0.0)
        assert q is not None
        p = q
    surge = ref.next_point(p, b, UPWIND, tail_ratio=0.9)  # still in the plume
    assert surge is not None
    np.testing.assert_allclose(surge - p, [0.3, 0.0], atol=1e-9)


def test_refinement_never_flies_more_than_its_passes() -> None:
    ref = _refiner(max_passes=3)
    p = np.array([0.6, 1.0])
    rng = np.random.default_rng(0)
    count = 0
    while (q := ref.next_point(p, rng.uniform(0.4, 1.6, 2), UPWIND, 0.0)) is not None:
        assert FENCE.contains(float(q[0]), float(q[1]))
        assert math.hypot(*(q - p)) >= 0.3 - 1e-9
        p = q
        count += 1
    assert ref.passes <= 3 and count <= 6
