"""``companion sitl`` as a process: up line, a mavsdk client connects, SIGINT/SIGTERM stop it."""

from __future__ import annotations

import asyncio
import os
import signal
import subprocess
import sys
import time
from typing import Any

import pytest


def _start(client_port: int, port: int, *extra: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "companion.cli",
            "sitl",
            "--port",
            str(port),
            "--client-port",
            str(client_port),
            "--gcs-port",
            "0",
            "--speed-factor",
            "5",
            "--status-interval-s",
            "0.5",
            "--faults",
            "loss=5",
            *extra,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )


def _wait_for_line(proc: subprocess.Popen[str], prefix: str, timeout_s: float) -> str:
    assert proc.stdout is not None
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if line.startswith(prefix):
            return line
        if not line and proc.poll() is not None:
            break
    raise AssertionError(f"no {prefix!r} line; stderr: {proc.stderr.read() if proc.stderr else ''}")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_companion_sitl_serves_a_client_and_stops_cleanly_on_signal(
    sitl_env: Any, sig: signal.Signals
) -> None:
    client_port, port = sitl_env.free_udp_port(), sitl_env.free_udp_port()
    proc = _start(client_port, port)
    try:
        up = _wait_for_line(proc, "sitl: up", 30.0)
        assert f"udpin://127.0.0.1:{client_port}" in up and "loss=5" in up

        async def connect() -> bool:
            async with sitl_env.client(f"udpin://127.0.0.1:{client_port}") as c:
                return bool(await c.wait_until(c.telemetry.health_all_ok, bool, 10.0))

        assert asyncio.run(connect())
        _wait_for_line(proc, "sitl: t=", 5.0)
        t0 = time.monotonic()
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=10.0)
        stop_s = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    assert "sitl: stopped" in out
    assert "Traceback" not in err
    assert stop_s < 5.0


def test_companion_sitl_rejects_a_bad_fault_spec_with_exit_2(sitl_env: Any) -> None:
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "companion.cli",
            "sitl",
            "--faults",
            "loss=abc",
            "--client-port",
            str(sitl_env.free_udp_port()),
            "--port",
            "0",
        ],
        capture_output=True,
        text=True,
        timeout=30.0,
    )
    assert proc.returncode == 2
    assert "loss=abc" in proc.stderr


def test_companion_sitl_plays_arducopter_with_the_rates_it_is_given(sitl_env: Any) -> None:
    """``--autopilot ardupilot --stream-rate ...``: mavsdk finds an ArduPilot (real ArduCopter
    SITL: "autopilot ARDUPILOT, MULTICOPTER") and, with the measured SR0_* set, healthy."""
    client_port, port = sitl_env.free_udp_port(), sitl_env.free_udp_port()
    rates = [
        f"--stream-rate={g}"
        for g in (
            "RAW_SENS=2",
            "EXT_STAT=2",
            "RC_CHAN=2",
            "POSITION=10",
            "EXTRA1=10",
            "EXTRA2=10",
            "EXTRA3=2",
        )
    ]
    proc = _start(client_port, port, "--autopilot", "ardupilot", "--cold-start-s", "2", *rates)
    try:
        up = _wait_for_line(proc, "sitl: up", 30.0)
        assert "autopilot ardupilot" in up

        async def connect() -> tuple[bool, str]:
            async with sitl_env.client(f"udpin://127.0.0.1:{client_port}") as c:
                ok = bool(await c.wait_until(c.telemetry.health_all_ok, bool, 10.0))
                return ok, (await c.telemetry.flight_mode()).name

        assert asyncio.run(connect()) == (True, "STABILIZED")  # ArduCopter boots in STABILIZE
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=10.0)
        assert "sitl: stopped" in out
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    assert "Traceback" not in err


def test_companion_sitl_rejects_a_bad_stream_rate_with_exit_2(sitl_env: Any) -> None:
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "companion.cli",
            "sitl",
            "--autopilot",
            "ardupilot",
            "--stream-rate",
            "BOGUS=3",
            "--client-port",
            str(sitl_env.free_udp_port()),
            "--port",
            "0",
        ],
        capture_output=True,
        text=True,
        timeout=30.0,
    )
    assert proc.returncode == 2
    assert "BOGUS" in proc.stderr
