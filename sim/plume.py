"""Eq. 4 on a grid: advection by a uniform, time-varying wind plus Fickian diffusion.

    d(psi)/dt + div(psi u) = div(D grad psi) + s                        (eq. 4)

with u = (u(t), v(t)) uniform in space (the paper's u(t), eq. 3) and D = diag(D, D[, D_z]).

The scheme (operator splitting, one step of dt):

1. **Advection: exact, on a moving grid.** Because u does not vary in space, advection
   is a pure translation. The grid's values sit at ``x_i + f_x dx`` (and y alike): each
   step adds ``u dt / dx`` to the sub-cell offset f, and whenever |f| passes 1/2 the
   array is shifted by whole cells (a copy: no interpolation, so *no numerical
   diffusion at all* from advection, and no CFL limit). What leaves the grid is gone
   (open outflow); what enters is clean air. With ``boundary = "closed"`` the walls stop
   everything: mass pushed against a wall piles up in the wall cells.
2. **Diffusion: explicit FTCS**, the 5-point (7-point in 3-D) Laplacian, conservative.
   Open boundaries: zero ghost cells one cell outside (absorbing, far from the arena
   behind the margin); closed: zero flux. FTCS is stable and positive for
   ``sum_i 2 D_i dt / dx_i^2 <= 1``; a longer dt is **sub-stepped** (n equal sub-steps,
   n the smallest that satisfies the bound), never refused.
3. **3-D only: settling and the ground.** Cells are centred at z_k = (k + 1/2) dz.
   Settling moves mass down at u_set (first-order upwind flux, sub-stepped with
   diffusion, u_set dt / dz counted in the bound). The ground z = 0 takes the
   corrected eq. 5, ``-u_set psi - D_z dpsi/dz = -W_dep psi``: the total flux through the
   ground face is W_dep psi_0 (W_dep = 0: a reflecting ground). The top is open or
   closed like the sides.

Sources deposit mass with cloud-in-cell weights at the sub-cell position, so a point
source is a point to within a cell. Readings interpolate (bi/tri-)linearly at the
values' true positions. In 2-D psi is mass per m^2 of the flight plane; in 3-D per m^3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GridSpec:
    """Cell-centred grid: cell i (column) centred at x0_m + i cell_m, row j at y0_m + j cell_m.

    ``n_z == 1`` is the 2-D flight-plane model; otherwise layer k is centred at
    (k + 1/2) cell_z_m above the ground.
    """

    x0_m: float
    y0_m: float
    cell_m: float
    n_x: int
    n_y: int
    n_z: int = 1
    cell_z_m: float = 1.0

    @classmethod
    def covering(
        cls,
        bounds: tuple[float, float, float, float],
        cell_m: float,
        margin_m: float,
        *,
        height_m: float | None = None,
    ) -> GridSpec:
        """A grid over (x_min, x_max, y_min, y_max) plus margin, 3-D up to height_m if given."""
        x_min, x_max, y_min, y_max = bounds
        n_x = max(1, math.ceil((x_max - x_min + 2.0 * margin_m) / cell_m - 1e-9))
        n_y = max(1, math.ceil((y_max - y_min + 2.0 * margin_m) / cell_m - 1e-9))
        cx, cy = 0.5 * (x_min + x_max), 0.5 * (y_min + y_max)
        x0 = cx - 0.5 * (n_x - 1) * cell_m
        y0 = cy - 0.5 * (n_y - 1) * cell_m
        if height_m is None:
            return cls(x0, y0, cell_m, n_x, n_y)
        n_z = max(2, math.ceil(height_m / cell_m - 1e-9))
        return cls(x0, y0, cell_m, n_x, n_y, n_z, height_m / n_z)

    @property
    def shape(self) -> tuple[int, int, int]:
        """(n_z, n_y, n_x): the state array's shape."""
        return (self.n_z, self.n_y, self.n_x)

    @property
    def cell_volume(self) -> float:
        """m^2 in 2-D, m^3 in 3-D."""
        area = self.cell_m * self.cell_m
        return area if self.n_z == 1 else area * self.cell_z_m


def ftcs_substeps(
    dt_s: float,
    cell_m: float,
    d_m2ps: float,
    *,
    cell_z_m: float = 1.0,
    d_z_m2ps: float = 0.0,
    settling_mps: float = 0.0,
    deposition_mps: float = 0.0,
) -> int:
    """How many equal sub-steps keep explicit diffusion (and settling) stable and positive.

    Bound: 4 D dt/dx^2 + 2 D_z dt/dz^2 + (u_set + W_dep) dt/dz <= 1 per sub-step.
    """
    load = 4.0 * d_m2ps * dt_s / cell_m**2
    if d_z_m2ps > 0.0 or settling_mps > 0.0 or deposition_mps > 0.0:
        load += 2.0 * d_z_m2ps * dt_s / cell_z_m**2
        load += (settling_mps + deposition_mps) * dt_s / cell_z_m
    return max(1, math.ceil(load - 1e-12))


def _shift(a: np.ndarray, n: int, axis: int, closed: bool) -> None:
    """Move the array's content by n whole cells along axis, in place.

    Open: cells leaving are dropped, entering ones are 0. Closed: leaving mass piles
    up in the wall cell (conservative).
    """
    if n == 0:
        return
    b = np.moveaxis(a, axis, -1)  # a view: writing to b writes to a
    size = b.shape[-1]
    m = min(abs(n), size)
    if n > 0:
        spill = b[..., size - m :].sum(axis=-1) if closed else None
        b[..., m:] = b[..., : size - m].copy()
        b[..., :m] = 0.0
        if spill is not None:
            b[..., -1] += spill
    else:
        spill = b[..., :m].sum(axis=-1) if closed else None
        b[..., : size - m] = b[..., m:].copy()
        b[..., size - m :] = 0.0
        if spill is not None:
            b[..., 0] += spill


class PlumeGrid:
    """The state psi on a GridSpec and its time stepping (eq. 4, see the module docstring)."""

    def __init__(
        self,
        grid: GridSpec,
        *,
        diffusivity_m2ps: float,
        diffusivity_z_m2ps: float = 0.0,
        settling_mps: float = 0.0,
        deposition_mps: float = 0.0,
        closed: bool = False,
    ) -> None:
        if grid.cell_m <= 0.0 or grid.cell_z_m <= 0.0:
            raise ValueError("cell sizes must be positive")
        if diffusivity_m2ps < 0.0 or diffusivity_z_m2ps < 0.0:
            raise ValueError("diffusivities must be non-negative")
        self.grid = grid
        self.d_m2ps = float(diffusivity_m2ps)
        self.d_z_m2ps = float(diffusivity_z_m2ps) if grid.n_z > 1 else 0.0
        self.settling_mps = float(settling_mps) if grid.n_z > 1 else 0.0
        self.deposition_mps = float(deposition_mps) if grid.n_z > 1 else 0.0
        self.closed = closed
        self.psi = np.zeros(grid.shape)
        self._lap = np.zeros(grid.shape)
        self.offset_x = 0.0  # sub-cell offset of the values, in cells, in [-1/2, 1/2)
        self.offset_y = 0.0
        self.deposited = 0.0  # mass lost through the ground (3-D, W_dep > 0)

    # -- positions -------------------------------------------------------------------------
    def value_positions(self) -> tuple[np.ndarray, np.ndarray]:
        """x (n_x,) and y (n_y,) in metres where the values currently sit."""
        g = self.grid
        xs = g.x0_m + (np.arange(g.n_x) + self.offset_x) * g.cell_m
        ys = g.y0_m + (np.arange(g.n_y) + self.offset_y) * g.cell_m
        return xs, ys

    def _fractional_index(self, x_m: float, y_m: float) -> tuple[float, float]:
        g = self.grid
        return (
            (x_m - g.x0_m) / g.cell_m - self.offset_x,
            (y_m - g.y0_m) / g.cell_m - self.offset_y,
        )

    def _z_index(self, z_m: float) -> float:
        return z_m / self.grid.cell_z_m - 0.5

    # -- sources and readings --------------------------------------------------------------
    def _layers(self, z_m: float) -> list[tuple[int, float]]:
        """The one or two grid layers around height z and their linear weights."""
        g = self.grid
        if g.n_z == 1:
            return [(0, 1.0)]
        gz = min(max(self._z_index(z_m), 0.0), g.n_z - 1.0)
        k0 = min(math.floor(gz), g.n_z - 2)
        fz = gz - k0
        return [(k0, 1.0 - fz), (k0 + 1, fz)]

    def _stencil(self, x_m: float, y_m: float, z_m: float) -> list[tuple[int, int, int, float]]:
        """Cloud-in-cell: the grid values (k, j, i) around a point on the grid, with their
        bi/tri-linear weights (nonzero weights only)."""
        g = self.grid
        gx, gy = self._fractional_index(x_m, y_m)
        i0, j0 = math.floor(gx), math.floor(gy)
        fx, fy = gx - i0, gy - j0
        return [
            (k, j, i, wz * wy * wx)
            for k, wz in self._layers(z_m)
            for j, wy in ((j0, 1.0 - fy), (j0 + 1, fy))
            if 0 <= j < g.n_y and wy != 0.0
            for i, wx in ((i0, 1.0 - fx), (i0 + 1, fx))
            if 0 <= i < g.n_x and wx != 0.0
        ]

    def add_mass(self, x_m: float, y_m: float, mass: float, z_m: float = 0.0) -> None:
        """Deposit a point mass (cloud-in-cell); the part off the grid is lost."""
        density = mass / self.grid.cell_volume
        for k, j, i, w in self._stencil(x_m, y_m, z_m):
            self.psi[k, j, i] += density * w

    def value_at(self, x_m: float, y_m: float, z_m: float = 0.0) -> float:
        """psi at a point (bi/tri-linear); 0 off the grid."""
        g = self.grid
        gx, gy = self._fractional_index(x_m, y_m)
        if not (-1.0 < gx < g.n_x and -1.0 < gy < g.n_y):
            return 0.0
        psi = self.psi
        return sum((float(psi[k, j, i]) * w for k, j, i, w in self._stencil(x_m, y_m, z_m)), 0.0)

    def plane(self, z_m: float = 0.0) -> np.ndarray:
        """The (n_y, n_x) field at height z (2-D: the field itself), on value_positions()."""
        if self.grid.n_z == 1:
            return self.psi[0].copy()
        (k0, w0), (k1, w1) = self._layers(z_m)
        return np.asarray(w0 * self.psi[k0] + w1 * self.psi[k1])

    def total_mass(self) -> float:
        """Mass on the grid (sum psi * cell volume)."""
        return float(self.psi.sum()) * self.grid.cell_volume

    # -- time stepping ---------------------------------------------------------------------
    def step(self, dt_s: float, u_mps: float, v_mps: float) -> None:
        """Advance psi by dt: exact shift by (u, v) dt, then (sub-stepped) diffusion."""
        self._advect(dt_s, u_mps, v_mps)
        g = self.grid
        n = ftcs_substeps(
            dt_s,
            g.cell_m,
            self.d_m2ps,
            cell_z_m=g.cell_z_m,
            d_z_m2ps=self.d_z_m2ps,
            settling_mps=self.settling_mps,
            deposition_mps=self.deposition_mps,
        )
        h = dt_s / n
        for _ in range(n):
            self._diffuse(h)

    def _advect(self, dt_s: float, u_mps: float, v_mps: float) -> None:
        g = self.grid
        self.offset_x += u_mps * dt_s / g.cell_m
        self.offset_y += v_mps * dt_s / g.cell_m
        nx = math.floor(self.offset_x + 0.5)
        ny = math.floor(self.offset_y + 0.5)
        if nx:
            self.offset_x -= nx
            _shift(self.psi, nx, 2, self.closed)
        if ny:
            self.offset_y -= ny
            _shift(self.psi, ny, 1, self.closed)

    def _diffuse(self, h: float) -> None:
        """One FTCS step: psi += h (D lap_xy psi + d/dz(D_z dpsi/dz + u_set psi))."""
        psi, lap, g = self.psi, self._lap, self.grid
        # horizontal 5-point Laplacian; missing neighbours are 0 (open) or the cell (closed)
        np.multiply(psi, -4.0, out=lap)
        lap[:, 1:, :] += psi[:, :-1, :]
        lap[:, :-1, :] += psi[:, 1:, :]
        lap[:, :, 1:] += psi[:, :, :-1]
        lap[:, :, :-1] += psi[:, :, 1:]
        if self.closed:
            lap[:, 0, :] += psi[:, 0, :]
            lap[:, -1, :] += psi[:, -1, :]
            lap[:, :, 0] += psi[:, :, 0]
            lap[:, :, -1] += psi[:, :, -1]
        lap *= self.d_m2ps * h / (g.cell_m * g.cell_m)
        if g.n_z > 1:
            self._vertical(h, lap)
        psi += lap

    def _vertical(self, h: float, change: np.ndarray) -> None:
        """Add the vertical flux divergence (diffusion, settling, eq. 5 ground) to change."""
        psi, dz = self.psi, self.grid.cell_z_m
        # downward flux through the face between layers k and k+1 (positive = down)
        down = self.d_z_m2ps * (psi[1:] - psi[:-1]) / dz + self.settling_mps * psi[1:]
        f = down * (h / dz)
        change[:-1] += f
        change[1:] -= f
        # ground, corrected eq. 5: the flux through z = 0 is W_dep psi_0
        ground = self.deposition_mps * psi[0] * (h / dz)
        change[0] -= ground
        self.deposited += float(ground.sum()) * self.grid.cell_volume
        if not self.closed:  # open top: a zero ghost layer above
            change[-1] -= self.d_z_m2ps * psi[-1] / dz * (h / dz)
