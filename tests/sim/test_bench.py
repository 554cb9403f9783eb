"""``companion bench`` and sim.bench: rows, workers, JSON, bad usage."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

from companion.cli import main
from companion.config import default_config_path, load_config
from companion.provenance import commit, config_hash
from sim.bench import _quantile, aggregate, format_table, make_trials, run_trials

QBALL = load_config(default_config_path())
CONFIG = str(default_config_path())
ROW_FIELDS = {
    "scenario", "planner", "wind", "world", "wind_direction", "trials", "success_rate",
    "median_error_m", "p90_error_m", "median_time_s", "median_waypoints", "mean_battery_left",
    "mean_utility", "trials_detail",
}  # fmt: skip


class _Breeze:
    """An external world: a cone of gas around the source in a steady breeze towards +x."""

    def __init__(self, source_xy: tuple[float, float]) -> None:
        self.source_xy = source_xy

    def concentration(self, x: float, y: float, t: float) -> float:
        d = math.hypot(x - self.source_xy[0], y - self.source_xy[1])
        return max(0.0, 4.0 * (1.0 - d))

    def wind(self, x: float, y: float, t: float) -> tuple[float, float]:
        return (0.05, 0.0)


def make_breeze(**kwargs: Any) -> _Breeze:
    return _Breeze(kwargs["source_xy"])


BREEZE = f"{__name__}:make_breeze"  # importable in this process (workers = 1 only)


def test_two_workers_give_the_same_rows_as_one(tmp_path: Path) -> None:
    args = ["bench", "--config", CONFIG, "--scenarios", "exp2", "--planners", "gs,isa-lmls",
            "--winds", "variant", "--wind-directions", "towards-start,random",
            "--trials", "2"]  # fmt: skip
    one, two = tmp_path / "one.json", tmp_path / "two.json"
    assert main([*args, "--workers", "1", "--json", str(one)]) == 0
    assert main([*args, "--workers", "2", "--json", str(two)]) == 0
    rows_one = json.loads(one.read_text())["rows"]
    rows_two = json.loads(two.read_text())["rows"]
    assert rows_one == rows_two
    assert [(r["planner"], r["wind"], r["wind_direction"]) for r in rows_one] == [
        ("gs", "variant", "towards-start"),
        ("gs", "variant", "random"),
        ("isa-lmls", "variant", "towards-start"),
        ("isa-lmls", "variant", "random"),
    ]
    assert {r["world"] for r in rows_one} == {"builtin"}  # the config's own, named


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
        # p90 of two: linear interpolation between the order statistics at 0.9 (n - 1)
        assert row["p90_error_m"] == pytest.approx(errors[0] + 0.9 * (errors[1] - errors[0]))
        assert (row["world"], row["wind_direction"]) == ("builtin", "towards-start")


def test_the_quantile_interpolates_linearly_between_order_statistics() -> None:
    assert _quantile([4.0, 1.0, 3.0, 2.0], 0.9) == pytest.approx(3.7)  # position 2.7
    assert _quantile([5.0, 1.0], 0.5) == pytest.approx(3.0)
    assert _quantile([2.5], 0.9) == 2.5
    assert _quantile([], 0.9) is None
    values = [float(v) for v in range(11)]
    assert _quantile(values, 0.9) == pytest.approx(9.0)
    assert _quantile(values, 0.95) == pytest.approx(9.5)


def test_rows_split_by_world_and_wind_direction_and_every_planner_meets_the_same_worlds() -> None:
    trials = make_trials(
        ["exp1"], ["gs", "sa"], [None], 2,
        worlds=["builtin", BREEZE], directions=["towards-start", "random"],
    )  # fmt: skip
    assert len(trials) == 2 * 2 * 2 * 2
    rows = aggregate(trials, run_trials(QBALL, trials))
    cells = [(r["planner"], r["world"], r["wind_direction"]) for r in rows]
    assert cells == [
        (planner, world, direction)
        for planner in ("gs", "sa")
        for world in ("builtin", BREEZE)
        for direction in ("towards-start", "random")
    ]
    detail: dict[tuple[str, str, str], list[tuple[int, float]]] = {}
    for row in rows:
        assert row.keys() >= ROW_FIELDS and row["trials"] == 2
        trials_seen = [(t["seed"], t["wind_direction_deg"]) for t in row["trials_detail"]]
        assert [seed for seed, _ in trials_seen] == [0, 1]
        for t in row["trials_detail"]:
            assert (t["world"], t["wind_direction"]) == (row["world"], row["wind_direction"])
        if row["wind_direction"] == "towards-start":
            assert all(d == pytest.approx(-135.0) for _, d in trials_seen)
        detail[(row["planner"], row["world"], row["wind_direction"])] = trials_seen
    # the planners (and the worlds) meet the very same scenarios, seed by seed
    for world in ("builtin", BREEZE):
        for direction in ("towards-start", "random"):
            assert detail[("gs", world, direction)] == detail[("sa", world, direction)]
            assert detail[("gs", world, direction)] == detail[("gs", "builtin", direction)]
    random_deg = [d for _, d in detail[("gs", "builtin", "random")]]
    assert random_deg[0] != random_deg[1] and all(0.0 <= d < 360.0 for d in random_deg)
    # the worlds differ: the breeze's cone is not the built-in plume
    builtin_err = [t["error_m"] for t in rows[0]["trials_detail"]]
    breeze_err = [t["error_m"] for t in rows[2]["trials_detail"]]
    assert builtin_err != breeze_err
    table = format_table(rows)
    assert "world" in table.splitlines()[0] and "wind dir" in table.splitlines()[0]
    assert BREEZE in table and "random" in table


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
    # provenance: the commit and the resolved config's hash, and the seeds used
    assert doc["commit"] == commit()
    assert doc["config_sha256"] == config_hash(load_config(CONFIG))
    assert (doc["first_seed"], doc["trials"]) == (0, 1)
    assert (doc["worlds"], doc["wind_directions"]) == (None, None)
    row = doc["rows"][0]
    assert (row["world"], row["wind_direction"]) == ("builtin", "towards-start")


def test_bench_takes_worlds_and_the_singular_wind_direction_option(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "rows.json"
    rc = main(["bench", "--config", CONFIG, "--scenarios", "random", "--planners", "gs",
               "--worlds", f"builtin,{BREEZE}", "--wind-direction", "random",
               "--trials", "1", "--first-seed", "4", "--json", str(out)])  # fmt: skip
    captured = capsys.readouterr()
    assert rc == 0
    doc = json.loads(out.read_text())
    assert [(r["world"], r["wind_direction"]) for r in doc["rows"]] == [
        ("builtin", "random"),
        (BREEZE, "random"),
    ]
    assert doc["worlds"] == ["builtin", BREEZE] and doc["wind_directions"] == ["random"]
    assert (doc["first_seed"], doc["trials"]) == (4, 1)
    assert [t["seed"] for r in doc["rows"] for t in r["trials_detail"]] == [4, 4]
    assert "wind dir" in captured.out and BREEZE in captured.out


@pytest.mark.parametrize(
    "extra",
    [
        ["--scenarios", "exp9", "--planners", "gs", "--trials", "1"],
        ["--scenarios", "exp1", "--planners", "astar", "--trials", "1"],
        ["--scenarios", "exp1", "--planners", "gs", "--winds", "storm", "--trials", "1"],
        ["--scenarios", "exp1", "--planners", "gs", "--trials", "0"],
        ["--scenarios", "exp1", "--planners", "gs", "--trials", "1", "--workers", "0"],
        ["--scenarios", "exp1,exp1", "--planners", "gs", "--trials", "1"],
        ["--scenarios", "exp1", "--planners", "gs,sa,gs", "--trials", "1"],
    ],
)
def test_bad_usage_exits_2_with_a_message(
    extra: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["bench", "--config", CONFIG, *extra]) == 2
    err = capsys.readouterr().err
    assert "companion bench:" in err and "Traceback" not in err


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("--worlds", "builtin,smoke"),
        ("--worlds", "no colon here"),
        ("--worlds", "pkg.mod:"),
        ("--wind-directions", "towards-start,sideways"),
        ("--wind-direction", "upwind"),
    ],
)
def test_bad_worlds_and_wind_directions_exit_2_naming_the_option(
    option: str, value: str, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["bench", "--config", CONFIG, "--scenarios", "exp1", "--planners", "gs",
            "--trials", "1", option, value]  # fmt: skip
    assert main(args) == 2
    err = capsys.readouterr().err
    named = "--worlds" if option == "--worlds" else "--wind-directions"
    assert f"companion bench: {named}:" in err and "Traceback" not in err
    assert "expected" in err


def test_every_bench_option_is_explained_in_the_help(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["bench", "--help"])
    assert exc.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "--worlds WORLDS builtin,filament or package.module:factory" in text
    assert "--wind-directions WIND_DIRECTIONS, --wind-direction WIND_DIRECTIONS" in text
    assert "towards-start,random" in text
