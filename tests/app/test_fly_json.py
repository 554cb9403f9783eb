"""``companion fly --json``: the last line on stdout is the summary, valid JSON, always.

A flight that never saw an autopilot has NaN in its summary (no battery was ever
reported); it must print as ``null``, not end in ``ValueError: Out of range float values``.
"""

from __future__ import annotations

import json
import math
import socket
import subprocess
import sys
from pathlib import Path

from companion.flight_log import json_line

COMPANION = [sys.executable, "-m", "companion.cli"]


def unserved_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def test_json_line_writes_nan_and_inf_as_null_and_numpy_as_numbers() -> None:
    import numpy as np

    line = json_line({"a": math.nan, "b": [math.inf, 1.5], "c": np.float64(2.0), "d": None})
    assert json.loads(line) == {"a": None, "b": [None, 1.5], "c": 2.0, "d": None}


def test_fly_json_with_no_autopilot_ends_with_the_summary_as_valid_json(tmp_path: Path) -> None:
    config = tmp_path / "mission.toml"
    config.write_text(
        '[vehicle]\nconnect_timeout_s = 0.5\n[sensors]\ngas = "mavlink"\nwind = "constant"\n',
        encoding="utf-8",
    )
    log_dir = tmp_path / "flights"
    proc = subprocess.run(
        [
            *COMPANION,
            "fly",
            "--config",
            str(config),
            "--json",
            "--log-dir",
            str(log_dir),
            "--connection-url",
            f"udpin://127.0.0.1:{unserved_udp_port()}",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 1, proc.stderr[-3000:]
    assert "Traceback" not in proc.stderr, proc.stderr[-3000:]
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert summary["status"] == "failed"
    assert "no autopilot heartbeat" in summary["stop_reason"]
    assert summary["battery_left"] is None  # NaN: never reported
    (log,) = log_dir.glob("flight-*.jsonl")
    last = json.loads(log.read_text(encoding="utf-8").splitlines()[-1])
    assert last["type"] == "summary" and last["stop_reason"] == summary["stop_reason"]
