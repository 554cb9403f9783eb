"""Worlds (sim/world.py): the protocol, determinism, the built-in plume, external factories."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from companion.config import Config, default_config_path, load_config
from companion.errors import ConfigError
from sim.scenarios import make_scenario
from sim.world import PlumeWorld, World, build_world

QBALL = load_config(default_config_path())


class _LinearField:
    """An external world: a tilted plane of concentration in a steady breeze."""

    def __init__(self, source_xy: tuple[float, float], seed: int, gain: float) -> None:
        self.source_xy = source_xy
        self.seed = seed
        self.gain = gain

    def concentration(self, x: float, y: float, t: float) -> float:
        return self.gain * max(0.0, 3.0 - abs(x - self.source_xy[0]) - abs(y - self.source_xy[1]))

    def wind(self, x: float, y: float, t: float) -> tuple[float, float]:
        return (0.04, -0.01)


CALLS: list[dict[str, Any]] = []


def make_linear_field(**kwargs: Any) -> _LinearField:
    CALLS.append(kwargs)
    return _LinearField(kwargs["source_xy"], kwargs["seed"], kwargs["gain"])


def make_broken_field(**kwargs: Any) -> _LinearField:
    raise RuntimeError("no CFD output found")


def make_half_field(**kwargs: Any) -> object:
    class OnlyConcentration:
        def concentration(self, x: float, y: float, t: float) -> float:
            return 0.0

    return OnlyConcentration()


def _external(model: str, **params: Any) -> Config:
    return QBALL.with_overrides(world={"model": model, "params": params})


def _readings(world: World, n: int = 300) -> list[float]:
    track = np.linspace(0.2, 1.8, n)
    return [world.concentration(float(x), float(x), 0.5 * k) for k, x in enumerate(track)]


def test_the_builtin_world_is_a_world_with_a_noise_free_truth() -> None:
    world = build_world(QBALL, make_scenario(QBALL, "exp1"))
    assert isinstance(world, PlumeWorld)
    assert isinstance(world, World)
    assert world.truth(1.8, 1.8, 0.0) > world.truth(0.5, 0.5, 0.0)


@pytest.mark.parametrize("name", ["exp1", "exp3", "random"])
def test_the_same_seed_gives_the_same_readings_and_wind(name: str) -> None:
    a = build_world(QBALL, make_scenario(QBALL, name, seed=4))
    b = build_world(QBALL, make_scenario(QBALL, name, seed=4))
    c = build_world(QBALL, make_scenario(QBALL, name, seed=5))
    readings_a = _readings(a)
    assert readings_a == _readings(b)
    assert readings_a != _readings(c)
    times = range(0, 150, 7)
    assert [a.wind(0, 0, t) for t in times] == [b.wind(0, 0, t) for t in times]


def test_the_plume_is_detectable_across_a_useful_part_of_the_arena() -> None:
    threshold, noise = QBALL.estimator.threshold, QBALL.world.plume.noise_std
    assert threshold >= 5 * noise  # a threshold well above clean-air noise
    for name in ("exp1", "exp2", "exp3"):
        world = build_world(QBALL, make_scenario(QBALL, name))
        assert isinstance(world, PlumeWorld)
        xs, ys, psi = world.snapshot(0.0)
        inside = (xs[None, :] >= 0) & (xs[None, :] <= 2) & (ys[:, None] >= 0) & (ys[:, None] <= 2)
        detectable = float(np.mean(psi[inside] > threshold))
        assert 0.05 < detectable < 0.6, (name, detectable)


def test_time_may_not_run_backwards() -> None:
    world = build_world(QBALL, make_scenario(QBALL, "exp2"))
    world.concentration(1.0, 1.0, 10.0)
    world.concentration(1.0, 1.0, 9.95)  # within one step: tolerated
    with pytest.raises(ValueError, match="backwards"):
        world.concentration(1.0, 1.0, 5.0)


def test_an_external_world_is_built_from_its_dotted_path_with_the_documented_arguments() -> None:
    CALLS.clear()
    cfg = _external(f"{__name__}:make_linear_field", gain=2.0)
    scenario = make_scenario(cfg, "exp2", seed=17)
    world = build_world(cfg, scenario)
    assert CALLS == [
        {"source_xy": (1.8, 0.2), "seed": 17, "arena": (0.0, 2.0, 0.0, 2.0), "gain": 2.0}
    ]
    assert world.concentration(1.8, 0.2, 0.0) == pytest.approx(6.0)
    assert world.wind(0.0, 0.0, 1.0) == (0.04, -0.01)


@pytest.mark.parametrize(
    ("model", "why"),
    [
        ("no_colon_here", "package.module:factory"),
        ("no_such_package_xyz.mod:factory", "cannot import"),
        (f"{__name__}:no_such_factory", "has no"),
        (f"{__name__}:QBALL", "not callable"),
        (f"{__name__}:make_broken_field", "no CFD output found"),
        (f"{__name__}:make_half_field", "wind"),
        (f"{__name__}:make_linear_field", "failed"),  # without its required param gain
    ],
)
def test_a_bad_external_world_is_a_config_error_naming_world_model(model: str, why: str) -> None:
    cfg = QBALL.with_overrides(world={"model": model})
    with pytest.raises(ConfigError, match=r"world\.model") as info:
        build_world(cfg, make_scenario(cfg, "exp1"))
    assert why in str(info.value)
