"""The flight log: records round-trip; a cut-short tail is tolerated; corruption names its line."""

from __future__ import annotations

import json
import math
import os
import threading
from pathlib import Path

import numpy as np
import pytest

from companion.errors import LogFormatError
from companion.flight_log import FlightLogWriter, iter_records, read_log


def _write_flight(path: Path) -> None:
    with FlightLogWriter(path) as log:
        log.write("config", 0.0, config={"arena": {"x_max_m": 2.0}})
        log.write(
            "sample",
            0.5,
            x=1.0,
            y=1.0,
            reading=np.float64(0.2),
            detection=False,
            wind_u=math.nan,
            wind_v=0.0,
        )
        log.write("map", 0.5, shape=[2, 2], p=np.full((2, 2), 0.25))
        log.write("summary", 1.0, status="completed")


def test_records_round_trip_with_numpy_and_nan_made_json_safe(tmp_path: Path) -> None:
    path = tmp_path / "f.jsonl"
    _write_flight(path)
    records = read_log(path)
    assert [r["type"] for r in records] == ["config", "sample", "map", "summary"]
    assert records[1]["reading"] == pytest.approx(0.2)
    assert records[1]["wind_u"] is None  # NaN is not JSON: written as null
    assert records[2]["p"] == [[0.25, 0.25], [0.25, 0.25]]
    assert [r["_line"] for r in records] == [1, 2, 3, 4]
    for line in path.read_text().splitlines():
        json.loads(line)  # every line is strict JSON


def test_a_last_line_cut_mid_write_is_dropped(tmp_path: Path) -> None:
    path = tmp_path / "f.jsonl"
    _write_flight(path)
    text = path.read_text()
    path.write_text(text[: len(text) - 12])  # a power cut inside the summary line
    assert [r["type"] for r in iter_records(path)] == ["config", "sample", "map"]


def test_a_broken_line_in_the_middle_names_its_line(tmp_path: Path) -> None:
    path = tmp_path / "f.jsonl"
    _write_flight(path)
    lines = path.read_text().splitlines(keepends=True)
    lines.insert(2, "{not json\n")
    path.write_text("".join(lines))
    with pytest.raises(LogFormatError, match=r"f\.jsonl:3: not a JSON record"):
        read_log(path)


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        ('{"t": 0, "type": "config"}\n{"t": 1, "type": "bogus"}\n', ":2: unknown record type"),
        ('{"t": 0, "type": "config"}\n{"type": "sample"}\n', ":2: record lacks"),
        ('{"t": 0, "type": "config"}\n[1, 2]\n', ":2: a record must be a JSON object"),
        ('{"t": 0, "type": "sample"}\n', ":1: the first record must be 'config'"),
        ("", "holds no records"),
    ],
)
def test_malformed_logs_give_one_clear_error(tmp_path: Path, content: str, needle: str) -> None:
    path = tmp_path / "f.jsonl"
    path.write_text(content)
    with pytest.raises(LogFormatError, match=needle):
        read_log(path)


def test_non_utf8_and_missing_files_are_clear(tmp_path: Path) -> None:
    path = tmp_path / "f.jsonl"
    path.write_bytes(b'{"t": 0, "type": "config"}\n\xff\xfe\n')
    with pytest.raises(LogFormatError, match="not UTF-8"):
        read_log(path)
    with pytest.raises(LogFormatError, match="no such file"):
        read_log(tmp_path / "missing.jsonl")


def test_unknown_record_types_are_refused_by_the_writer(tmp_path: Path) -> None:
    with FlightLogWriter(tmp_path / "f.jsonl") as log, pytest.raises(ValueError):
        log.write("telemetry", 0.0)


def test_writes_and_fsync_happen_off_the_callers_thread(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A slow disk must not stall the event loop: while an fsync hangs, write() returns."""
    disk_free = threading.Event()
    synced = threading.Event()
    fsync_threads: list[str] = []
    real_fsync = os.fsync

    def stuck_fsync(fd: int) -> None:  # a disk that takes its time
        fsync_threads.append(threading.current_thread().name)
        disk_free.wait(5.0)
        real_fsync(fd)
        synced.set()

    monkeypatch.setattr(os, "fsync", stuck_fsync)
    path = tmp_path / "f.jsonl"
    with FlightLogWriter(path, fsync_interval_s=0.0) as log:
        log.write("config", 0.0, config={})
        log.write("sample", 0.1, x=1.0, y=1.0, reading=0.2, detection=False)
        returned_while_stuck = not synced.is_set()  # write() came back, the disk did not
        log.write("event", 0.2, name="still_flying")
        disk_free.set()
        log.write("summary", 0.3, status="completed")
    assert returned_while_stuck
    assert fsync_threads
    assert threading.current_thread().name not in fsync_threads
    assert [r["type"] for r in read_log(path)] == ["config", "sample", "event", "summary"]
