"""The flight picture: rendered from real and synthetic logs, checked as an image."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from companion.report.flight_report import (
    CUT_SHORT_NOTE,
    build_flight_figure,
    render_flight_report,
    snapshot_indices,
)
from companion.report.log_data import load_flight

MIN_PIXEL_STD = 0.05  # a blank or single-colour image has ~0


def assert_png_is_a_picture(path: Path, min_size: tuple[int, int] = (1200, 800)) -> None:
    assert path.stat().st_size > 20_000
    image = imread(path)
    height, width = image.shape[:2]
    assert width >= min_size[0] and height >= min_size[1]
    assert float(image[..., :3].std()) > MIN_PIXEL_STD


def figure_texts(flight_log: Path) -> list[str]:
    fig = build_flight_figure(load_flight(flight_log))
    return [t.get_text() for t in fig.findobj(lambda a: hasattr(a, "get_text"))]


def test_report_png_renders_the_flight(flight_log: Path, tmp_path: Path) -> None:
    out = render_flight_report(load_flight(flight_log), tmp_path / "sub" / "flight.png")
    assert_png_is_a_picture(out)


def test_six_snapshots_spread_over_survey_and_seek(flight_log: Path) -> None:
    flight = load_flight(flight_log)
    chosen = snapshot_indices(flight)
    t0, t1 = flight.search_window_s()
    times = np.array([flight.maps[i].t_s for i in chosen])
    assert len(chosen) == min(6, len(flight.maps))
    assert np.all(np.diff(times) > 0)
    assert t0 <= times[0] and times[-1] <= t1
    if len(flight.maps) >= 12:  # with enough snapshots they cover the whole search
        assert times[-1] - times[0] >= 0.6 * (t1 - t0)


def test_a_complete_log_does_not_claim_to_be_cut_short(flight_log: Path) -> None:
    assert not any(CUT_SHORT_NOTE in text for text in figure_texts(flight_log))


def test_a_log_cut_short_renders_and_says_so(truncated_log: Path, tmp_path: Path) -> None:
    flight = load_flight(truncated_log)
    out = render_flight_report(flight, tmp_path / "cut.png")
    assert_png_is_a_picture(out)
    assert any(CUT_SHORT_NOTE in text for text in figure_texts(truncated_log))


def test_the_text_block_shows_the_summary_error(flight_log: Path) -> None:
    flight = load_flight(flight_log)
    assert flight.summary is not None
    error = flight.summary.get("error_m")
    if error is None:
        pytest.skip("this scenario did not know its source")
    assert any(f"{error:.3f} m" in text for text in figure_texts(flight_log))
