"""What ``companion bench --out DIR`` writes: box plots (the paper's Figs. 3–4) and tables.

``write_bench_outputs(rows, out_dir)`` takes the bench rows (DESIGN.md: one per
scenario × planner × wind, with the per-trial values under ``trials_detail``) and writes

- ``bench_boxplots.png``: utility, error and mission time per planner, one box per
  wind (and per world and wind direction when the rows differ in them), all scenarios
  pooled; plus ``bench_boxplots_<scenario>.png`` per scenario when there are several;
- ``bench_table.md`` and ``bench_table.csv``: the rows without ``trials_detail``.

``trials_detail`` may be a list of per-trial records (``[{"error_m": ..}, ..]``) or
columns (``{"error_m": [..], ..}``); a trial's metric that is missing or null is left
out of that box.
"""

from __future__ import annotations

import csv
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.font_manager import FontProperties
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import FuncFormatter

from companion.report.palette import OKABE_ITO

TABLE_COLUMNS = (
    "scenario",
    "planner",
    "wind",
    "trials",
    "success_rate",
    "median_error_m",
    "p90_error_m",
    "median_time_s",
    "median_waypoints",
    "mean_battery_left",
    "mean_utility",
)
BOX_METRICS = (
    ("utility", "utility (eqs. 17–20)"),
    ("error_m", "error to source (m)"),
    ("time_s", "mission time (s)"),
)
# One box per value of these: the wind, and the world, the wind direction (mode) and the
# config sweep point when the rows differ in them (``companion bench --worlds`` /
# ``--wind-directions`` / ``--sweep``)
SERIES_KEYS = (
    ("wind", "wind"),
    ("world", "world"),
    ("wind_direction", "wind dir"),
    ("sweep_label", "sweep"),
)
SUCCESS_ERROR_M = 0.10  # rows without their own success_radius_m (the Qball's)


def _success_radius(rows: Sequence[Mapping[str, Any]]) -> float:
    """The rows' success radius (5 % of their arena's side), else SUCCESS_ERROR_M."""
    for r in rows:
        radius = r.get("success_radius_m")
        if isinstance(radius, int | float) and radius > 0.0:
            return float(radius)
    return SUCCESS_ERROR_M


ERROR_FLOOR_M = 1e-3  # a log error axis starts no lower than 1 mm
WIND_COLOURS = (
    OKABE_ITO["sky_blue"],
    OKABE_ITO["vermillion"],
    OKABE_ITO["bluish_green"],
    OKABE_ITO["orange"],
    OKABE_ITO["reddish_purple"],
    OKABE_ITO["blue"],
    OKABE_ITO["yellow"],
)


def trial_values(row: Mapping[str, Any], metric: str) -> np.ndarray:
    """The finite per-trial values of ``metric`` in one bench row (may be empty)."""
    detail = row.get("trials_detail")
    raw: Iterable[Any]
    if isinstance(detail, Mapping):
        column = detail.get(metric, [])
        raw = column if isinstance(column, list | tuple) else []
    elif isinstance(detail, list | tuple):
        raw = (t.get(metric) for t in detail if isinstance(t, Mapping))
    else:
        raw = []
    values = [float(v) for v in raw if _finite(v)]
    return np.array(values, dtype=float)


def _finite(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _ordered(values: Iterable[Any]) -> list[str]:
    return list(dict.fromkeys(str(v) for v in values))


def _plain_number(value: float, _pos: int | None = None) -> str:
    return f"{value:g}"


def _two_and_five(value: float, _pos: int | None = None) -> str:
    """Label the 2× and 5× minor ticks of a log axis (0.02, 0.05, 0.2, ...)."""
    if value <= 0:
        return ""
    mantissa = value / 10.0 ** math.floor(math.log10(value) + 1e-9)
    return f"{value:g}" if round(mantissa) in (2, 5) else ""


def _series_keys(rows: Sequence[Mapping[str, Any]]) -> list[tuple[str, str]]:
    """The wind, plus the world, the wind direction and the sweep point when the rows
    differ in them."""
    first, *rest = SERIES_KEYS
    return [first] + [(k, t) for k, t in rest if len({str(r.get(k)) for r in rows}) > 1]


def _series_of(row: Mapping[str, Any], keys: Sequence[tuple[str, str]]) -> str:
    return " · ".join(f"{title}: {row.get(key)}" for key, title in keys)


def _wants_log_scale(rows: Sequence[Mapping[str, Any]]) -> bool:
    """Errors spanning more than ~1.5 decades (and all positive) read better on log axes."""
    values = np.concatenate([trial_values(r, "error_m") for r in rows] or [np.empty(0)])
    if values.size < 2 or np.any(values <= 0.0):
        return False
    return bool(np.quantile(values, 0.95) / np.quantile(values, 0.05) > 30.0)


def _draw_metric(
    ax: Axes,
    rows: Sequence[Mapping[str, Any]],
    metric: str,
    label: str,
    planners: list[str],
    winds: list[str],
    keys: Sequence[tuple[str, str]] = SERIES_KEYS[:1],
) -> None:
    width = 0.8 / max(len(winds), 1)
    for w_index, wind in enumerate(winds):
        data, positions = [], []
        for p_index, planner in enumerate(planners):
            chosen = [
                r for r in rows if str(r.get("planner")) == planner and _series_of(r, keys) == wind
            ]
            values = np.concatenate([trial_values(r, metric) for r in chosen] or [np.empty(0)])
            if values.size:
                data.append(values)
                positions.append(p_index - 0.4 + width * (w_index + 0.5))
        if not data:
            continue
        colour = WIND_COLOURS[w_index % len(WIND_COLOURS)]
        ax.boxplot(
            data,
            positions=positions,
            widths=width * 0.85,
            patch_artist=True,
            manage_ticks=False,
            boxprops={"facecolor": colour, "edgecolor": "black", "alpha": 0.85},
            medianprops={"color": "black", "linewidth": 1.6},
            whiskerprops={"color": "black"},
            capprops={"color": "black"},
            flierprops={
                "marker": "o",
                "markersize": 3,
                "markerfacecolor": colour,
                "markeredgecolor": "black",
                "markeredgewidth": 0.4,
            },
        )
    if metric == "error_m":
        ax.axhline(_success_radius(rows), color="0.3", ls="--", lw=1.0, zorder=1.5)
        if _wants_log_scale(rows):
            # Successes (cm) and failures (m) on one axis: a linear one flattens the former.
            ax.set_yscale("log")
            ax.set_ylim(bottom=max(ax.get_ylim()[0], ERROR_FLOOR_M))
            ax.yaxis.set_major_formatter(FuncFormatter(_plain_number))
            ax.yaxis.set_minor_formatter(FuncFormatter(_two_and_five))
            label = label.replace("(m)", "(m, log scale)")
    ax.set_xticks(range(len(planners)), planners)
    ax.set_xlim(-0.6, len(planners) - 0.4)
    ax.set_xlabel("planner")
    ax.set_ylabel(label)
    ax.grid(axis="y", color="0.9")
    ax.set_axisbelow(True)


def build_bench_figure(
    rows: Sequence[Mapping[str, Any]], title: str, note: str | None = None
) -> Figure:
    """Three panels (utility, error, time), planners along x, one box per wind (and per
    world and wind direction when the rows differ in them).

    ``note`` (e.g. the utility's weights) goes under the legend.
    """
    planners = _ordered(r.get("planner") for r in rows)
    keys = _series_keys(rows)
    winds = _ordered(_series_of(r, keys) for r in rows)
    fig = Figure(
        figsize=(min(16.0, max(9.0, 2.0 + 0.9 * len(planners) * 3)), 5.0),
        dpi=100,
        layout="constrained",
    )
    axes = fig.subplots(1, len(BOX_METRICS))
    for ax, (metric, label) in zip(axes, BOX_METRICS, strict=True):
        _draw_metric(ax, rows, metric, label, planners, winds, keys)
    handles: list[Artist] = [
        Patch(fc=WIND_COLOURS[i % len(WIND_COLOURS)], ec="black", label=w)
        for i, w in enumerate(winds)
    ]
    radius = _success_radius(rows)
    handles.append(
        Line2D([], [], color="0.3", ls="--", lw=1.0, label=f"success: error ≤ {radius:.2f} m")
    )
    longest = max(len(str(h.get_label())) for h in handles)
    legend = fig.legend(
        handles=handles,
        loc="outside lower center",
        # as many columns as fit the figure's width (long labels with worlds/directions)
        ncol=max(1, min(len(handles), int(fig.get_figwidth() * 13) // (longest + 4))),
        frameon=False,
        fontsize=9,
    )
    if note:
        legend.set_title(note, prop=FontProperties(size=8))
    trials = sorted({int(r["trials"]) for r in rows if _finite(r.get("trials"))})
    trials_text = f"{trials[0]}" if len(trials) == 1 else "/".join(map(str, trials)) or "?"
    fig.suptitle(f"{title}  ·  {trials_text} trials per scenario, planner and wind", fontsize=12)
    return fig


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return "" if not math.isfinite(value) else f"{value:.4g}"
    return "" if value is None else str(value)


def table_columns(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """DESIGN.md's columns first, then any other scalar fields the rows carry."""
    extra = _ordered(
        k
        for r in rows
        for k, v in r.items()
        if k not in TABLE_COLUMNS and k != "trials_detail" and not isinstance(v, dict | list)
    )
    present = [c for c in TABLE_COLUMNS if any(c in r for r in rows)]
    return present + extra


def write_table_markdown(rows: Sequence[Mapping[str, Any]], path: Path) -> Path:
    columns = table_columns(rows)
    lines = ["| " + " | ".join(columns) + " |", "| " + " | ".join("---" for _ in columns) + " |"]
    lines += ["| " + " | ".join(_cell(r.get(c)) for c in columns) + " |" for r in rows]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def write_table_csv(rows: Sequence[Mapping[str, Any]], path: Path) -> Path:
    columns = table_columns(rows)
    with open(path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(columns)
        for r in rows:
            writer.writerow(["" if r.get(c) is None else r.get(c) for c in columns])
    return path


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", text).strip("-") or "scenario"


def write_bench_outputs(
    rows: list[dict[str, Any]], out_dir: Path, note: str | None = None
) -> list[Path]:
    """Box plots and tables for the bench rows into ``out_dir``; the paths written.

    ``note``, when given (the bench's utility formula, say), is printed on each plot.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    scenarios = _ordered(r.get("scenario") for r in rows)
    if rows:
        pooled = out / "bench_boxplots.png"
        title = (
            "scenario " + scenarios[0]
            if len(scenarios) == 1
            else ("scenarios " + ", ".join(scenarios) + " pooled")
        )
        build_bench_figure(rows, title, note).savefig(pooled, format="png")
        written.append(pooled)
        if len(scenarios) > 1:
            for scenario in scenarios:
                subset = [r for r in rows if str(r.get("scenario")) == scenario]
                path = out / f"bench_boxplots_{_slug(scenario)}.png"
                figure = build_bench_figure(subset, f"scenario {scenario}", note)
                figure.savefig(path, format="png")
                written.append(path)
    written.append(write_table_markdown(rows, out / "bench_table.md"))
    written.append(write_table_csv(rows, out / "bench_table.csv"))
    return written
