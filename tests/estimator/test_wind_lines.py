"""The strong readings' recent-wind lines and the point nearest to them (wind_lines.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from companion.estimator.wind_lines import WindLines

SOURCE = np.array([0.6, 1.2])


def _puffs_from_source(
    lines: WindLines, headings_deg: list[float], *, scale: float = 1.0, dist_m: float = 0.2
) -> None:
    """A wind that holds each heading for 5 s; at its end a strong reading ``dist_m``
    downwind of SOURCE along that heading (samples at 10 Hz, clean air between)."""
    t = 0.0
    for heading in headings_deg:
        u, v = 0.1 * math.cos(math.radians(heading)), 0.1 * math.sin(math.radians(heading))
        for _ in range(50):
            lines.add(t, 0.0, 0.0, 0.01 * scale, u, v)
            t += 0.1
        x, y = SOURCE + dist_m * np.array([math.cos(math.radians(heading)),
                                           math.sin(math.radians(heading))])  # fmt: skip
        lines.add(t, float(x), float(y), 5.0 * scale, u, v)
        t += 0.1


def test_crossing_lines_mark_the_source_along_and_across_the_wind() -> None:
    lines = WindLines(window_s=3.0, fraction=0.7)
    _puffs_from_source(lines, [-30.0, 0.0, 25.0, 10.0])
    assert len(lines) == 4
    prior = SOURCE + np.array([0.2, 0.1])  # 22 cm off: downwind and to one side
    assert np.hypot(*(lines.nearest_point(prior, 1e-6) - SOURCE)) < 1e-5  # where they cross
    # the shipped weight 0.1 against 4 lines swinging +-30 deg: 3.7 cm of the prior's 22 left
    assert np.hypot(*(lines.nearest_point(prior, 0.1) - SOURCE)) < 0.05
    assert np.hypot(*(lines.nearest_point(prior, 1e6) - prior)) < 1e-5  # a heavy prior wins


def test_parallel_lines_fix_only_the_axis_the_prior_keeps_the_along_wind_place() -> None:
    lines = WindLines(window_s=3.0, fraction=0.7)
    _puffs_from_source(lines, [0.0, 0.0, 0.0], dist_m=0.3)  # a steady wind along +x
    est = lines.nearest_point(np.array([0.9, 1.1]), 0.1)
    assert est[1] == pytest.approx((3 * SOURCE[1] + 0.1 * 1.1) / 3.1)  # across: to the axis
    assert est[0] == pytest.approx(0.9)  # along: the prior's


def test_the_lines_do_not_depend_on_the_sensors_scale() -> None:
    ests = []
    for scale in (1.0, 1000.0):
        lines = WindLines(window_s=3.0, fraction=0.7)
        _puffs_from_source(lines, [-30.0, 0.0, 25.0], scale=scale)
        ests.append(lines.nearest_point(np.array([0.8, 1.3]), 0.1))
    assert np.allclose(ests[0], ests[1], atol=1e-12)


def test_a_new_highest_reading_drops_the_lines_below_its_bar() -> None:
    lines = WindLines(window_s=3.0, fraction=0.7)
    lines.add(0.0, 1.0, 1.0, 1.0, 0.1, 0.0)  # 5 s apart: each window holds one wind
    lines.add(5.0, 1.0, 1.5, 0.8, 0.1, 0.0)
    assert len(lines) == 2
    lines.add(10.0, 0.5, 1.2, 1.2, 0.0, 0.1)  # bar 0.84: the 0.8 goes, the 1.0 stays
    assert len(lines) == 2
    est = lines.nearest_point(np.array([0.0, 0.0]), 1e-9)  # y = 1.0 (not 1.5) and x = 0.5
    assert est == pytest.approx([0.5, 1.0], abs=1e-6)


def test_a_sample_without_wind_draws_no_line_and_spoils_no_window() -> None:
    lines = WindLines(window_s=3.0, fraction=0.7)
    lines.add(0.0, 1.0, 1.0, 1.0, math.nan, math.nan)
    assert len(lines) == 0  # no wind yet: no direction
    lines.add(0.1, 1.0, 1.0, 1.0, 0.1, 0.0)
    assert len(lines) == 1
    est = lines.nearest_point(np.array([0.3, 0.4]), 1.0)
    assert np.all(np.isfinite(est)) and est[1] == pytest.approx(0.7)


def test_bad_settings_are_refused() -> None:
    with pytest.raises(ValueError):
        WindLines(window_s=0.0, fraction=0.7)
    with pytest.raises(ValueError):
        WindLines(window_s=3.0, fraction=1.5)
    with pytest.raises(ValueError):
        WindLines(window_s=3.0, fraction=0.7).nearest_point(np.zeros(2), 0.0)
