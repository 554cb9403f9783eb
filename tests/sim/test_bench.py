"""``companion bench`` and sim.bench: rows, workers, JSON, bad usage."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from companion.cli import main
from companion.config import default_config_path, load_config
from sim.bench import aggregate, make_trials, run_trials

QBALL = load_config(default_config_path())
CONFIG = str(default_config_path())
ROW_FIELDS = {
    "scenario", "planner", "wind", "trials", "success_rate", "median_error_m", "p90_error_m",
    "median_time_s", "median_waypoints", "mean_battery_left", "mean_utility", "trials_detail",
}  # fmt: skip


def test_two_workers_give_the_same_rows_as_one(tmp_path: Path) -> None:
    args = ["bench", "--config", CONFIG, "--scenarios", "exp2", "--planners", "gs,isa-lmls",
            "--winds", "variant", "--trials", "2"]  # fmt: skip
    one, two = tmp_path / "one.json", tmp_path / "two.json"
    assert main([*args, "--workers", "1", "--json", str(one)]) == 0
    assert main([*args, "--workers", "2", "--json", str(two)]) == 0
    rows_one = json.loads(one.read_text())["rows"]
    rows_two = json.loads(two.read_text())["rows"]
    assert rows_one == rows_two
    assert [(r["planner"], r["wind"]) for r in rows_one] == [
        ("gs", "variant"),
        ("isa-lmls", "variant"),
    ]


def test_rows_carry_design_md_fields_and_the_trials(capsys: pytest.CaptureFixture[str]) -> None:
    trials = make_trials(["exp1", "random"], ["sa"], [None], 2)
    rows = aggregate(trials, run_trials(QBALL, trials))
    assert [r["scenario"] for r in rows] == ["exp1", "random"]
    for row in rows:
        assert row.keys() >= ROW_FIELDS
        assert row["trials"] == 2 and len(row["trials_detail"]) == 2
        assert [t["seed"] for t in row["trials_detail"]] == [0, 1]
        errors = sorted(t["error_m"] for t in row["trials_detail"])
        assert row["median_error_m"] == pytest.approx(sum(errors) / 2)
        successes = [t["error_m"] <= 0.10 for t in row["trials_detail"]]
        assert row["success_rate"] == pytest.approx(sum(successes) / 2)


def test_bench_prints_a_table_and_states_the_utility_weights(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "json" / "rows.json"
    rc = main(["bench", "--config", CONFIG, "--scenarios", "exp3", "--planners", "ts",
               "--trials", "1", "--json", str(out)])  # fmt: skip
    captured = capsys.readouterr()
    assert rc == 0
    assert "exp3" in captured.out and "ts" in captured.out and "success" in captured.out
    assert "eqs. 17-20" in captured.out
    assert "1/1 trials" in captured.err  # the progress bar
    doc = json.loads(out.read_text())
    assert doc["utility_weights"]["eta_ec"] > doc["utility_weights"]["eta_ds"]
    assert len(doc["rows"]) == 1


@pytest.mark.parametrize(
    "extra",
    [
        ["--scenarios", "exp9", "--planners", "gs", "--trials", "1"],
        ["--scenarios", "exp1", "--planners", "astar", "--trials", "1"],
        ["--scenarios", "exp1", "--planners", "gs", "--winds", "storm", "--trials", "1"],
        ["--scenarios", "exp1", "--planners", "gs", "--trials", "0"],
        ["--scenarios", "exp1", "--planners", "gs", "--trials", "1", "--workers", "0"],
    ],
)
def test_bad_usage_exits_2_with_a_message(
    extra: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["bench", "--config", CONFIG, *extra]) == 2
    err = capsys.readouterr().err
    assert "companion bench:" in err and "Traceback" not in err
