"""``sai``: space-aware infotaxis, infotaxis that also weighs the distance to the source.

Loisy & Eloy, "Searching for a source without gradients: how good is infotaxis and how
to beat it", Proc. R. Soc. A 478, 20220118 (2022). The planner flies to the candidate
waypoint r_j (the same candidates and outcomes as ``infotaxis.py``) that minimises the
expectation of their

    J(s) = log₂( D(s) + 2^{H(s) − 1} − 1/2 ),     J(found) = 0
    D(s) = Σ_i α_i |x_i − r| / L                   the belief's mean distance to the UAV
    E[J | r_j] = P_F · 0 + (1 − P_F) [ P_1 J(α¹_j, r_j) + P_0 J(α⁰_j, r_j) ]

with H the belief's entropy in bits. D is in units of the map's cell L (``cell_m``),
the lattice step of their model in which 2^{H−1} − 1/2 counts cells; their D is the
Manhattan distance on a lattice the agent moves along, ours the Euclidean one since
the UAV moves in any direction. The term 2^{H−1} − 1/2 is the mean number of steps a
one-dimensional search of 2^H equally likely cells takes, so J is (the log of) a guess
of the steps still to fly: far from every likely source, D dominates and the UAV
closes in; close, the entropy term dominates and it gathers information as infotaxis.

Everything else (scale-free detections, budget, stop rule, estimate) is infotaxis's.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from companion.planner.geofence import Vec
from companion.planner.infotaxis import FloatArray, Infotaxis, Outcomes, entropy_bits

if TYPE_CHECKING:
    from companion.seeker import Seeker

# On their lattice a source not found is at least one step away, so D ≥ 1 and J ≥ 0 =
# J(found); with Euclidean distances to cell centres D can dip below 1: floor it there.
_FLOOR = 1.0


def space_aware_cost(post: FloatArray, dist_cells: FloatArray) -> FloatArray:
    """J = log₂(D + 2^{H−1} − 1/2) of each candidate's posterior: (J, N), (J, N) -> (J,)."""
    d = (post * dist_cells).sum(axis=1)
    arg = d + np.exp2(entropy_bits(post) - 1.0) - 0.5
    return np.asarray(np.log2(np.maximum(arg, _FLOOR)), dtype=np.float64)


class SpaceAwareInfotaxis(Infotaxis):
    """The ``sai`` planner variant (module docstring)."""

    name = "sai"

    def objective(self, seeker: Seeker, points: list[Vec], o: Outcomes) -> FloatArray:
        lmap = seeker.lmap
        xs, ys = np.meshgrid(lmap.centers_x, lmap.centers_y)  # rows y, as the map
        r = np.array(points)
        dist = np.hypot(xs.ravel()[None, :] - r[:, :1], ys.ravel()[None, :] - r[:, 1:])
        dist /= lmap.cell_m[0]
        inner = o.p_hit * space_aware_cost(o.post_hit, dist) + (1.0 - o.p_hit) * (
            space_aware_cost(o.post_miss, dist)
        )
        return np.asarray((1.0 - o.p_found) * inner, dtype=np.float64)
