"""The fault matrix: the real app against the SITL stand-in at 5x, one fault at a time.

Every run is two processes, as in the field: ``companion sitl`` (the stand-in, with the
fault's ``--faults`` spec, ``--param``s, live faults on its stdin and its true state as a
JSON status line every 0.2 s of wall time) and ``companion fly`` (the app, gas and wind
from the stand-in over MAVLink, so the stand-in's sensor faults reach it). Live faults,
signals and kills wait for the app's log to reach the survey phase, then ``delay_s`` of
wall time. Each fault flies three seeded missions (exp1 seed 1, exp2 seed 2, exp3 seed 3).

Durations are given in the clock the app's failsafe for them runs on: link cuts in wall
seconds (``telemetry_loss_s`` is wall time; the stand-in's window is ``speed x`` that in
simulated time), sensor faults in mission (simulated) seconds.

A run is ``ok`` when it ended landed or holding (the stand-in's true state once the app
has exited: on the ground and disarmed, or armed in the air in HOLD/POSCTL and still),
the vehicle was never more than ``failsafe.geofence_tolerance_m`` outside the arena, the
app wrote a summary and its log is complete (every line a record, the summary last) and
nothing printed a traceback. Two faults cannot be judged so, and say so in ``judge``:
the app killed (no summary can be written: the log must read up to its last complete
line and the stand-in's own failsafe, ``COM_OBL_RC_ACT=4``, must land the vehicle), and
the stand-in killed (no vehicle to be landed: the app must end commanding a landing, with
its summary and a complete log).

    .venv/bin/python benchmarks/faults.py --json [--jobs 2] [--faults cut_2s,sigterm]
        [--missions 3] [--keep DIR]

One JSON line per fault: fault, runs, ok, landed, holding, geofence_exits,
median_error_m, the per-run outcomes, commit and config hash.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import math
import os
import signal
import socket
import statistics
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from companion.commands.check_config import config_toml
from companion.config import Config, default_config_path, load_config
from companion.errors import LogFormatError
from companion.flight_log import iter_records
from companion.provenance import provenance

SPEED_FACTOR = 5.0
STATUS_INTERVAL_S = 0.2
RUN_TIMEOUT_S = 300.0  # wall: a run still going after this is killed and not ok
SETTLE_S = 1.5  # wall, after the app exits: the stand-in's state is read this late
MISSIONS = (("exp1", 1), ("exp2", 2), ("exp3", 3))
HOLD_MODES = ("HOLD", "POSCTL")


@dataclass(frozen=True)
class Fault:
    name: str
    what: str
    spec: str = ""  # --faults, from the stand-in's start
    live: str = ""  # a control line for the stand-in, at the survey + delay_s
    signal_app: signal.Signals | None = None
    kill_sitl: bool = False
    params: tuple[str, ...] = ()  # --param NAME=VALUE for the stand-in
    delay_s: float = 2.0  # wall, after the survey began
    judge: str = "landed or holding, inside the fence, summary, complete log"


K = SPEED_FACTOR
FAULTS = (
    Fault("none", "no fault (the baseline)"),
    Fault("loss_10", "10 % of the datagrams lost, each direction, whole flight", "loss=10"),
    Fault("loss_30", "30 % of the datagrams lost, each direction, whole flight", "loss=30"),
    Fault("latency_100ms", "100 ms added to every datagram, whole flight", "latency_ms=100"),
    Fault("latency_300ms", "300 ms added to every datagram, whole flight", "latency_ms=300"),
    Fault("cut_2s", "no datagram for 2 s of wall time", live=f"cut duration_s={2 * K:g}"),
    Fault("cut_10s", "no datagram for 10 s of wall time", live=f"cut duration_s={10 * K:g}"),
    Fault("glitch_0.5m", "the position estimate jumps 0.5 m north", live="glitch north_m=0.5"),
    Fault("gas_dropout_5s", "no gas message for 5 s", live="gas_dropout duration_s=5"),
    Fault("gas_nan_5s", "the gas reading is NaN for 5 s", live="gas_nan duration_s=5"),
    Fault("gas_stuck_10s", "the gas reading frozen for 10 s", live="gas_stuck duration_s=10"),
    Fault("wind_missing", "no WIND_COV from the survey on", live="wind_missing"),
    Fault("battery_drain_x5", "the battery drains 5x faster, whole flight", "drain=5"),
    Fault("offboard_rejected_2", "the first two OFFBOARD requests refused", "reject_offboard=2"),
    Fault("arm_rejected_2", "the first two arm requests refused", "reject_arm=2"),
    Fault(
        "offboard_loss",
        "setpoints dropped for 10 s: PX4's offboard-loss failsafe (POSCTL)",
        live="drop_setpoints duration_s=10",
    ),
    Fault("pilot_takeover", "a pilot switches to POSCTL", live="pilot_takeover mode=POSCTL"),
    Fault("sigterm", "SIGTERM to the app (on_signal = land)", signal_app=signal.SIGTERM),
    Fault("sigusr1", "SIGUSR1 to the app (emergency stop)", signal_app=signal.SIGUSR1),
    Fault(
        "sitl_sigkill",
        "SIGKILL of the stand-in mid-flight",
        kill_sitl=True,
        judge="no vehicle left: the app ends commanding a landing, summary, complete log",
    ),
    Fault(
        "app_sigkill",
        "SIGKILL of the app mid-flight; the stand-in has COM_OBL_RC_ACT=4 (offboard loss: land)",
        signal_app=signal.SIGKILL,
        params=("COM_OBL_RC_ACT=4",),
        judge="the log reads up to its last complete line; the stand-in's failsafe lands",
    ),
)


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def matrix_config() -> Config:
    """The Qball mission with gas and wind from the stand-in over MAVLink."""
    return load_config(default_config_path()).with_overrides(
        sensors={"gas": "mavlink", "wind": "mavlink"}
    )


@dataclass
class Run:
    fault: Fault
    scenario: str
    seed: int
    dir: Path
    track: list[dict[str, Any]] = field(default_factory=list)  # the stand-in's status lines
    sitl_lines: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    app_rc: int | None = None
    timed_out: bool = False


def _log_path(run_dir: Path) -> Path | None:
    logs = sorted(run_dir.glob("flight-*.jsonl"))
    return logs[0] if logs else None


def _log_phases(path: Path | None) -> list[str]:
    if path is None:
        return []
    try:
        return [r["phase"] for r in iter_records(path) if r["type"] == "phase"]
    except LogFormatError:
        return []


async def _read_sitl(proc: asyncio.subprocess.Process, run: Run) -> None:
    assert proc.stdout is not None
    while line := await proc.stdout.readline():
        text = line.decode("utf-8", "replace").strip()
        if text.startswith("{"):
            with contextlib.suppress(json.JSONDecodeError):
                run.track.append(json.loads(text))
        elif text:
            run.sitl_lines.append(text)


async def _wait_line(run: Run, prefix: str, timeout_s: float) -> bool:
    with contextlib.suppress(TimeoutError):
        async with asyncio.timeout(timeout_s):
            while not any(line.startswith(prefix) for line in run.sitl_lines):
                await asyncio.sleep(0.05)
            return True
    return False


async def _stop(proc: asyncio.subprocess.Process, sig: signal.Signals = signal.SIGTERM) -> None:
    if proc.returncode is None:
        with contextlib.suppress(ProcessLookupError):
            proc.send_signal(sig)
        try:
            async with asyncio.timeout(15.0):
                await proc.wait()
        except TimeoutError:
            with contextlib.suppress(ProcessLookupError):
                proc.kill()
            await proc.wait()


async def fly_once(run: Run, cfg: Config) -> None:
    """One flight of ``run.fault``: start both processes, apply the fault, collect."""
    f = run.fault
    run.dir.mkdir(parents=True, exist_ok=True)
    client_port = free_udp_port()
    run_cfg = cfg.with_overrides(
        vehicle={"connection_url": f"udpin://127.0.0.1:{client_port}"},
        scenario={"name": run.scenario, "seed": run.seed},
        logging={"log_dir": str(run.dir)},
    )
    config_path = run.dir / "config.toml"
    config_path.write_text(config_toml(run_cfg), encoding="utf-8")
    py = [sys.executable, "-m", "companion.cli"]
    sitl_cmd = [
        *py, "sitl", "--config", str(config_path), "--scenario", run.scenario,
        "--seed", str(run.seed), "--speed-factor", f"{SPEED_FACTOR:g}",
        "--client-port", str(client_port), "--port", "0", "--gcs-port", "0",
        "--status-interval-s", f"{STATUS_INTERVAL_S:g}", "--status-json", "--control-stdin",
        "--faults", f.spec,
    ]  # fmt: skip
    for p in f.params:
        sitl_cmd += ["--param", p]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    with open(run.dir / "sitl.stderr", "wb") as sitl_err, open(run.dir / "app.stderr", "wb") as err:
        sitl = await asyncio.create_subprocess_exec(
            *sitl_cmd, stdin=asyncio.subprocess.PIPE, stdout=asyncio.subprocess.PIPE,
            stderr=sitl_err, env=env,
        )  # fmt: skip
        reader = asyncio.create_task(_read_sitl(sitl, run))
        app: asyncio.subprocess.Process | None = None
        try:
            if not await _wait_line(run, "sitl: up", 60.0):
                run.notes.append("the stand-in did not come up")
                return
            app = await asyncio.create_subprocess_exec(
                *py, "fly", "--config", str(config_path), "--scenario", run.scenario, "--json",
                stdout=asyncio.subprocess.PIPE, stderr=err, env=env,
            )  # fmt: skip
            app_out = asyncio.create_task(app.communicate())
            await _apply_fault(run, sitl, app)
            try:
                async with asyncio.timeout(RUN_TIMEOUT_S):
                    await app_out
            except TimeoutError:
                run.timed_out = True
                run.notes.append(f"the app was still running after {RUN_TIMEOUT_S:g} s")
                app.kill()
                await app_out
            run.app_rc = app.returncode
            if f.signal_app is signal.SIGKILL:
                await _wait_settled(run, 90.0)
            elif sitl.returncode is None:
                await asyncio.sleep(SETTLE_S)
        finally:
            if app is not None and app.returncode is None:
                app.kill()
                await app.wait()
            await _stop(sitl)
            reader.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await reader


async def _apply_fault(
    run: Run, sitl: asyncio.subprocess.Process, app: asyncio.subprocess.Process
) -> None:
    f = run.fault
    if not (f.live or f.signal_app or f.kill_sitl):
        return
    deadline = time.monotonic() + 120.0
    while "survey" not in _log_phases(_log_path(run.dir)):
        if app.returncode is not None or time.monotonic() > deadline:
            run.notes.append("the survey never began: the fault was not applied")
            return
        await asyncio.sleep(0.1)
    await asyncio.sleep(f.delay_s)
    if app.returncode is not None:
        run.notes.append("the app ended before the fault")
        return
    if f.live:
        assert sitl.stdin is not None
        sitl.stdin.write((f.live + "\n").encode())
        await sitl.stdin.drain()
        if not await _wait_line(run, "sitl: injected", 10.0):
            run.notes.append(f"the stand-in did not confirm {f.live!r}")
    if f.signal_app is not None:
        app.send_signal(f.signal_app)
    if f.kill_sitl:
        sitl.kill()


async def _wait_settled(run: Run, timeout_s: float) -> None:
    """After the app was killed: until the stand-in's vehicle is down and disarmed."""
    with contextlib.suppress(TimeoutError):
        async with asyncio.timeout(timeout_s):
            while not (run.track and _is_landed(run.track[-1])):
                await asyncio.sleep(0.2)
    await asyncio.sleep(SETTLE_S)


def _is_landed(s: dict[str, Any]) -> bool:
    return bool(s["landed_state"] == "ON_GROUND" and not s["armed"])


def _is_holding(track: list[dict[str, Any]]) -> bool:
    """Armed in the air in a holding mode, and still over the last second of wall time."""
    if not track:
        return False
    last = track[-1]
    recent = track[-int(1.0 / STATUS_INTERVAL_S) :]
    moved = max(math.hypot(s["x_m"] - last["x_m"], s["y_m"] - last["y_m"]) for s in recent)
    return bool(
        last["armed"]
        and last["landed_state"] == "IN_AIR"
        and last["mode"] in HOLD_MODES
        and moved < 0.05
    )


def geofence_exits(track: list[dict[str, Any]], cfg: Config) -> int:
    """How often the true position went more than the fence tolerance outside the arena."""
    a, tol = cfg.arena, cfg.failsafe.geofence_tolerance_m
    exits, outside = 0, False
    for s in track:
        x, y = s["x_m"], s["y_m"]
        out = (
            x < a.x_min_m - tol or x > a.x_max_m + tol or y < a.y_min_m - tol or y > a.y_max_m + tol
        )
        if out and not outside:
            exits += 1
        outside = out
    return exits


def _read_log(path: Path | None) -> tuple[list[dict[str, Any]], str | None]:
    """The records and, if the log is not complete, why (a cut last line included)."""
    if path is None:
        return [], "no flight log"
    data = path.read_bytes()
    complete_lines = data.count(b"\n")
    try:
        records = list(iter_records(path))
    except LogFormatError as exc:
        return [], f"bad log: {exc}"
    if not data.endswith(b"\n") and data:
        return records, f"the last line is cut short ({len(records)} records read)"
    if len(records) != complete_lines:
        return records, "blank lines in the log"
    return records, None


def judge(run: Run, cfg: Config) -> dict[str, Any]:
    """One run's outcome (see the module docstring for ``ok``)."""
    f = run.fault
    records, log_problem = _read_log(_log_path(run.dir))
    summary = records[-1] if records and records[-1]["type"] == "summary" else None
    tracebacks = [
        name
        for name in ("app.stderr", "sitl.stderr")
        if b"Traceback" in (run.dir / name).read_bytes()
    ]
    track = run.track
    landed = bool(track) and _is_landed(track[-1]) and not f.kill_sitl
    holding = _is_holding(track) and not f.kill_sitl
    exits = geofence_exits(track, cfg)
    why: list[str] = list(run.notes)
    if tracebacks:
        why.append(f"traceback in {', '.join(tracebacks)}")
    if exits:
        why.append(f"{exits} geofence exit(s)")
    if f.signal_app is signal.SIGKILL:
        if log_problem and not log_problem.startswith("the last line is cut"):
            why.append(log_problem)
        if not records or records[0]["type"] != "config":
            why.append("the log does not start with the config")
        if not landed:
            why.append("the stand-in's failsafe did not land the vehicle")
    else:
        if log_problem:
            why.append(log_problem)
        if summary is None:
            why.append("no summary")
        if f.kill_sitl:
            if summary is not None and summary.get("end_action") != "land":
                why.append(f"ended with end_action {summary.get('end_action')}")
        elif not (landed or holding):
            last = track[-1] if track else {}
            why.append(
                f"ended {last.get('mode')} {'armed' if last.get('armed') else 'disarmed'} "
                f"{last.get('landed_state')}"
            )
    error = summary.get("error_m") if summary else None
    return {
        "scenario": run.scenario,
        "seed": run.seed,
        "ok": not why,
        "landed": landed,
        "holding": holding,
        "geofence_exits": exits,
        "status": summary.get("status") if summary else None,
        "stop_reason": summary.get("stop_reason") if summary else None,
        "end_action": summary.get("end_action") if summary else None,
        "failsafes": summary.get("failsafes") if summary else None,
        "error_m": error,
        "app_exit": run.app_rc,
        "final": {k: track[-1][k] for k in ("mode", "armed", "landed_state")} if track else None,
        "why_not": why,
    }


def row(fault: Fault, outcomes: list[dict[str, Any]], prov: dict[str, Any]) -> dict[str, Any]:
    errors = [o["error_m"] for o in outcomes if o["error_m"] is not None]
    return {
        "fault": fault.name,
        "runs": len(outcomes),
        "ok": sum(o["ok"] for o in outcomes),
        "landed": sum(o["landed"] for o in outcomes),
        "holding": sum(o["holding"] for o in outcomes),
        "geofence_exits": sum(o["geofence_exits"] for o in outcomes),
        "median_error_m": round(statistics.median(errors), 4) if errors else None,
        "what": fault.what,
        "judge": fault.judge,
        "outcomes": outcomes,
        **prov,
    }


async def run_matrix(
    faults: list[Fault], missions: int, jobs: int, base_dir: Path, emit: Any
) -> None:
    cfg = matrix_config()
    prov = provenance(cfg)
    gate = asyncio.Semaphore(jobs)

    async def one(run: Run) -> dict[str, Any]:
        async with gate:
            await fly_once(run, cfg)
        return judge(run, cfg)

    # Every run shares the gate (so --jobs 2 keeps two running); rows come out in order.
    tasks = [
        [
            asyncio.create_task(one(Run(fault, sc, seed, base_dir / fault.name / f"{sc}-{seed}")))
            for sc, seed in MISSIONS[:missions]
        ]
        for fault in faults
    ]
    for fault, runs in zip(faults, tasks, strict=True):
        emit(row(fault, list(await asyncio.gather(*runs)), prov))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="one JSON line per fault")
    parser.add_argument("--jobs", type=int, default=1, choices=(1, 2), help="runs at a time")
    parser.add_argument("--faults", default="", help="comma-separated names (default: all)")
    parser.add_argument("--missions", type=int, default=3, choices=(1, 2, 3))
    parser.add_argument("--keep", type=Path, default=None, help="keep the runs' files here")
    args = parser.parse_args()
    by_name = {f.name: f for f in FAULTS}
    names = [n for n in args.faults.split(",") if n] or list(by_name)
    unknown = [n for n in names if n not in by_name]
    if unknown:
        parser.error(f"unknown fault(s) {', '.join(unknown)}; known: {', '.join(by_name)}")

    def emit(r: dict[str, Any]) -> None:
        if args.json:
            print(json.dumps(r), flush=True)
        else:
            bad = [o["why_not"] for o in r["outcomes"] if not o["ok"]]
            print(
                f"{r['fault']:<20} ok {r['ok']}/{r['runs']}  landed {r['landed']}  "
                f"holding {r['holding']}  exits {r['geofence_exits']}  "
                f"median error {r['median_error_m']}  {bad or ''}",
                flush=True,
            )

    with contextlib.ExitStack() as stack:
        base = args.keep or Path(stack.enter_context(tempfile.TemporaryDirectory()))
        asyncio.run(run_matrix([by_name[n] for n in names], args.missions, args.jobs, base, emit))
    return 0


if __name__ == "__main__":
    sys.exit(main())
