"""The flight log: JSON Lines, one record a line, the same for ``fly`` and ``simulate``.

Every record has ``t`` (mission time, s) and ``type``: ``config`` (first), ``phase``,
``sample``, ``waypoint``, ``estimate``, ``map``, ``failsafe``, ``event`` and last
``summary`` (DESIGN.md, "The flight log"). Lines are flushed as written and the file
is fsync'd at most every ``fsync_interval_s`` (and on close), so a power cut loses at
most that much.

The writer takes its clock from the caller (no clock here): ``fsync`` decisions use
``time.monotonic`` only, never the mission time.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Iterator
from pathlib import Path
from types import TracebackType
from typing import IO, Any

import numpy as np

from companion.errors import LogFormatError

RECORD_TYPES = frozenset(
    {"config", "phase", "sample", "waypoint", "estimate", "map", "failsafe", "event", "summary"}
)


def jsonable(value: Any) -> Any:
    """numpy and float NaN/inf made JSON-safe (NaN and inf become null)."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        return jsonable(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def json_line(record: dict[str, Any]) -> str:
    """One record as strict JSON on one line (NaN and inf as null), as the log writes it.

    ``fly --json``, ``demo --json`` and ``simulate --json`` print their summary with it, so
    the last line on stdout is valid JSON whatever the summary holds (a battery never
    reported is NaN)."""
    return json.dumps(jsonable(record), separators=(",", ":"), allow_nan=False)


class FlightLogWriter:
    """Appends records to one JSONL file; use as a context manager."""

    def __init__(self, path: str | Path, fsync_interval_s: float = 1.0) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh: IO[str] | None = open(self.path, "w", encoding="utf-8")  # noqa: SIM115
        self._fsync_interval_s = fsync_interval_s
        self._last_fsync = time.monotonic()
        self.summary_written = False

    def write(self, record_type: str, t: float, **fields: Any) -> None:
        """Write one record ``{"t": t, "type": record_type, **fields}``."""
        if record_type not in RECORD_TYPES:
            raise ValueError(f"unknown flight-log record type {record_type!r}")
        if self._fh is None:
            raise ValueError("flight log is closed")
        self._fh.write(json_line({"t": float(t), "type": record_type, **fields}) + "\n")
        self._fh.flush()
        if record_type == "summary":
            self.summary_written = True
        now = time.monotonic()
        if record_type == "summary" or now - self._last_fsync >= self._fsync_interval_s:
            os.fsync(self._fh.fileno())
            self._last_fsync = now

    def close(self) -> None:
        if self._fh is not None:
            self._fh.flush()
            os.fsync(self._fh.fileno())
            self._fh.close()
            self._fh = None

    def __enter__(self) -> FlightLogWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def iter_records(
    path: str | Path, *, tolerate_truncated_tail: bool = True
) -> Iterator[dict[str, Any]]:
    """Yield the records of a log, checking each line.

    A last line cut short (a power loss mid-write) is skipped when
    ``tolerate_truncated_tail``; any other bad line raises ``LogFormatError`` naming
    the file and line number.
    """
    p = Path(path)
    try:
        fh = open(p, encoding="utf-8")  # noqa: SIM115
    except FileNotFoundError as exc:
        raise LogFormatError(f"{p}: no such file") from exc
    except OSError as exc:
        raise LogFormatError(f"{p}: cannot read: {exc.strerror}") from exc
    with fh:
        number = 0
        try:
            for number, line in enumerate(fh, start=1):
                if not line.strip():
                    continue
                try:
                    record = json.loads(line)
                except json.JSONDecodeError as exc:
                    # Only the very last line can lack its newline: one cut short mid-write.
                    if tolerate_truncated_tail and not line.endswith("\n"):
                        return
                    raise LogFormatError(f"{p}:{number}: not a JSON record ({exc.msg})") from exc
                if not isinstance(record, dict):
                    raise LogFormatError(f"{p}:{number}: a record must be a JSON object")
                if "type" not in record or "t" not in record:
                    raise LogFormatError(f"{p}:{number}: record lacks 't' or 'type'")
                if record["type"] not in RECORD_TYPES:
                    raise LogFormatError(f"{p}:{number}: unknown record type {record['type']!r}")
                record["_line"] = number
                yield record
        except UnicodeDecodeError as exc:
            # the file is decoded in blocks, so only "after the last good line" is exact
            raise LogFormatError(f"{p}: not UTF-8 text after line {number}") from exc


def read_log(path: str | Path) -> list[dict[str, Any]]:
    """All records of a log (see ``iter_records``); the first must be ``config``."""
    records = list(iter_records(path))
    if not records:
        raise LogFormatError(f"{path}: the log holds no records")
    if records[0]["type"] != "config":
        raise LogFormatError(f"{path}:{records[0]['_line']}: the first record must be 'config'")
    return records
