"""The bench's stream file: one flushed JSON line per mission, read back for --resume."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from companion.cli import main
from companion.config import default_config_path
from companion.errors import ConfigError
from sim.bench import Trial
from sim.bench_stream import StreamWriter, read_stream, resume_records, stream_path_for, trial_key

CONFIG = str(default_config_path())
HEADER = {"commit": "abc", "config_sha256": "0123456789abcdef", "total_trials": 3}
TRIALS = [Trial("exp1", "gs", None, seed, sweep=(("planner.gamma_m", 0.2),)) for seed in range(3)]


def _write(path: Path, trials: list[Trial]) -> None:
    stream = StreamWriter(path, HEADER)
    for trial in trials:
        stream.write(trial, {"seed": trial.seed, "error_m": 0.01 * trial.seed})
    stream.close()


def test_each_line_is_on_disk_as_soon_as_it_is_written(tmp_path: Path) -> None:
    path = tmp_path / "deep" / "rows.jsonl"
    stream = StreamWriter(path, HEADER)
    stream.write(TRIALS[0], {"seed": 0})
    lines = path.read_text().splitlines()  # before close: flushed
    assert json.loads(lines[0]) == {"stream": "companion-bench", "version": 1, **HEADER}
    assert json.loads(lines[1])["trial"]["sweep"] == {"planner.gamma_m": 0.2}
    stream.close()
    assert stream_path_for("out/rows.json") == Path("out/rows.jsonl")


def test_a_line_cut_short_by_a_kill_is_skipped_and_resume_maps_records_to_trials(
    tmp_path: Path,
) -> None:
    path = tmp_path / "rows.jsonl"
    _write(path, [TRIALS[2], TRIALS[0]])
    with open(path, "a", encoding="utf-8") as fh:
        fh.write('{"trial": {"scenario": "exp1", "pla')  # the client died here
    header, records = read_stream(path)
    assert header["commit"] == "abc" and len(records) == 2
    assert records[trial_key(TRIALS[0].to_record())] == {"seed": 0, "error_m": 0.0}
    found, old = resume_records(path, TRIALS, HEADER)
    assert sorted(found) == [0, 2] and found[2]["seed"] == 2 and old == read_stream(path)[0]


def test_a_stream_of_another_config_or_not_a_stream_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "rows.jsonl"
    _write(path, TRIALS)
    with pytest.raises(ConfigError, match="written with config 0123456789abcdef"):
        resume_records(path, TRIALS, {**HEADER, "config_sha256": "ffffffffffffffff"})
    other = tmp_path / "other.jsonl"
    other.write_text('{"rows": []}\n')
    with pytest.raises(ConfigError, match="not a companion bench stream"):
        read_stream(other)
    broken = tmp_path / "broken.jsonl"
    lines = path.read_text().splitlines()
    broken.write_text("\n".join([lines[0], "{oops", *lines[1:]]) + "\n")
    with pytest.raises(ConfigError, match=r"broken\.jsonl:2: not a JSON line"):
        read_stream(broken)


def test_resume_from_another_config_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    stream = tmp_path / "rows.jsonl"
    _write(stream, TRIALS)
    args = ["bench", "--config", CONFIG, "--scenarios", "exp1", "--planners", "gs",
            "--trials", "1", "--stream", str(stream), "--resume"]  # fmt: skip
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "companion bench: --resume:" in err and "written with config 0123456789abcdef" in err
    assert len(stream.read_text().splitlines()) == 4  # left as it was
