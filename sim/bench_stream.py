"""The bench's stream file: each mission's record as JSON lines, written as it finishes.

``companion bench --json FILE`` writes the rows document when the run ends; beside it,
``FILE``'s ``.jsonl`` (or ``--stream PATH``) gets one line per mission the moment its
result comes back, flushed, so a client that is killed, loses its network or its
machine loses nothing already computed. ``--resume`` reads it back and runs only the
missions it does not hold.

The first line is the header, ``{"stream": "companion-bench", "version": 1, ...}`` with
the run's ``commit`` and ``config_sha256`` (the resolved config, before worlds and
sweeps); every other line is ``{"trial": Trial.to_record(), "record": {...}}``. A last
line cut short by a kill is ignored on reading.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import IO, Any

from companion.errors import ConfigError
from sim.bench import Trial

STREAM_KIND = "companion-bench"
STREAM_VERSION = 1


def stream_path_for(json_file: str | Path) -> Path:
    """``out/rows.json`` -> ``out/rows.jsonl``."""
    return Path(json_file).with_suffix(".jsonl")


def trial_key(trial_record: dict[str, Any]) -> str:
    """A trial's identity as text (canonical JSON of its record)."""
    return json.dumps(trial_record, sort_keys=True, separators=(",", ":"))


class StreamWriter:
    """Appends one flushed JSON line per finished mission."""

    def __init__(self, path: Path, header: dict[str, Any], append: bool = False) -> None:
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        self._fh: IO[str] = open(path, "a" if append else "w", encoding="utf-8")  # noqa: SIM115
        if not append:
            self._line({"stream": STREAM_KIND, "version": STREAM_VERSION, **header})

    def _line(self, obj: dict[str, Any]) -> None:
        # one write per line, then flush: a kill leaves at most the last line cut short
        self._fh.write(json.dumps(obj, allow_nan=False) + "\n")
        self._fh.flush()

    def write(self, trial: Trial, record: dict[str, Any]) -> None:
        self._line({"trial": trial.to_record(), "record": record})

    def close(self) -> None:
        self._fh.close()


def read_stream(path: Path) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
    """The header and the records by ``trial_key``; ConfigError when the file is not a
    bench stream. A last line cut short is skipped; a later record of a trial wins."""
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise ConfigError(f"--resume: cannot read {path}: {exc.strerror}") from exc
    try:
        header = json.loads(lines[0]) if lines else {}
    except json.JSONDecodeError:
        header = {}
    if header.get("stream") != STREAM_KIND or header.get("version") != STREAM_VERSION:
        raise ConfigError(f"--resume: {path} is not a companion bench stream file")
    records: dict[str, dict[str, Any]] = {}
    for number, line in enumerate(lines[1:], start=2):
        try:
            entry = json.loads(line)
        except json.JSONDecodeError:
            if number == len(lines):
                break  # the line being written when the client died
            raise ConfigError(f"--resume: {path}:{number}: not a JSON line") from None
        records[trial_key(entry["trial"])] = entry["record"]
    return header, records


def resume_records(
    path: Path, trials: Sequence[Trial], header: dict[str, Any]
) -> tuple[dict[int, dict[str, Any]], dict[str, Any]]:
    """The records of ``path`` for these trials, by trial index, and the file's header;
    ConfigError when the file was written for another resolved config (its missions
    would not be these)."""
    old_header, records = read_stream(path)
    if old_header.get("config_sha256") != header["config_sha256"]:
        raise ConfigError(
            f"--resume: {path} was written with config {old_header.get('config_sha256')},"
            f" this run resolves to {header['config_sha256']}"
        )
    found: dict[int, dict[str, Any]] = {}
    for index, trial in enumerate(trials):
        record = records.get(trial_key(trial.to_record()))
        if record is not None:
            found[index] = record
    return found, old_header
