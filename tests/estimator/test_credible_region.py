"""Credible regions: smallest, nested, with the right bounding box."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

from companion.config import EstimatorConfig
from companion.estimator import LikelihoodMap, smallest_credible_region
from tests.estimator.flights import random_flight


def _brute_force_fewest_cells(p: np.ndarray, mass: float) -> int:
    flat = p.ravel()
    for k in range(1, flat.size + 1):
        if any(flat[list(c)].sum() >= mass for c in itertools.combinations(range(flat.size), k)):
            return k
    raise AssertionError("no subset reached the mass")


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("mass", [0.5, 0.9])
def test_region_is_the_smallest_set_holding_the_mass(seed: int, mass: float) -> None:
    rng = np.random.default_rng(seed)
    p = rng.dirichlet(np.full(9, 0.5)).reshape(3, 3)
    region = smallest_credible_region(p, mass, (0.0, 0.0), (0.1, 0.1))
    assert p[region.mask].sum() >= mass
    assert region.cells == int(region.mask.sum()) == _brute_force_fewest_cells(p, mass)


def test_regions_of_a_flown_map_are_nested() -> None:
    bounds = (0.0, 2.0, 0.0, 2.0)
    lmap = LikelihoodMap(EstimatorConfig(), bounds)
    for step in random_flight(120, bounds, np.random.default_rng(3), detect_share=0.2):
        lmap.update(*step)
    r50 = lmap.credible_region(0.5)
    r90 = lmap.credible_region(0.9)
    assert r50.cells <= r90.cells
    assert not np.any(r50.mask & ~r90.mask)  # 50% ⊂ 90%
    assert lmap.p[r90.mask].sum() >= 0.9


def test_bbox_bounds_the_cell_edges() -> None:
    p = np.zeros((4, 5))
    p[1, 2] = 0.6
    p[3, 4] = 0.4
    region = smallest_credible_region(p, 0.9, (10.0, 20.0), (0.5, 0.25))
    assert region.cells == 2
    assert region.bbox_m == (11.0, 12.5, 20.25, 21.0)
    one = smallest_credible_region(p, 0.5, (10.0, 20.0), (0.5, 0.25))
    assert one.cells == 1 and one.bbox_m == (11.0, 11.5, 20.25, 20.5)


def test_full_mass_takes_every_cell_despite_rounding() -> None:
    p = np.full((3, 7), 1.0 / 21.0)
    region = smallest_credible_region(p, 1.0, (0.0, 0.0), (1.0, 1.0))
    assert region.cells == 21


@pytest.mark.parametrize("mass", [0.0, -0.1, 1.5, float("nan")])
def test_mass_outside_zero_one_is_rejected(mass: float) -> None:
    with pytest.raises(ValueError):
        smallest_credible_region(np.full((2, 2), 0.25), mass, (0.0, 0.0), (1.0, 1.0))


def test_record_is_json_able() -> None:
    region = LikelihoodMap(EstimatorConfig(), (0.0, 1.0, 0.0, 1.0)).credible_region(0.5)
    rec = json.loads(json.dumps(region.to_record()))
    assert rec["cells"] == 50  # half of a uniform 10 × 10 map, not 51 from rounding
    assert rec["mass"] == 0.5
    x0, x1, y0, y1 = rec["bbox_m"]
    assert 0.0 <= x0 < x1 <= 1.0 and 0.0 <= y0 < y1 <= 1.0
