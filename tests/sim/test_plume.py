"""The plume (sim/plume.py, sim/world.py): analytic steady state, mass balance, boundaries."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.special import k0

from companion.config import Config, WindConfig
from sim.plume import GridSpec, PlumeGrid, ftcs_substeps
from sim.scenarios import Scenario
from sim.wind import WindSeries
from sim.world import PlumeWorld


def _world(
    plume: dict[str, object],
    *,
    source: tuple[float, float],
    speed_mps: float,
    direction_deg: float = 0.0,
    arena: tuple[float, float, float, float] = (0.0, 2.0, 0.0, 2.0),
    kind: str = "constant",
    seed: int = 3,
) -> PlumeWorld:
    x_min, x_max, y_min, y_max = arena
    cfg = Config().with_overrides(
        arena={
            "x_min_m": x_min,
            "x_max_m": x_max,
            "y_min_m": y_min,
            "y_max_m": y_max,
            "start_x_m": x_min,
            "start_y_m": y_min,
        },
        world={"plume": {"noise_std": 0.0, "noise_relative": 0.0, "distractors": 0, **plume}},
    )
    scenario = Scenario(
        name="test",
        source_x_m=source[0],
        source_y_m=source[1],
        start_x_m=x_min,
        start_y_m=y_min,
        wind_kind=kind,
        wind_speed_mps=speed_mps,
        wind_direction_deg=direction_deg,
        seed=seed,
    )
    return PlumeWorld(cfg, scenario)


@pytest.mark.parametrize(
    ("direction_deg", "source"),
    [
        (0.0, (0.6, 1.2)),  # source between two grid values across the wind
        (0.0, (0.625, 1.225)),  # source on a grid value: the sharper, harder case
        (30.0, (0.6, 1.2)),  # both axes shift
        (30.0, (0.61, 1.237)),
    ],
)
def test_steady_point_source_matches_the_analytic_2d_solution(
    direction_deg: float, source: tuple[float, float]
) -> None:
    # The mission's own grid and physics (cell 0.05 m, dt 0.1 s, D = 1e-3 m^2/s,
    # U = 0.05 m/s): psi = Q/(2 pi D) exp(U s / 2D) K0(U r / 2D), s along the wind.
    q, d, u = 1.0, 1e-3, 0.05
    world = _world(
        {
            "release_rate": q,
            "diffusivity_m2ps": d,
            "cell_m": 0.05,
            "dt_s": 0.1,
            "margin_m": 0.5,
            "spinup_s": 90.0,
        },
        source=source,
        speed_mps=u,
        direction_deg=direction_deg,
        arena=(0.0, 3.0, 0.0, 2.4),
    )
    xs, ys, psi = world.snapshot(0.0)
    x, y = np.meshgrid(xs - source[0], ys - source[1])
    th = math.radians(direction_deg)
    s = x * math.cos(th) + y * math.sin(th)  # along the wind
    r = np.hypot(x, y)
    cell = world.plume.grid.cell_m
    # more than two cells from the source, inside the arena, where 90 s made it steady
    region = (r > 2 * cell) & (s < 1.8) & (xs[None, :] >= 0.0) & (xs[None, :] <= 3.0)
    region &= (ys[:, None] >= 0.0) & (ys[:, None] <= 2.4)
    exact = q / (2 * math.pi * d) * np.exp(u * s / (2 * d)) * k0(u * np.maximum(r, 1e-12) / (2 * d))
    err = np.linalg.norm(psi[region] - exact[region]) / np.linalg.norm(exact[region])
    assert err < 0.05


def test_puff_in_still_air_spreads_as_the_2d_heat_kernel_even_when_sub_stepped() -> None:
    # dt = 2 s is 8x the FTCS limit at this cell: the step is sub-stepped, stays positive
    d, mass, cell = 2e-3, 1.0, 0.05
    assert ftcs_substeps(2.0, cell, d) > 1
    grid = GridSpec.covering((0.0, 2.0, 0.0, 2.0), cell, 0.5)
    plume = PlumeGrid(grid, diffusivity_m2ps=d)
    plume.add_mass(1.0, 1.0, mass)
    for _ in range(10):
        plume.step(2.0, 0.0, 0.0)
    t = 20.0
    xs, ys = plume.value_positions()
    r2 = (xs[None, :] - 1.0) ** 2 + (ys[:, None] - 1.0) ** 2
    exact = mass / (4 * math.pi * d * t) * np.exp(-r2 / (4 * d * t))
    assert plume.psi.min() >= 0.0
    assert np.linalg.norm(plume.psi[0] - exact) / np.linalg.norm(exact) < 0.05


def test_a_puff_in_gusty_wind_drifts_with_the_integrated_wind_and_spreads_as_2dt() -> None:
    # advection is exact: the puff's centre is at start + sum(u_k dt) and its shape is the
    # heat kernel there, whatever the wind did on the way
    d, mass, dt = 2e-3, 1.0, 0.1
    wind = WindSeries(
        "variant", 0.06, 20.0, WindConfig(), dt_s=dt, t0_s=0.0, rng=np.random.default_rng(2)
    )
    grid = GridSpec.covering((0.0, 5.0, 0.0, 5.0), 0.05, 0.5)  # the puff stays > 5 std inside
    plume = PlumeGrid(grid, diffusivity_m2ps=d)
    plume.add_mass(2.0, 2.0, mass)
    cx, cy = 2.0, 2.0
    for k in range(300):
        u, v = wind.at_step(k)
        plume.step(dt, u, v)
        cx, cy = cx + u * dt, cy + v * dt
    t = 30.0
    xs, ys = plume.value_positions()
    r2 = (xs[None, :] - cx) ** 2 + (ys[:, None] - cy) ** 2
    exact = mass / (4 * math.pi * d * t) * np.exp(-r2 / (4 * d * t))
    assert math.hypot(cx - 2.0, cy - 2.0) > 1.0  # it did travel
    assert plume.total_mass() == pytest.approx(mass, rel=1e-6)
    assert np.linalg.norm(plume.psi[0] - exact) / np.linalg.norm(exact) < 0.01


@pytest.mark.parametrize("dimensions", [2, 3])
@pytest.mark.parametrize("speed_mps", [0.0, 0.1])
def test_closed_box_holds_exactly_the_released_mass(dimensions: int, speed_mps: float) -> None:
    q = 0.7
    world = _world(
        {
            "dimensions": dimensions,
            "boundary": "closed",
            "release_rate": q,
            "spinup_s": 0.0,
            "margin_m": 0.2,
            "cell_m": 0.1,
            "height_m": 1.0,
        },
        source=(1.5, 1.0),
        speed_mps=speed_mps,
    )
    for t in (5.0, 20.0, 40.0):
        world.advance_to(t)
        assert world.plume.total_mass() == pytest.approx(q * t, rel=1e-9)


def test_closed_box_counts_distractor_puffs_in_the_mass() -> None:
    world = _world(
        {
            "boundary": "closed",
            "spinup_s": 0.0,
            "distractors": 3,
            "distractor_rate_hz": 0.5,
            "distractor_mass": 0.3,
            "margin_m": 0.8,
        },
        source=(1.0, 1.0),
        speed_mps=0.05,
    )
    world.advance_to(30.0)
    assert world.puffs_released > 0
    expected = world.release_rate * 30.0 + 0.3 * world.puffs_released
    assert world.plume.total_mass() == pytest.approx(expected, rel=1e-9)


def test_open_boundaries_let_a_puff_blow_out_of_the_grid() -> None:
    grid = GridSpec.covering((0.0, 1.0, 0.0, 1.0), 0.05, 0.2)
    plume = PlumeGrid(grid, diffusivity_m2ps=1e-3)
    plume.add_mass(0.5, 0.5, 1.0)
    for _ in range(100):
        plume.step(0.1, 0.2, 0.0)  # 2 m downwind: far past the grid's edge
    assert plume.total_mass() < 1e-6


def test_ground_deposition_removes_mass_that_the_ground_then_holds() -> None:
    world = _world(
        {
            "dimensions": 3,
            "boundary": "closed",
            "spinup_s": 0.0,
            "cell_m": 0.1,
            "height_m": 1.0,
            "source_height_m": 0.2,
            "deposition_mps": 0.01,
            "settling_mps": 0.005,
            "diffusivity_z_m2ps": 2e-3,
            "margin_m": 0.2,
        },
        source=(1.0, 1.0),
        speed_mps=0.0,
    )
    world.advance_to(30.0)
    on_grid = world.plume.total_mass()
    assert world.plume.deposited > 0.0
    assert on_grid + world.plume.deposited == pytest.approx(world.release_rate * 30.0, rel=1e-9)


def test_reading_rises_towards_the_source_along_the_plume() -> None:
    world = _world({}, source=(0.2, 1.0), speed_mps=0.05)
    readings = [world.truth(x, 1.0, 0.0) for x in (1.8, 1.4, 1.0, 0.6, 0.4)]
    assert all(a < b for a, b in itertools.pairwise(readings))


def test_noisy_readings_are_never_negative_and_scatter_by_the_configured_std() -> None:
    world = _world(
        {"noise_std": 0.05, "noise_relative": 0.0},
        source=(1.8, 1.8),
        speed_mps=0.05,
        direction_deg=90.0,
    )
    # (0.2, 0.2) is upwind and across from the source: clean air
    clean = np.array([world.concentration(0.2, 0.2, 0.1 * k) for k in range(2000)])
    assert clean.min() >= 0.0
    # clipped N(0, s^2): mean s/sqrt(2 pi)
    assert clean.mean() == pytest.approx(0.05 / math.sqrt(2 * math.pi), rel=0.1)


def test_3d_steady_source_over_a_reflecting_ground_matches_the_image_solution() -> None:
    # eq. 5 with u_set = W_dep = 0 is a reflecting ground: the steady 3-D solution is the
    # point source plus its image below the ground,
    #   psi = sum over z' = +-z_s of Q / (4 pi D r') exp(-U (r' - s) / 2D)
    # (a coarse grid and a larger D keep this test fast; the scheme is the mission's)
    q, d, u, cell, z_s = 1.0, 4e-3, 0.05, 0.1, 0.7
    grid = GridSpec.covering((0.0, 2.5, 0.0, 1.2), cell, 0.2, height_m=2.0)
    plume = PlumeGrid(grid, diffusivity_m2ps=d, diffusivity_z_m2ps=d)
    sx, sy, dt = 0.3, 0.6, 0.1
    for _ in range(800):
        plume.step(dt, u, 0.0)
        plume.add_mass(sx + 0.5 * u * dt, sy, q * dt, z_s)
    xs, ys = plume.value_positions()
    zs = (np.arange(grid.n_z) + 0.5) * grid.cell_z_m
    z, y, x = np.meshgrid(zs, ys - sy, xs - sx, indexing="ij")
    exact = np.zeros_like(x)
    for z_src in (z_s, -z_s):
        r = np.sqrt(x**2 + y**2 + (z - z_src) ** 2)
        exact += q / (4 * math.pi * d * np.maximum(r, 1e-12)) * np.exp(-u * (r - x) / (2 * d))
    r_real = np.sqrt(x**2 + y**2 + (z - z_s) ** 2)
    inside = (xs[None, None, :] >= 0.0) & (xs[None, None, :] <= 2.5)
    inside = inside & (ys[None, :, None] >= 0.0) & (ys[None, :, None] <= 1.2)
    region = (r_real > 2 * cell) & (x < 1.6) & (z < 1.5) & inside
    err = np.linalg.norm(plume.psi[region] - exact[region]) / np.linalg.norm(exact[region])
    assert err < 0.05
