"""Credible regions recomputed from a map: checked against a slow, obviously right loop."""

from __future__ import annotations

import numpy as np
import pytest

from companion.report.credible import credible_mask, mask_outline


def slow_credible_mask(p: np.ndarray, mass: float) -> np.ndarray:
    """Add the most probable cell left until the set holds the mass."""
    flat = p.ravel() / p.sum()
    mask = np.zeros(flat.size, dtype=bool)
    held = 0.0
    for index in sorted(range(flat.size), key=lambda i: (-flat[i], i)):
        if held >= mass - 1e-12:
            break
        mask[index] = True
        held += flat[index]
    return mask.reshape(p.shape)


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("mass", [0.5, 0.9])
def test_credible_mask_matches_the_slow_loop_on_random_maps(seed: int, mass: float) -> None:
    rng = np.random.default_rng(seed)
    p = rng.gamma(0.3, size=(rng.integers(3, 25), rng.integers(3, 25)))
    assert np.array_equal(credible_mask(p, mass), slow_credible_mask(p, mass))


def test_credible_mask_is_the_smallest_set_holding_the_mass() -> None:
    rng = np.random.default_rng(42)
    p = rng.random((20, 20)) ** 4
    p /= p.sum()
    mask = credible_mask(p, 0.9)
    assert p[mask].sum() >= 0.9
    assert p[mask].sum() - p[mask].min() < 0.9  # dropping any one cell falls short
    assert p[mask].min() >= p[~mask].max()


def test_credible_mask_of_a_uniform_map_takes_that_share_of_cells() -> None:
    p = np.full((10, 10), 0.01)
    assert credible_mask(p, 0.5).sum() == 50


def test_credible_mask_rejects_a_mass_outside_zero_to_one() -> None:
    with pytest.raises(ValueError, match="mass"):
        credible_mask(np.ones((2, 2)), 1.5)


def test_outline_of_one_cell_is_its_four_sides() -> None:
    mask = np.zeros((3, 4), dtype=bool)
    mask[1, 2] = True
    segs = mask_outline(mask, origin_x_m=0.0, origin_y_m=0.0, cell_x_m=0.1, cell_y_m=0.2)
    assert segs.shape == (4, 2, 2)
    xs, ys = segs[..., 0], segs[..., 1]
    assert np.allclose([xs.min(), xs.max(), ys.min(), ys.max()], [0.2, 0.3, 0.2, 0.4])


def test_outline_length_is_the_perimeter_of_the_region() -> None:
    mask = np.zeros((5, 5), dtype=bool)
    mask[1:3, 1:4] = True  # 2 rows x 3 columns -> perimeter 10 cell sides
    mask[4, 4] = True  # a lone cell at the grid's corner -> 4 more
    segs = mask_outline(mask, 1.0, 2.0, 1.0, 1.0)
    lengths = np.linalg.norm(segs[:, 1] - segs[:, 0], axis=1)
    assert lengths.sum() == pytest.approx(14.0)
