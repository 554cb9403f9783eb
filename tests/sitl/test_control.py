"""``companion sitl`` driven from another process: --control-stdin, --status-json, --param."""

from __future__ import annotations

import json
import selectors
import signal
import subprocess
import sys
import time
from typing import Any

import pytest

from sim.sitl.control import apply_control_line, parse_control_line
from tests.sitl.conftest import free_udp_port


def test_control_lines_parse_into_a_fault_and_its_arguments() -> None:
    assert parse_control_line("cut duration_s=50\n") == ("cut", {"duration_s": 50.0})
    assert parse_control_line("pilot_takeover mode=POSCTL  # the pilot") == (
        "pilot_takeover",
        {"mode": "POSCTL"},
    )
    assert parse_control_line("   ") is None
    assert parse_control_line("# only a comment") is None
    with pytest.raises(ValueError, match="key=value"):
        parse_control_line("cut 50")


def test_a_bad_control_line_is_answered_and_never_raises() -> None:
    calls: list[tuple[str, dict[str, Any]]] = []

    def inject(fault: str, **kw: Any) -> None:
        if fault == "bogus":
            raise ValueError("unknown fault 'bogus'")
        calls.append((fault, kw))

    assert (
        apply_control_line("gas_nan duration_s=5", inject) == "sitl: injected gas_nan duration_s=5"
    )
    assert apply_control_line("bogus", inject) == "sitl: cannot inject: unknown fault 'bogus'"
    assert apply_control_line("cut =3", inject).startswith("sitl: cannot inject: ")
    assert apply_control_line("", inject) == ""
    assert calls == [("gas_nan", {"duration_s": 5.0})]


def _sitl(*extra: str) -> subprocess.Popen[str]:
    cmd = [
        sys.executable, "-m", "companion.cli", "sitl", "--speed-factor", "5", "--port", "0",
        "--client-port", str(free_udp_port()), "--gcs-port", "0", *extra,
    ]  # fmt: skip
    return subprocess.Popen(
        cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def _lines_until(proc: subprocess.Popen[str], done: Any, timeout_s: float) -> list[str]:
    """stdout lines until ``done(line)`` holds (or the time is up: AssertionError)."""
    assert proc.stdout is not None
    lines: list[str] = []
    deadline = time.monotonic() + timeout_s
    with selectors.DefaultSelector() as sel:
        sel.register(proc.stdout, selectors.EVENT_READ)
        while time.monotonic() < deadline:
            if sel.select(timeout=0.2):
                line = proc.stdout.readline()
                if not line:
                    break
                lines.append(line.strip())
                if done(line.strip()):
                    return lines
    raise AssertionError(f"no such line within {timeout_s} s; got {lines[-5:]}")


def test_faults_injected_on_stdin_change_the_vehicle_and_the_status_is_json() -> None:
    with _sitl("--control-stdin", "--status-json", "--status-interval-s", "0.2") as proc:
        assert proc.stdin is not None and proc.stdout is not None
        try:
            _lines_until(proc, lambda line: line.startswith("sitl: up"), 60.0)
            proc.stdin.write("pilot_takeover mode=POSCTL\nno_such_fault\n")
            proc.stdin.flush()
            lines = _lines_until(proc, lambda line: "cannot inject" in line, 10.0)
            assert "sitl: injected pilot_takeover mode=POSCTL" in lines
            statuses = [
                json.loads(line)
                for line in _lines_until(proc, lambda line: '"POSCTL"' in line, 10.0)
                if line.startswith("{")
            ]
            assert statuses[-1]["mode"] == "POSCTL" and statuses[-1]["armed"] is False
            assert {"sim_time_s", "x_m", "y_m", "landed_state"} <= set(statuses[-1])
            proc.stdin.close()  # the end of the control input does not stop the stand-in
            time.sleep(0.5)
            assert proc.poll() is None
        finally:
            proc.send_signal(signal.SIGTERM)
            proc.wait(timeout=20.0)
        assert proc.returncode == 0 and "sitl: stopped" in proc.stdout.read()


def test_a_bad_param_option_exits_2_naming_it() -> None:
    for param, words in (("COM_OBL_RC_ACT=9", "COM_OBL_RC_ACT"), ("COM_OBL_RC_ACT", "NAME=NUMBER")):
        with _sitl("--param", param) as proc:
            _, err = proc.communicate(timeout=60.0)
        assert proc.returncode == 2
        assert words in err and "Traceback" not in err
