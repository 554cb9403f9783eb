"""``companion report``: the files it writes and its exit codes."""

from __future__ import annotations

from pathlib import Path

import pytest
from matplotlib.image import imread

from companion.cli import main


def test_report_writes_png_beside_the_log_by_default(synthetic_log: Path, tmp_path: Path) -> None:
    log = tmp_path / "flight.jsonl"
    log.write_bytes(synthetic_log.read_bytes())
    assert main(["report", str(log)]) == 0
    assert imread(tmp_path / "flight.png").shape[1] >= 1200


def test_report_of_a_simulated_flight_writes_png_and_html(real_log: Path, tmp_path: Path) -> None:
    png, page = tmp_path / "a" / "r.png", tmp_path / "b" / "r.html"
    assert main(["report", str(real_log), "--out", str(png), "--html", str(page)]) == 0
    assert png.stat().st_size > 20_000
    assert "data:image/png;base64," in page.read_text()


def test_a_corrupt_log_exits_2_naming_the_line_without_a_traceback(
    corrupt_log: tuple[Path, int], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path, line = corrupt_log
    assert main(["report", str(path), "--out", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert f"{path.name}:{line}:" in err
    assert "Traceback" not in err
    assert not (tmp_path / "x.png").exists()


def test_a_simulated_log_cut_short_still_renders(real_log: Path, tmp_path: Path) -> None:
    text = real_log.read_text(encoding="utf-8")
    cut = tmp_path / "cut.jsonl"
    end = len(text) // 3
    while text[end - 1] == "\n":
        end += 1
    cut.write_text(text[:end], encoding="utf-8")  # mid-line, no summary
    out = tmp_path / "cut.png"
    assert main(["report", str(cut), "--out", str(out)]) == 0
    assert out.stat().st_size > 20_000


def test_a_missing_log_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["report", str(tmp_path / "nope.jsonl")]) == 2
    assert "no such file" in capsys.readouterr().err
