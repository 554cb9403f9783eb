"""Credible regions of an LMLS snapshot, recomputed from ``p`` for the pictures.

The q-credible region is the smallest set of cells that holds a share q of the map's
mass (DESIGN.md, "Source estimate"), computed by the estimator's
``smallest_credible_region`` from the last logged ``p``, so a log cut short (no
summary) still shows its regions. ``mask_outline`` turns a region into line segments.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from companion.estimator.credible_region import smallest_credible_region

BoolArray = npt.NDArray[np.bool_]
FloatArray = npt.NDArray[np.float64]


def credible_mask(p: FloatArray, mass: float) -> BoolArray:
    """Cells of the smallest set holding ``mass`` (0 < mass ≤ 1) of ``p``'s total.

    The estimator's own rule (``smallest_credible_region``), so the picture and the
    summary agree; only the mask is needed here.
    """
    p = np.asarray(p, dtype=float)
    total = float(p.sum())
    if not total > 0.0:
        if not 0.0 < mass <= 1.0:
            raise ValueError(f"mass must be in (0, 1], got {mass}")
        return np.zeros(p.shape, dtype=bool)
    return smallest_credible_region(p / total, mass, (0.0, 0.0), (1.0, 1.0)).mask


def mask_outline(
    mask: BoolArray, origin_x_m: float, origin_y_m: float, cell_x_m: float, cell_y_m: float
) -> FloatArray:
    """Segments ``[[x0, y0], [x1, y1]]`` (m) along the border of a cell mask.

    An edge is on the border where a cell inside the mask meets one outside (or the
    grid's edge); the result has shape (n, 2, 2), ready for a ``LineCollection``.
    """
    padded = np.pad(mask, 1, constant_values=False)
    # Vertical edges: between columns j-1 and j of the padded grid, for each row.
    v_rows, v_cols = np.nonzero(padded[1:-1, 1:] != padded[1:-1, :-1])
    # Horizontal edges: between rows i-1 and i of the padded grid, for each column.
    h_rows, h_cols = np.nonzero(padded[1:, 1:-1] != padded[:-1, 1:-1])
    vx = origin_x_m + v_cols * cell_x_m
    v = np.stack(
        [
            np.stack([vx, origin_y_m + v_rows * cell_y_m], axis=-1),
            np.stack([vx, origin_y_m + (v_rows + 1) * cell_y_m], axis=-1),
        ],
        axis=1,
    )
    hy = origin_y_m + h_rows * cell_y_m
    h = np.stack(
        [
            np.stack([origin_x_m + h_cols * cell_x_m, hy], axis=-1),
            np.stack([origin_x_m + (h_cols + 1) * cell_x_m, hy], axis=-1),
        ],
        axis=1,
    )
    return np.concatenate([v, h]).astype(float).reshape(-1, 2, 2)
