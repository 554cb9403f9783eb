"""Credible regions of the LMLS: the smallest set of cells holding a given mass.

DESIGN.md asks for the 50% and 90% regions even when the search fails (the paper's
"most probable areas"). Sorting the cells by probability (highest first) and taking
the shortest prefix whose mass reaches the target gives the smallest such set; with
one shared order, a region of lower mass is always inside one of higher mass.

Calibration (``tempered``, our addition; docs/benchmarks/lmls.md, "Calibration"): the
paper's map treats every 2 Hz update as an independent sample, so its regions shrink to
one cell that holds the true source in 0–5 % of missions. The regions the product reports
come from ``p^κ`` renormalised: with the uniform prior that is the posterior of every
likelihood raised to κ, each update counting as κ of an independent sample.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray


def tempered(log_p: NDArray[np.float64], kappa: float) -> NDArray[np.float64]:
    """``p^κ / Σ p^κ`` from ``log p`` (0 < κ ≤ 1; κ = 1 gives p back)."""
    if not 0.0 < kappa <= 1.0:
        raise ValueError(f"kappa must lie in (0, 1], got {kappa}")
    q = np.exp(kappa * (log_p - np.max(log_p)))
    return np.asarray(q / q.sum(), dtype=np.float64)


@dataclass(frozen=True)
class CredibleRegion:
    """``cells`` cells holding at least ``mass`` of the map.

    ``bbox_m = (x_min, x_max, y_min, y_max)`` bounds the cells' edges (arena frame, m);
    ``mask`` is (n_y, n_x), True on the region's cells.
    """

    mass: float
    cells: int
    bbox_m: tuple[float, float, float, float]
    mask: NDArray[np.bool_] = field(repr=False, compare=False)

    def to_record(self) -> dict[str, object]:
        """JSON-able summary for the flight log: mass, cells and bounding box."""
        return {"mass": self.mass, "cells": self.cells, "bbox_m": list(self.bbox_m)}


def smallest_credible_region(
    p: NDArray[np.float64],
    mass: float,
    origin_m: tuple[float, float],
    cell_m: tuple[float, float],
) -> CredibleRegion:
    """Fewest cells of ``p`` (rows y, columns x, sums to 1) whose total is ≥ ``mass``."""
    if not 0.0 < mass <= 1.0:
        raise ValueError(f"mass must be in (0, 1], got {mass!r}")
    flat = p.ravel()
    order = np.argsort(-flat, kind="stable")  # highest first; ties by row-major index
    cumulative = np.cumsum(flat[order])
    # the first prefix reaching the mass, up to rounding in the cumulative sum (1e-12)
    target = mass * cumulative[-1] * (1.0 - 1e-12)
    k = min(int(np.searchsorted(cumulative, target, side="left")), flat.size - 1)
    chosen = order[: k + 1]
    flat_mask = np.zeros(flat.size, dtype=bool)
    flat_mask[chosen] = True
    mask = flat_mask.reshape(p.shape)
    rows, cols = np.nonzero(mask)
    x0, y0 = origin_m
    l_x, l_y = cell_m
    bbox = (
        float(x0 + cols.min() * l_x),
        float(x0 + (cols.max() + 1) * l_x),
        float(y0 + rows.min() * l_y),
        float(y0 + (rows.max() + 1) * l_y),
    )
    mask.flags.writeable = False
    return CredibleRegion(mass=float(mass), cells=int(k + 1), bbox_m=bbox, mask=mask)
