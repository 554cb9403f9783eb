"""The sensor's scale learned in flight: a level above clean-air noise, for any scale."""

from __future__ import annotations

import numpy as np
import pytest

from companion.estimator.reading_scale import ReadingScale, median, quantile


def _noise(rng: np.random.Generator, n: int, std: float = 0.05) -> np.ndarray:
    return np.maximum(0.0, rng.normal(0.0, std, n))  # a sensor clipped at 0, as the worlds'


def _fed(readings: np.ndarray, **kw: float) -> ReadingScale:
    scale = ReadingScale(k=kw.pop("k", 12.0), min_samples=int(kw.pop("min_samples", 20)), **kw)
    for r in readings:
        scale.add(float(r))
    return scale


def test_no_level_and_no_detection_before_min_samples() -> None:
    scale = _fed(np.full(19, 0.01))
    assert scale.level is None and not scale.detects(1e9)


def test_clean_air_noise_is_never_a_detection_and_a_plume_reading_is() -> None:
    rng = np.random.default_rng(1)
    readings = _noise(rng, 1200)
    scale = _fed(readings)
    assert scale.level is not None
    assert not any(scale.detects(float(r)) for r in readings)
    assert 0.15 < scale.level < 0.4  # 3-8 noise std above clean air (std 0.05)
    assert scale.detects(0.5)


@pytest.mark.parametrize(("a", "b"), [(1000.0, 0.0), (0.001, 0.0), (3.7, 12.5)])
def test_the_level_follows_any_linear_sensor_scale(a: float, b: float) -> None:
    rng = np.random.default_rng(2)
    readings = np.concatenate([_noise(rng, 300), 1.0 + 0.1 * rng.standard_normal(60)])
    rng.shuffle(readings)
    plain, scaled = _fed(readings), _fed(a * readings + b)
    assert plain.level is not None and scaled.level is not None
    assert scaled.level == pytest.approx(a * plain.level + b, rel=1e-9)
    assert [plain.detects(float(r)) for r in readings] == [
        scaled.detects(float(a * r + b)) for r in readings
    ]


def test_a_third_of_the_samples_in_the_plume_barely_moves_the_level() -> None:
    rng = np.random.default_rng(3)
    clean = _fed(_noise(rng, 600))
    # the plume: runs of slowly varying high readings (a crossing every so often)
    mixed = np.concatenate([_noise(rng, 400), 1.5 + 0.05 * rng.standard_normal(200)])
    with_plume = _fed(mixed)
    assert clean.level is not None and with_plume.level is not None
    assert with_plume.level < 2.0 * clean.level
    assert with_plume.detects(1.2)


def test_a_coarse_sensor_without_noise_steps_still_gets_a_level_above_its_floor() -> None:
    readings = np.array([0.0] * 200 + [1.0] * 10 + [0.0] * 100)  # quantised, quiet
    scale = _fed(readings)
    assert scale.spread is not None and scale.spread > 0.0
    assert scale.floor == 0.0 and not scale.detects(0.0)


@pytest.mark.parametrize(
    "kw",
    [{"k": 0.0}, {"min_samples": 1}, {"floor_quantile": 0.7}, {"min_samples": 50, "window": 10}],
)
def test_bad_settings_are_refused(kw: dict[str, float]) -> None:
    args = {"k": 12.0, "min_samples": 20, **kw}
    with pytest.raises(ValueError):
        ReadingScale(**args)  # type: ignore[arg-type]


def test_a_reading_that_is_not_finite_is_refused() -> None:
    with pytest.raises(ValueError, match="finite"):
        ReadingScale(12.0, 20).add(float("nan"))


@pytest.mark.parametrize("q", [0.0, 0.05, 0.2, 0.5, 0.77, 1.0])
def test_median_and_quantile_are_numpys_exactly(q: float) -> None:
    rng = np.random.default_rng(3)
    for n in [*range(1, 60), 199, 1199, 1200]:
        # ties and clipped zeros as a clean-air sensor gives them, and plain noise
        for values in (np.maximum(rng.normal(0.0, 1.0, n), 0.0), rng.random(n)):
            kept = values.copy()
            assert median(values) == float(np.median(values))
            assert quantile(values, q) == float(np.quantile(values, q))
            np.testing.assert_array_equal(values, kept)  # the input is not reordered
