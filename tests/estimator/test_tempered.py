"""Tempered posteriors for calibrated credible regions (credible_region.tempered)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from companion.config import EstimatorConfig
from companion.estimator import LikelihoodMap, tempered


def _flown_map() -> LikelihoodMap:
    lmap = LikelihoodMap(EstimatorConfig(false_alarm=1e-4), (0.0, 2.0, 0.0, 2.0))
    rng = np.random.default_rng(4)
    for k in range(60):
        x, y = 1.0 + 0.3 * math.cos(k / 5), 1.0 + 0.3 * math.sin(k / 5)
        lmap.update(0.5 * k, x, y, -0.05, 0.0, bool(rng.uniform() < 0.4))
    return lmap


def test_kappa_one_gives_the_map_itself_and_any_kappa_sums_to_one() -> None:
    lmap = _flown_map()
    np.testing.assert_allclose(tempered(lmap.log_p, 1.0), lmap.p, rtol=1e-9, atol=1e-15)
    for kappa in (0.5, 0.1, 0.01):
        assert tempered(lmap.log_p, kappa).sum() == pytest.approx(1.0)


def test_tempering_keeps_the_order_of_the_cells_and_flattens_the_map() -> None:
    lmap = _flown_map()
    q = tempered(lmap.log_p, 0.1)
    assert np.array_equal(np.argsort(q, axis=None, kind="stable"),
                          np.argsort(lmap.p, axis=None, kind="stable"))  # fmt: skip
    assert q.max() < lmap.p.max()  # less mass on the most probable cell
    assert np.count_nonzero(q > 1e-6) > np.count_nonzero(lmap.p > 1e-6)


def test_tempered_regions_are_larger_and_hold_the_untempered_ones() -> None:
    lmap = _flown_map()
    sharp, soft = lmap.credible_region(0.9), lmap.credible_region(0.9, kappa=0.05)
    assert soft.cells > sharp.cells
    assert np.all(soft.mask[sharp.mask])  # same order: the sharp region is inside


@pytest.mark.parametrize("kappa", [0.0, -0.1, 1.5, math.nan])
def test_a_kappa_outside_zero_to_one_is_refused(kappa: float) -> None:
    with pytest.raises(ValueError, match="kappa"):
        tempered(np.zeros((2, 2)), kappa)
