"""Planners side by side from ``companion bench`` JSONs: tables and one picture (issue 13).

Reads any number of bench JSON documents (``companion bench --json``), pools their rows
by planner and world, and writes

- a Markdown table per (planner, world) over all its cells: missions, success, median
  and p90 error, median mission time, median path length, mean battery left, and the
  worst cell's success;
- a Markdown matrix of success per cell (world, scenario, wind, wind direction) with a
  column per planner, the best of each row in bold;
- one picture: success against median mission time, a point per planner and world,
  a bar down to the worst cell's success.

It prints one JSON line with the pooled figures and every document's commit and config
hash (a figure is only as good as what produced it). It runs no mission.

    .venv/bin/python benchmarks/compare_planners.py docs/benchmarks/data/wild/*.json \\
        --markdown out/planners.md --png docs/planner_comparison.png
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

#: The planners in the order of the tables (others follow, sorted).
PLANNER_ORDER = ("surge-lmls", "isa-lmls", "isa", "infotaxis", "sai", "surge-cast")
SCENARIO_ORDER = ("exp1", "exp2", "exp3", "random")
WIND_ORDER = ("constant", "gusty", "variant")


@dataclass(frozen=True)
class Cell:
    world: str
    scenario: str
    wind: str
    direction: str

    def label(self) -> str:
        scenario = "random+rdir" if self.direction == "random" else self.scenario
        return f"{self.world} · {scenario} · {self.wind}"

    def key(self) -> tuple[int, int, int, int]:
        def rank(value: str, order: Sequence[str]) -> int:
            return order.index(value) if value in order else len(order)

        return (
            rank(self.world, ("builtin", "filament")),
            rank(self.direction, ("towards-start", "random")),
            rank(self.scenario, SCENARIO_ORDER),
            rank(self.wind, WIND_ORDER),
        )


@dataclass
class Pooled:
    """One planner's trials in one world, over every cell read."""

    errors_m: list[float]
    successes: list[bool]
    times_s: list[float]
    paths_m: list[float]
    battery_left: list[float]
    cell_success: dict[Cell, float]

    @property
    def success(self) -> float:
        return sum(self.successes) / len(self.successes)

    def worst_cell(self) -> tuple[Cell, float]:
        cell = min(self.cell_success, key=lambda c: (self.cell_success[c], c.key()))
        return cell, self.cell_success[cell]


def read_documents(paths: Iterable[Path]) -> list[dict[str, Any]]:
    docs = []
    for path in paths:
        try:
            doc = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise SystemExit(f"compare_planners: cannot read {path}: {exc}") from exc
        if not isinstance(doc, dict) or "rows" not in doc:
            raise SystemExit(f"compare_planners: {path} is not a companion bench JSON")
        doc["_path"] = str(path)
        docs.append(doc)
    return docs


def _cell_of(row: dict[str, Any]) -> Cell:
    return Cell(
        row["world"], row["scenario"], row["wind"], row.get("wind_direction", "towards-start")
    )


def pool(
    docs: Sequence[dict[str, Any]],
) -> tuple[dict[tuple[str, str], Pooled], dict[Cell, dict[str, float]]]:
    """(planner, world) -> Pooled, and cell -> planner -> success rate."""
    pooled: dict[tuple[str, str], Pooled] = {}
    matrix: dict[Cell, dict[str, float]] = defaultdict(dict)
    for doc in docs:
        for row in doc["rows"]:
            if row.get("sweep"):
                continue  # a sweep's rows are variants of one planner, not peers
            cell, planner = _cell_of(row), row["planner"]
            if planner in matrix[cell]:
                raise SystemExit(f"compare_planners: {planner} {cell.label()} appears twice")
            trials = row["trials_detail"]
            p = pooled.setdefault((planner, cell.world), Pooled([], [], [], [], [], {}))
            for t in trials:
                p.errors_m.append(math.inf if t["error_m"] is None else float(t["error_m"]))
                p.successes.append(bool(t["success"]))
                p.times_s.append(float(t["time_s"]))
                p.paths_m.append(float(t["path_m"]))
                p.battery_left.append(float(t["battery_left"]))
            rate = sum(bool(t["success"]) for t in trials) / len(trials)
            p.cell_success[cell] = rate
            matrix[cell][planner] = rate
    return pooled, dict(matrix)


def planners_of(pooled: dict[tuple[str, str], Pooled]) -> list[str]:
    names = {planner for planner, _ in pooled}
    return [p for p in PLANNER_ORDER if p in names] + sorted(names - set(PLANNER_ORDER))


def summary_table(pooled: dict[tuple[str, str], Pooled]) -> str:
    lines = [
        "| planner | world | missions | success | median / p90 error (cm) | median time (s)"
        " | median path (m) | mean battery left | worst cell |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for planner in planners_of(pooled):
        for world in ("builtin", "filament"):
            p = pooled.get((planner, world))
            if p is None:
                continue
            cell, worst = p.worst_cell()
            err = np.asarray(p.errors_m)
            lines.append(
                f"| {planner} | {world} | {len(p.successes)} | {100 * p.success:.0f} %"
                f" | {100 * np.median(err):.1f} / {100 * np.percentile(err, 90):.1f}"
                f" | {statistics.median(p.times_s):.0f} | {statistics.median(p.paths_m):.1f}"
                f" | {statistics.fmean(p.battery_left):.2f}"
                f" | {100 * worst:.0f} % ({cell.label().split(' · ', 1)[1]}) |"
            )
    return "\n".join(lines)


def success_matrix(matrix: dict[Cell, dict[str, float]], planners: Sequence[str]) -> str:
    lines = [
        "| world · scenario · wind | " + " | ".join(planners) + " |",
        "| --- |" + " --- |" * len(planners),
    ]
    for cell in sorted(matrix, key=Cell.key):
        rates = matrix[cell]
        best = max(rates.values())
        cols = []
        for planner in planners:
            if planner not in rates:
                cols.append("-")
                continue
            text = f"{100 * rates[planner]:.0f}"
            cols.append(f"**{text}**" if rates[planner] == best else text)
        lines.append(f"| {cell.label()} | " + " | ".join(cols) + " |")
    return "\n".join(lines)


def draw(pooled: dict[tuple[str, str], Pooled], png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from companion.report.palette import OKABE_ITO

    colours = dict(
        zip(
            PLANNER_ORDER,
            (
                OKABE_ITO[c]
                for c in (
                    "vermillion",
                    "blue",
                    "sky_blue",
                    "bluish_green",
                    "orange",
                    "reddish_purple",
                )
            ),
            strict=True,
        )
    )
    markers = {"builtin": "o", "filament": "s"}
    fig, ax = plt.subplots(figsize=(7.5, 5.0), dpi=130)
    labelled: set[str] = set()
    for (planner, world), p in sorted(pooled.items()):
        t = statistics.median(p.times_s)
        s = 100 * p.success
        _, worst = p.worst_cell()
        colour = colours.get(planner, OKABE_ITO["grey"])
        ax.errorbar(
            t, s, yerr=[[s - 100 * worst], [0.0]], fmt=markers.get(world, "^"), color=colour,
            markersize=8, capsize=3, markeredgecolor="black", markeredgewidth=0.6,
        )  # fmt: skip
        if planner not in labelled:  # one legend entry per planner (the colour)
            labelled.add(planner)
            ax.plot([], [], "o", color=colour, markeredgecolor="black", label=planner)
    ax.set_xlabel("median mission time (s, simulated)")
    ax.set_ylabel("success, error ≤ 0.10 m (%, all cells pooled)")
    ax.set_ylim(0, 102)
    ax.set_title("Planners on the same seeds: success against time\n"
                 "● built-in plume   ■ filament plume   bar: down to the worst cell",
                 fontsize=10)  # fmt: skip
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8, title="planner", title_fontsize=8)
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("json_files", nargs="+", type=Path, help="companion bench JSONs")
    parser.add_argument("--markdown", type=Path, help="write the two tables here")
    parser.add_argument("--png", type=Path, help="write the picture here")
    args = parser.parse_args(argv)
    docs = read_documents(args.json_files)
    pooled, matrix = pool(docs)
    planners = planners_of(pooled)
    text = summary_table(pooled) + "\n\n" + success_matrix(matrix, planners) + "\n"
    if args.markdown:
        args.markdown.parent.mkdir(parents=True, exist_ok=True)
        args.markdown.write_text(text)
    else:
        sys.stdout.write(text)
    if args.png:
        draw(pooled, args.png)
    figures = {
        f"{planner}/{world}": {
            "missions": len(p.successes),
            "success": round(p.success, 4),
            "median_time_s": round(statistics.median(p.times_s), 1),
            "worst_cell_success": round(p.worst_cell()[1], 4),
        }
        for (planner, world), p in sorted(pooled.items())
    }
    sources = [
        {"file": d["_path"], "commit": d.get("commit"), "config_sha256": d.get("config_sha256"),
         "first_seed": d.get("first_seed"), "trials_per_cell": d.get("trials_per_cell")}
        for d in docs
    ]  # fmt: skip
    print(json.dumps({"bench": "compare_planners", "figures": figures, "sources": sources}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
