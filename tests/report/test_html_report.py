"""The shareable page: self-contained, with the picture and the summary table."""

from __future__ import annotations

import base64
import re
from pathlib import Path

from matplotlib.image import imread

from companion.report.flight_report import CUT_SHORT_NOTE
from companion.report.html_report import write_html_report
from companion.report.log_data import load_flight


def embedded_pngs(page: str) -> list[bytes]:
    return [base64.b64decode(m) for m in re.findall(r'src="data:image/png;base64,([^"]+)"', page)]


def test_html_page_embeds_the_picture_and_fetches_nothing(
    flight_log: Path, tmp_path: Path
) -> None:
    out = write_html_report(load_flight(flight_log), tmp_path / "page" / "flight.html")
    page = out.read_text(encoding="utf-8")
    pngs = embedded_pngs(page)
    assert len(pngs) == 1
    (tmp_path / "embedded.png").write_bytes(pngs[0])
    image = imread(tmp_path / "embedded.png")
    assert image.shape[1] >= 1200 and float(image[..., :3].std()) > 0.05
    assert not re.search(r'(src|href)="(https?:)?//', page)
    assert "<script" not in page


def test_html_page_tabulates_the_summary(flight_log: Path, tmp_path: Path) -> None:
    flight = load_flight(flight_log)
    page = write_html_report(flight, tmp_path / "flight.html").read_text(encoding="utf-8")
    assert flight.summary is not None
    assert f"<td>{flight.summary['status']}</td>" in page
    assert "<th>waypoints</th>" in page


def test_html_page_of_a_cut_log_warns(truncated_log: Path, tmp_path: Path) -> None:
    page = write_html_report(load_flight(truncated_log), tmp_path / "cut.html").read_text()
    assert CUT_SHORT_NOTE in page
