"""The flight log: JSON Lines, one record a line, the same for ``fly`` and ``simulate``.

Every record has ``t`` (mission time, s) and ``type``: ``config`` (first), ``phase``,
``sample``, ``waypoint``, ``estimate``, ``map``, ``failsafe``, ``event`` and last
``summary`` (DESIGN.md, "The flight log"). Lines are flushed as written and the file
is fsync'd at most every ``fsync_interval_s`` (and after the summary, and on close), so
a power cut loses at most that much.

The file I/O runs in a thread of its own: ``write()`` checks and encodes the record on
the caller's thread (the event loop) and queues the line; the thread writes, flushes
and fsyncs, in order. A slow disk (an SD card's fsync can take hundreds of ms) then
delays the log, never the loop's setpoints and failsafe checks
(benchmarks/bench_log_lag.py). A write error is logged once and the rest of the log is
dropped (``error``): losing the log must not stop a landing. ``close()`` waits for
every queued line.

The writer takes its clock from the caller (no clock here): ``fsync`` decisions use
``time.monotonic`` only, never the mission time.
"""

from __future__ import annotations

import json
import logging
import math
import os
import queue
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from types import TracebackType
from typing import IO, Any

import numpy as np

from companion.errors import LogFormatError

log = logging.getLogger(__name__)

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
        self.error: OSError | None = None  # the first write error (the log stops there)
        self._lines: queue.SimpleQueue[tuple[str, bool] | None] = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._drain, name="flight-log", daemon=True)
        self._thread.start()

    def write(self, record_type: str, t: float, **fields: Any) -> None:
        """Write one record ``{"t": t, "type": record_type, **fields}``."""
        if record_type not in RECORD_TYPES:
            raise ValueError(f"unknown flight-log record type {record_type!r}")
        if self._fh is None:
            raise ValueError("flight log is closed")
        line = json_line({"t": float(t), "type": record_type, **fields}) + "\n"
        self._lines.put((line, record_type == "summary"))  # the summary is fsync'd at once
        if record_type == "summary":
            self.summary_written = True

    def _drain(self) -> None:
        """The writer thread: every queued line, in order, until ``close()``'s None."""
        while True:
            item = self._lines.get()
            if item is None:
                self._write_lines([], durable=True)
                return
            batch = [item]
            while True:  # whatever else is queued goes in the same write and flush
                try:
                    more = self._lines.get_nowait()
                except queue.Empty:
                    break
                if more is None:
                    self._write_lines(batch, durable=True)
                    return
                batch.append(more)
            self._write_lines(batch, durable=any(sync for _, sync in batch))

    def _write_lines(self, batch: list[tuple[str, bool]], *, durable: bool) -> None:
        fh = self._fh
        if fh is None or self.error is not None:
            return
        try:
            fh.write("".join(line for line, _ in batch))
            fh.flush()
            now = time.monotonic()
            if durable or now - self._last_fsync >= self._fsync_interval_s:
                os.fsync(fh.fileno())
                self._last_fsync = now
        except OSError as exc:
            self.error = exc
            log.error(
                "flight log %s: write failed (%s); the rest of the log is lost", self.path, exc
            )

    def close(self) -> None:
        """Write every queued line and fsync (in the writer thread, waited for), close."""
        if self._fh is None:
            return
        self._lines.put(None)
        self._thread.join()
        fh, self._fh = self._fh, None
        fh.close()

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
