"""Fly ``companion fly`` (a real process, as a user runs it) against a real autopilot.

``FlyRun`` starts the app with a config written for the autopilot, follows its flight
log as it is written (the phase records, timed on the test's ``time.monotonic`` clock so
they line up with the ground truth), and on the way out measures the true speed and
height over SEARCH (the survey and seek phases) from ``TruthTrack``. ``row()`` is the
benchmark table's line; ``record_row`` appends it to ``PLUME_SEEKER_REAL_SITL_RESULTS``
(JSON Lines) when that is set.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

from companion.config import default_config_path
from tests.real_sitl.autopilots import RealAutopilot

COMPANION = [sys.executable, "-m", "companion.cli"]
SEARCH_PHASES = ("survey", "seek")


def write_config(
    path: Path, overrides: dict[str, str], additions: dict[str, dict[str, str]] | None = None
) -> Path:
    """config/qball.toml with ``key = value`` lines replaced (each must exist once) and
    ``additions`` (``{section: {key: value}}``) set at the top of their sections."""
    text = default_config_path().read_text(encoding="utf-8")
    for key, value in overrides.items():
        text, n = re.subn(rf"(?m)^{re.escape(key)} = [^#\n]*", f"{key} = {value}  ", text)
        if n != 1:
            raise KeyError(f"{key} is not once in {default_config_path()}")
    for section, keys in (additions or {}).items():
        lines = "".join(f"{k} = {v}\n" for k, v in keys.items())
        header = rf"(?m)^(\[{re.escape(section)}\][^\n]*\n)"

        def add_after(m: re.Match[str], add: str = lines) -> str:
            return m[1] + add

        text, n = re.subn(header, add_after, text)
        if n != 1:
            raise KeyError(f"[{section}] is not once in {default_config_path()}")
    path.write_text(text, encoding="utf-8")
    return path


class FlyRun:
    """One ``companion fly`` process against ``autopilot``."""

    def __init__(
        self,
        autopilot: RealAutopilot,
        config: Path,
        log_dir: Path,
        scenario: str,
        label: str,
    ) -> None:
        self.autopilot = autopilot
        self.log_dir = log_dir
        self.scenario = scenario
        self.label = label
        self.phase_times: list[tuple[float, str]] = []
        self.stdout = ""
        self.stderr = ""
        self.returncode: int | None = None
        log_dir.mkdir(parents=True, exist_ok=True)
        self._before = set(log_dir.glob("flight-*.jsonl"))
        self._stop = threading.Event()
        self.t_start = time.monotonic()
        self.t_end = self.t_start
        self.proc = subprocess.Popen(
            [
                *COMPANION,
                "fly",
                "--config",
                str(config),
                "--scenario",
                scenario,
                "--json",
                "--log-dir",
                str(log_dir),
                "--connection-url",
                autopilot.app_url,
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        self._tail = threading.Thread(target=self._follow_log, name="real-sitl-log", daemon=True)
        self._tail.start()

    def _log_file(self) -> Path | None:
        new = sorted(set(self.log_dir.glob("flight-*.jsonl")) - self._before)
        return new[-1] if new else None

    def _follow_log(self) -> None:
        offset = 0
        buf = ""
        while not self._stop.is_set():
            path = self._log_file()
            if path is not None:
                with path.open(encoding="utf-8") as f:
                    f.seek(offset)
                    chunk = f.read()
                    offset = f.tell()
                buf += chunk
                *lines, buf = buf.split("\n")
                now = time.monotonic()
                for line in lines:
                    if '"type":"phase"' in line:
                        self.phase_times.append((now, json.loads(line)["phase"]))
            time.sleep(0.05)

    def phase_seen(self, phase: str) -> bool:
        return any(p == phase for _, p in self.phase_times)

    def wait_phase(self, phase: str, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while not self.phase_seen(phase):
            if self.proc.poll() is not None:
                raise AssertionError(f"companion fly exited before {phase}: {self.stderr_tail()}")
            if time.monotonic() > deadline:
                raise AssertionError(f"no {phase} phase within {timeout_s:g} s")
            time.sleep(0.05)

    def sigterm(self) -> None:
        self.proc.send_signal(signal.SIGTERM)

    def finish(self, timeout_s: float) -> None:
        try:
            self.stdout, self.stderr = self.proc.communicate(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.stdout, self.stderr = self.proc.communicate()
        self.t_end = time.monotonic()
        self.returncode = self.proc.returncode
        time.sleep(0.2)
        self._stop.set()
        self._tail.join(timeout=2.0)

    def stderr_tail(self, n: int = 1500) -> str:
        return self.stderr[-n:]

    def summary(self) -> dict[str, Any] | None:
        lines = self.stdout.strip().splitlines()
        if not lines:
            return None
        try:
            parsed = json.loads(lines[-1])
        except json.JSONDecodeError:
            return None
        return parsed if isinstance(parsed, dict) else None

    def records(self) -> list[dict[str, Any]]:
        path = self._log_file()
        if path is None:
            return []
        out = []
        for line in path.read_text(encoding="utf-8").splitlines():
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:
                continue
        return out

    def search_window(self) -> tuple[float, float] | None:
        starts = [t for t, p in self.phase_times if p in SEARCH_PHASES]
        if not starts:
            return None
        ends = [t for t, p in self.phase_times if p not in SEARCH_PHASES and t > starts[0]]
        return starts[0], ends[0] if ends else self.t_end

    def row(self) -> dict[str, Any]:
        s = self.summary() or {}
        window = self.search_window()
        stats = None if window is None else self.autopilot.truth.stats(*window)
        last = self.autopilot.truth.last()
        monitor = self.autopilot.monitor
        row: dict[str, Any] = {
            "autopilot": self.autopilot.name,
            "run": self.label,
            "scenario": self.scenario,
            "rc": self.returncode,
            "status": s.get("status"),
            "stop_reason": s.get("stop_reason"),
            "error_m": s.get("error_m"),
            "waypoints": s.get("waypoints"),
            "time_s": s.get("time_s"),
            "failsafes": s.get("failsafes"),
            "end_action": s.get("end_action"),
            "wall_s": self.t_end - self.t_start,
            "phases": [p for _, p in self.phase_times],
            "search_s": None if window is None else window[1] - window[0],
            "final_true_height_m": None if last is None else last.height_m,
            "armed_after": None if monitor is None else monitor.armed,
            "stderr_tail": None if s else self.stderr_tail(600),
        }
        row.update(stats.to_record() if stats is not None else {})
        return row

    def write_truth(self, path: Path) -> None:
        """The ground truth over the run as CSV (t from the app's start, the phase then)."""
        phase_times = sorted(self.phase_times)
        with path.open("w", encoding="utf-8") as f:
            f.write("t_s,phase,north_m,east_m,height_m,speed_mps,vd_mps\n")
            for s in self.autopilot.truth.between(self.t_start, self.t_end):
                phase = next((p for t, p in reversed(phase_times) if t <= s.t), "")
                f.write(
                    f"{s.t - self.t_start:.3f},{phase},{s.north_m:.3f},{s.east_m:.3f},"
                    f"{s.height_m:.3f},{s.speed_mps:.3f},{s.vd_mps:.3f}\n"
                )


def record_row(row: dict[str, Any], run: FlyRun | None = None) -> None:
    """Print the row; with ``PLUME_SEEKER_REAL_SITL_RESULTS`` append it there (and write
    the run's ground truth beside it, ``<results>.<autopilot>-<run>.csv``)."""
    out = os.environ.get("PLUME_SEEKER_REAL_SITL_RESULTS")
    if out:
        with open(out, "a", encoding="utf-8") as f:
            f.write(json.dumps(row, default=str) + "\n")
        if run is not None:
            run.write_truth(Path(f"{out}.{row['autopilot']}-{row['run']}.csv"))
    print(json.dumps(row, default=str))
