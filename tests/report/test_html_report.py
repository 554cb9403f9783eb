"""The shareable page: self-contained, with the picture and the summary table."""

from __future__ import annotations

import base64
import re
from pathlib import Path
from typing import Any

import pytest
from matplotlib.image import imread

from companion.report.html_report import write_html_report
from companion.report.summary_rows import CUT_SHORT_NOTE


def embedded_pngs(page: str) -> list[bytes]:
    return [base64.b64decode(m) for m in re.findall(r'src="data:image/png;base64,([^"]+)"', page)]


@pytest.fixture(scope="module")
def page(rendered: Any, tmp_path_factory: pytest.TempPathFactory) -> str:
    out = tmp_path_factory.mktemp("html") / "deep" / "flight.html"
    png = rendered.png.read_bytes()  # drawn once per session already
    return write_html_report(rendered.flight, out, png).read_text(encoding="utf-8")


def test_html_page_embeds_the_picture_and_fetches_nothing(page: str, tmp_path: Path) -> None:
    pngs = embedded_pngs(page)
    assert len(pngs) == 1
    (tmp_path / "embedded.png").write_bytes(pngs[0])
    image = imread(tmp_path / "embedded.png")
    assert image.shape[1] >= 1200 and float(image[..., :3].std()) > 0.05
    assert not re.search(r'(src|href)="(https?:)?//', page)
    assert "<script" not in page


def test_html_page_tabulates_the_summary(page: str, rendered: Any) -> None:
    summary = rendered.flight.summary
    assert f"<tr><th>status</th><td>{summary['status']}" in page
    assert f"<tr><th>waypoints</th><td>{summary['waypoints']}</td></tr>" in page


def test_html_page_of_a_cut_log_warns(rendered_cut: Any, tmp_path: Path) -> None:
    png = rendered_cut.png.read_bytes()
    out = write_html_report(rendered_cut.flight, tmp_path / "cut.html", png)
    text = out.read_text(encoding="utf-8")
    assert CUT_SHORT_NOTE in text
    assert embedded_pngs(text) == [png]
