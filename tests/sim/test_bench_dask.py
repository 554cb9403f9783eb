"""``companion bench --dask``: the same missions as one process, a worker killed mid-sweep,
Ctrl-C and --resume, the stream file. The clusters are LocalClusters of worker processes
on 127.0.0.1 (no dashboard, free ports)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pytest

from companion.cli import main
from companion.config import default_config_path
from sim.bench_dask import dask_client
from sim.bench_stream import read_stream

CONFIG = str(default_config_path())
# 20 missions: exp1 x 2 planners x 2 swept gamma values x 5 seeds
BENCH = ["bench", "--config", CONFIG, "--scenarios", "exp1", "--planners", "isa-lmls,gs",
         "--sweep", "planner.gamma_m=0.2,0.3", "--trials", "5", "--first-seed", "10"]  # fmt: skip
N_MISSIONS = 20
WAIT_S = 240.0  # a generous bound for a busy machine; nothing here asserts speed


def _records(stream: Path) -> dict[str, dict[str, Any]]:
    return read_stream(stream)[1]


@pytest.fixture(scope="module")
def serial(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The 20 missions with --workers 1: the rows document and the stream's records."""
    out = tmp_path_factory.mktemp("serial") / "rows.json"
    assert main([*BENCH, "--workers", "1", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["complete"] is True and doc["trials_done"] == N_MISSIONS
    return {"doc": doc, "records": _records(out.with_suffix(".jsonl"))}


def test_a_local_cluster_of_two_flies_the_same_missions_as_one_process(
    serial: dict[str, Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "dask.json"
    assert main([*BENCH, "--dask", "local:2", "--json", str(out)]) == 0
    err = capsys.readouterr().err
    assert "2 workers (2 threads)" in err and "20/20 trials" in err
    doc = json.loads(out.read_text())
    assert (doc["dask"], doc["dask_workers"], doc["workers"]) == ("local:2", 2, None)
    assert doc["dask_scheduler"].startswith("tcp://127.0.0.1:")
    # every mission's record, bit for bit, and the rows in the same order
    assert doc["rows"] == serial["doc"]["rows"]
    assert _records(out.with_suffix(".jsonl")) == serial["records"]
    assert len(serial["records"]) == N_MISSIONS
    # the sweep: one row per value, the same seeds in each, a config hash per row
    rows = doc["rows"]
    assert [(r["planner"], r["sweep"]) for r in rows] == [
        (p, {"planner.gamma_m": g}) for p in ("isa-lmls", "gs") for g in (0.2, 0.3)
    ]
    assert len({r["config_sha256"] for r in rows}) == 2  # the planner is not in the config
    assert rows[0]["config_sha256"] != doc["config_sha256"]  # gamma 0.2 is not the default
    assert rows[1]["config_sha256"] == doc["config_sha256"]  # qball.toml has gamma_m = 0.3
    for row in rows:
        assert [t["seed"] for t in row["trials_detail"]] == list(range(10, 15))


def _kill_a_worker_mid_run(pids: dict[str, int], stream: Path, killed: dict[str, Any]) -> None:
    """Once the first mission is in the stream file, SIGKILL one worker process."""
    deadline = time.monotonic() + WAIT_S
    while time.monotonic() < deadline:
        if stream.exists() and len(stream.read_text().splitlines()) >= 2:  # header + one
            address, pid = sorted(pids.items())[0]
            os.kill(pid, signal.SIGKILL)
            killed.update(address=address, pid=pid)
            return
        time.sleep(0.02)


def test_a_worker_killed_mid_sweep_is_replaced_and_the_sweep_completes(
    serial: dict[str, Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "rows.json"
    stream = out.with_suffix(".jsonl")
    killed: dict[str, Any] = {}
    with dask_client("local:2") as client:
        address = client.cluster.scheduler_address
        pids = client.run(os.getpid)  # the worker processes (the nannies stay)
        assert len(pids) == 2 and os.getpid() not in pids.values()
        killer = threading.Thread(target=_kill_a_worker_mid_run, args=(pids, stream, killed))
        killer.start()
        try:
            rc = main([*BENCH, "--dask", address, "--json", str(out)])
        finally:
            killer.join(timeout=WAIT_S)
        assert killed, "no worker was killed"
        with pytest.raises(ProcessLookupError):
            os.kill(killed["pid"], 0)  # the process is gone
        # the worker died with missions in flight; the scheduler ran them elsewhere
        removed = [
            msg
            for _, msg in client.get_events(killed["address"])
            if msg.get("action") == "remove-worker"
        ]
        lost = {key for msg in removed for key in msg["processing-tasks"]}
        assert any(key.startswith("bench-mission-") for key in lost)
    assert rc == 0
    doc = json.loads(out.read_text())
    assert doc["complete"] is True and doc["dask"] == address
    assert doc["rows"] == serial["doc"]["rows"]
    assert _records(stream) == serial["records"]


def _interrupt_after(
    args: list[str], stream: Path, missions: int
) -> subprocess.CompletedProcess[str]:
    """``companion`` with args, Ctrl-C (SIGINT to its process group, as a terminal does)
    once the stream holds ``missions`` missions."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "companion.cli", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    deadline = time.monotonic() + WAIT_S
    while time.monotonic() < deadline and proc.poll() is None:
        if stream.exists() and len(stream.read_text().splitlines()) >= 1 + missions:
            os.killpg(proc.pid, signal.SIGINT)
            break
        time.sleep(0.02)
    out, err = proc.communicate(timeout=WAIT_S)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


@pytest.mark.parametrize("runner", [["--workers", "2"], ["--dask", "local:2"]])
def test_ctrl_c_writes_the_missions_done_and_resume_runs_only_the_rest(
    runner: list[str], serial: dict[str, Any], tmp_path: Path
) -> None:
    # the isa-lmls half of the 20 missions (the serial run's first two rows)
    bench = [*BENCH, "--planners", "isa-lmls", *runner]
    n_missions = N_MISSIONS // 2
    expected = {k: r for k, r in serial["records"].items() if '"planner":"isa-lmls"' in k}
    assert len(expected) == n_missions
    out = tmp_path / "rows.json"
    stream = out.with_suffix(".jsonl")
    stopped = _interrupt_after([*bench, "--json", str(out)], stream, 2)
    assert stopped.returncode == 130, stopped.stderr
    assert "interrupted:" in stopped.stderr and "Traceback" not in stopped.stderr
    doc = json.loads(out.read_text())
    kept = _records(stream)
    assert doc["complete"] is False and 2 <= doc["trials_done"] < n_missions
    # the rows are those of the missions in the stream, each as one process flew it
    assert doc["trials_done"] == len(kept) == sum(r["trials"] for r in doc["rows"])
    assert all(expected[key] == record for key, record in kept.items())

    resumed = subprocess.run(
        [sys.executable, "-m", "companion.cli", *bench, "--json", str(out), "--resume"],
        capture_output=True, text=True, timeout=WAIT_S,
    )  # fmt: skip
    assert resumed.returncode == 0, resumed.stderr
    assert f"{len(kept)} of {n_missions} missions from" in resumed.stderr
    doc = json.loads(out.read_text())
    assert doc["complete"] is True and doc["rows"] == serial["doc"]["rows"][:2]
    assert _records(stream) == expected
    # the stream kept the first run's lines and got only the missing missions
    assert len(stream.read_text().splitlines()) == 1 + n_missions


def test_without_the_cluster_extra_the_plain_bench_runs_and_dask_says_what_to_install(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    for name in ("dask", "distributed"):
        monkeypatch.setitem(sys.modules, name, None)  # `import dask` raises ImportError
    args = ["bench", "--config", CONFIG, "--scenarios", "exp1", "--planners", "gs",
            "--trials", "1"]  # fmt: skip
    assert main([*args, "--json", str(tmp_path / "rows.json")]) == 0
    capsys.readouterr()
    assert main([*args, "--dask", "local:2"]) == 2
    err = capsys.readouterr().err
    assert "--dask needs dask and distributed" in err and "[cluster]" in err
    assert "Traceback" not in err


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--dask", "local:0"], "local:N with N >= 1"),
        (["--dask", "local:two"], "local:N with N >= 1"),
        (["--dask", "local:2", "--workers", "2"], "exclude each other"),
        (["--resume"], "--resume needs --stream FILE or --json FILE"),
    ],
)
def test_bad_cluster_usage_exits_2_with_a_message(
    extra: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["bench", "--config", CONFIG, "--scenarios", "exp1", "--planners", "gs",
            "--trials", "1", *extra]  # fmt: skip
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
