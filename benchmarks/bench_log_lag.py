"""What writing the flight log costs the event loop when the disk is slow.

A flight writes about 25 records a second (10 Hz samples, maps, estimates, events) and
fsyncs every ``logging.fsync_interval_s``. On an SD card a single fsync can take
hundreds of milliseconds; if it runs on the event loop, setpoints and failsafe checks
wait for it. Here the loop writes records at ``--rate-hz`` for ``--seconds`` while a
probe (``LoopLagMonitor``, 10 ms) measures how late the loop runs its timers; ``fsync``
is made slow by ``--fsync-ms`` (a sleep before the real fsync, in whatever thread calls
it), since a slow device cannot be made on a shared machine without root.

    .venv/bin/python benchmarks/bench_log_lag.py --json [--fsync-ms 200]

One JSON line: the loop lag's p50 / p99 / max (ms), the records written, fsyncs done and
in which threads they ran.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from companion.flight_log import FlightLogWriter, read_log
from companion.mission.loop_lag import LoopLagMonitor
from companion.provenance import commit


def slow_fsync(delay_s: float, threads: set[str]) -> Any:
    real = os.fsync

    def fsync(fd: int) -> None:
        threads.add(threading.current_thread().name)
        time.sleep(delay_s)
        real(fd)

    return fsync


async def measure(path: Path, rate_hz: float, seconds: float) -> dict[str, Any]:
    probe = LoopLagMonitor(interval_s=0.01)
    probe_task = asyncio.create_task(probe.run())
    record = {"x": 1.234, "y": 0.567, "reading": 0.42, "detection": False, "wind_u": 0.05}
    n = int(rate_hz * seconds)
    started = time.monotonic()
    with FlightLogWriter(path, fsync_interval_s=1.0) as log:
        log.write("config", 0.0, config={})
        for i in range(n):
            log.write("sample", i / rate_hz, **record)
            await asyncio.sleep(max(0.0, started + (i + 1) / rate_hz - time.monotonic()))
        probe_task.cancel()
        log.write("summary", seconds, status="completed")
    return {
        "records": len(read_log(path)),
        "loop_lag_p50_ms": probe.percentile_ms(50.0),
        "loop_lag_p99_ms": probe.percentile_ms(99.0),
        "loop_lag_max_ms": probe.percentile_ms(100.0),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate-hz", type=float, default=25.0)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--fsync-ms", type=float, default=200.0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    threads: set[str] = set()
    os.fsync = slow_fsync(args.fsync_ms / 1000.0, threads)  # every caller of os.fsync
    with tempfile.TemporaryDirectory() as tmp:
        result = asyncio.run(measure(Path(tmp) / "flight.jsonl", args.rate_hz, args.seconds))
    result.update(
        rate_hz=args.rate_hz,
        seconds=args.seconds,
        fsync_ms=args.fsync_ms,
        fsync_threads=sorted(threads),
        commit=commit(),
    )
    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key:18} {value}")


if __name__ == "__main__":
    main()
