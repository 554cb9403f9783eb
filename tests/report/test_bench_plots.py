"""What ``companion bench --out DIR`` writes: box plots and the table as Markdown and CSV."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.image import imread

from companion.config import default_config_path, load_config
from companion.report.bench_plots import (
    TABLE_COLUMNS,
    build_bench_figure,
    trial_values,
    write_bench_outputs,
)


@pytest.fixture(scope="module")
def real_rows() -> list[dict[str, Any]]:
    """Rows of a real small bench: sim.bench in-process, 2 planners x 2 winds x 2 seeds."""
    from sim.bench import aggregate, make_trials, run_trials

    cfg = load_config(default_config_path())
    trials = make_trials(["exp1"], ["gs", "isa-lmls"], ["constant", "variant"], 2)
    rows: list[dict[str, Any]] = aggregate(trials, run_trials(cfg, trials))
    return rows


def test_real_bench_rows_give_box_plots_and_tables(
    real_rows: list[dict[str, Any]], tmp_path: Path
) -> None:
    written = write_bench_outputs(real_rows, tmp_path, note="U = eqs. 17-20")
    png = tmp_path / "bench_boxplots.png"
    assert png in written
    image = imread(png)
    assert image.shape[1] >= 900 and image.shape[0] >= 400
    assert float(image[..., :3].std()) > 0.05
    with open(tmp_path / "bench_table.csv", newline="") as fh:
        table = list(csv.DictReader(fh))
    assert [(r["planner"], r["wind"]) for r in table] == [
        (r["planner"], r["wind"]) for r in real_rows
    ]
    assert all(trial_values(r, "time_s").size == r["trials"] for r in real_rows)


def built_rows(scenarios: list[str], seed: int = 3) -> list[dict[str, Any]]:
    """Bench rows shaped as DESIGN.md says, with seeded per-trial values."""
    rng = np.random.default_rng(seed)
    rows = []
    for scenario in scenarios:
        for planner in ("gs", "sa", "ts", "isa", "isa-lmls"):
            for wind in ("constant", "variant"):
                trials = [
                    {
                        "seed": s,
                        "error_m": float(abs(rng.normal(0.04, 0.04))),
                        "utility": float(rng.normal(1.0, 0.2)),
                        "time_s": float(rng.normal(60.0, 8.0)),
                        "success": True,
                    }
                    for s in range(12)
                ]
                errors = np.array([t["error_m"] for t in trials])
                rows.append(
                    {
                        "scenario": scenario,
                        "planner": planner,
                        "wind": wind,
                        "trials": 12,
                        "success_rate": float(np.mean(errors <= 0.1)),
                        "median_error_m": float(np.median(errors)),
                        "p90_error_m": float(np.quantile(errors, 0.9)),
                        "median_time_s": float(np.median([t["time_s"] for t in trials])),
                        "median_waypoints": 21.0,
                        "mean_battery_left": 0.7,
                        "mean_utility": float(np.mean([t["utility"] for t in trials])),
                        "trials_detail": trials,
                    }
                )
    return rows


def test_bench_outputs_are_box_plots_and_both_tables(tmp_path: Path) -> None:
    rows = built_rows(["exp1"])
    written = write_bench_outputs(rows, tmp_path / "out")
    assert sorted(p.name for p in written) == [
        "bench_boxplots.png",
        "bench_table.csv",
        "bench_table.md",
    ]
    image = imread(tmp_path / "out" / "bench_boxplots.png")
    assert image.shape[1] >= 900 and image.shape[0] >= 400
    assert float(image[..., :3].std()) > 0.05


def test_several_scenarios_add_one_plot_each(tmp_path: Path) -> None:
    written = write_bench_outputs(built_rows(["exp1", "random"]), tmp_path)
    names = {p.name for p in written}
    assert {"bench_boxplots_exp1.png", "bench_boxplots_random.png"} <= names
    assert all(p.stat().st_size > 10_000 for p in written if p.suffix == ".png")


def test_tables_hold_every_row_without_the_trial_detail(tmp_path: Path) -> None:
    rows = built_rows(["exp1"])
    write_bench_outputs(rows, tmp_path)
    with open(tmp_path / "bench_table.csv", newline="") as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == len(rows)
    assert list(table[0])[: len(TABLE_COLUMNS)] == list(TABLE_COLUMNS)
    assert "trials_detail" not in table[0]
    assert float(table[3]["median_error_m"]) == pytest.approx(rows[3]["median_error_m"])
    markdown = (tmp_path / "bench_table.md").read_text().splitlines()
    assert len(markdown) == 2 + len(rows)
    assert markdown[2].startswith("| exp1 | gs | constant | 12 |")


def test_trial_values_read_records_and_columns_alike() -> None:
    records = {"trials_detail": [{"error_m": 0.1}, {"error_m": None}, {"error_m": 0.3}]}
    columns = {"trials_detail": {"error_m": [0.1, None, 0.3]}}
    assert trial_values(records, "error_m").tolist() == [0.1, 0.3]
    assert trial_values(columns, "error_m").tolist() == [0.1, 0.3]
    assert trial_values({"planner": "gs"}, "error_m").size == 0


def test_rows_without_trial_detail_still_give_a_table(tmp_path: Path) -> None:
    rows = [{k: v for k, v in r.items() if k != "trials_detail"} for r in built_rows(["exp1"])]
    written = write_bench_outputs(rows, tmp_path)
    assert (tmp_path / "bench_table.md").read_text().count("\n") == 2 + len(rows)
    assert (tmp_path / "bench_boxplots.png") in written


def test_sweep_points_are_boxes_of_their_own(real_rows: list[dict[str, Any]]) -> None:
    swept = [
        {**row, "sweep": {"planner.gamma_m": g}, "sweep_label": f"planner.gamma_m={g}"}
        for g in (0.2, 0.3)
        for row in real_rows
    ]
    labels = [t.get_text() for t in build_bench_figure(swept, "swept").legends[0].get_texts()]
    assert "wind: constant · sweep: planner.gamma_m=0.2" in labels
    assert "wind: variant · sweep: planner.gamma_m=0.3" in labels
    plain = [t.get_text() for t in build_bench_figure(real_rows, "plain").legends[0].get_texts()]
    assert not any("sweep" in label for label in plain)
