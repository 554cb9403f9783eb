"""Monte Carlo over scenarios × planners × winds × worlds × wind directions (batch simulator).

Trial ``i`` of every (scenario, planner, wind, world, direction) cell uses seed
``first_seed + i``, so the planners meet the very same worlds. A trial's world is
``[world] model`` replaced by the trial's (``"builtin"``, ``"filament"`` or
``"package.module:factory"``, passed through to sim.world.build_world; None: the
config's own), its wind direction mode the scenario's ``direction`` argument (None:
``[world.wind] direction``), its config sweep point (``sim.sweep``: config values set
over the config's own; none by default). ``workers > 1`` runs the trials in that many
processes (spawned, so nothing of the parent's state leaks in); each trial depends only
on (config, scenario, planner, wind, world, direction, sweep point, seed), and results
are put back in trial order, so the rows are identical to ``workers = 1``, and to the
Dask runner's (``sim.bench_dask``). ``iter_records`` yields each record as it finishes
(for streaming and Ctrl-C); ``aggregate`` takes any subset of the trials, in any order,
and gives the rows in trial order.
"""

from __future__ import annotations

import concurrent.futures
import csv
import multiprocessing
import signal
import statistics
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from companion.config import Config
from companion.errors import ConfigError
from companion.provenance import config_hash
from companion.seeker import PLANNER_NAMES
from companion.summary import UtilityWeights
from sim.batch import run_mission
from sim.scenarios import (
    DIRECTION_MODES,
    SCENARIO_NAMES,
    WIND_KINDS,
    WORLD_NAMES,
    is_world_model,
    make_scenario,
)
from sim.sweep import SweepPoint, apply_point, point_label, point_record

TRIAL_FIELDS = (
    "seed",
    "error_m",
    "success",
    "success_radius_m",
    "time_s",
    "waypoints",
    "path_m",
    "battery_left",
    "mean_reading",
    "utility",
    "final_distance_m",
    "time_to_localize_s",
    "stop_reason",
)

Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class Trial:
    scenario: str
    planner: str
    wind: str | None  # None: the scenario's own wind
    seed: int
    world: str | None = None  # [world] model for this trial; None: the config's own
    direction: str | None = None  # wind direction mode; None: [world.wind] direction
    sweep: SweepPoint = ()  # config values set for this trial (sim.sweep); (): none

    def cell(self) -> tuple[str, str, str | None, str | None, str | None, SweepPoint]:
        """The bench row this trial belongs to (everything but the seed)."""
        return (self.scenario, self.planner, self.wind, self.world, self.direction, self.sweep)

    def to_record(self) -> dict[str, Any]:
        """The trial as a JSON object (the stream file's ``trial``)."""
        return {
            "scenario": self.scenario,
            "planner": self.planner,
            "wind": self.wind,
            "world": self.world,
            "direction": self.direction,
            "sweep": point_record(self.sweep),
            "seed": self.seed,
        }


def check_names(
    scenarios: Sequence[str],
    planners: Sequence[str],
    winds: Sequence[str],
    worlds: Sequence[str] = (),
    directions: Sequence[str] = (),
) -> None:
    """ConfigError naming the first unknown scenario, planner, wind kind, world or wind
    direction mode (the last two name their option, ``--worlds`` / ``--wind-directions``)."""
    for kind, names, known in (
        ("scenario", scenarios, SCENARIO_NAMES),
        ("planner", planners, PLANNER_NAMES),
        ("wind", winds, WIND_KINDS),
    ):
        for name in names:
            if name not in known:
                raise ConfigError(f"unknown {kind} {name!r} (expected one of {', '.join(known)})")
    for name in worlds:
        if not is_world_model(name):
            raise ConfigError(
                f"--worlds: unknown world {name!r} (expected {', '.join(WORLD_NAMES)}"
                ' or "package.module:factory")'
            )
    for name in directions:
        if name not in DIRECTION_MODES:
            raise ConfigError(
                f"--wind-directions: unknown wind direction {name!r}"
                f" (expected one of {', '.join(DIRECTION_MODES)})"
            )


def make_trials(
    scenarios: Sequence[str],
    planners: Sequence[str],
    winds: Sequence[str | None],
    trials: int,
    first_seed: int = 0,
    worlds: Sequence[str | None] = (None,),
    directions: Sequence[str | None] = (None,),
    sweeps: Sequence[SweepPoint] = ((),),
) -> list[Trial]:
    """Every cell's trials, cell by cell (the sweep point varying fastest); trial ``i`` of
    each cell has seed first_seed + i."""
    if trials < 1:
        raise ConfigError(f"--trials must be at least 1 (got {trials})")
    for option, names in (("--scenarios", scenarios), ("--planners", planners),
                          ("--winds", winds), ("--worlds", worlds),
                          ("--wind-directions", directions)):  # fmt: skip
        if len(set(names)) != len(names):
            raise ConfigError(f"{option}: a name is given twice")
    return [
        Trial(s, p, w, first_seed + i, world, d, point)
        for s in scenarios
        for p in planners
        for w in winds
        for world in worlds
        for d in directions
        for point in sweeps
        for i in range(trials)
    ]


def trial_config(cfg: Config, trial: Trial) -> Config:
    """The config a trial flies with: ``[world] model`` replaced by the trial's world, then
    the sweep point's values set."""
    if trial.world is not None:
        cfg = cfg.with_overrides(world={"model": trial.world})
    return apply_point(cfg, trial.sweep)


def run_trial(cfg: Config, trial: Trial) -> dict[str, Any]:
    """One mission; the per-trial record (``TRIAL_FIELDS`` plus the resolved wind kind,
    world model, wind direction mode and wind direction, and the hash of the config it
    flew with)."""
    cfg = trial_config(cfg, trial)
    scenario = make_scenario(cfg, trial.scenario, trial.seed, trial.wind, trial.direction)
    summary = run_mission(cfg, scenario, trial.planner)
    record = {key: summary.get(key) for key in TRIAL_FIELDS}
    record["wind"] = scenario.wind_kind
    record["world"] = cfg.world.model
    record["wind_direction"] = scenario.wind_direction_mode
    record["wind_direction_deg"] = scenario.wind_direction_deg
    record["config_sha256"] = config_hash(cfg)
    return record


_worker_cfg: Config | None = None  # a pool worker's config, set once by _start_worker


def _start_worker(cfg: Config) -> None:
    """A pool worker's start: keep the config (sent once, not with every trial) and leave
    Ctrl-C to the parent, which stops the pool."""
    global _worker_cfg
    _worker_cfg = cfg
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _run_in_worker(trial: Trial) -> dict[str, Any]:
    if _worker_cfg is None:
        raise RuntimeError("a bench pool worker runs a trial before _start_worker")
    return run_trial(_worker_cfg, trial)


def iter_records(
    cfg: Config, trials: Sequence[Trial], workers: int = 1
) -> Iterator[tuple[int, dict[str, Any]]]:
    """``(index into trials, record)`` for each trial as it finishes; ``workers``
    processes (1: in this process, in order). Closing the iterator (or Ctrl-C while it
    waits) cancels the trials not started and waits for the running ones."""
    if workers < 1:
        raise ConfigError(f"--workers must be at least 1 (got {workers})")
    if workers == 1 or len(trials) <= 1:
        for index, trial in enumerate(trials):
            yield index, run_trial(cfg, trial)
        return
    ctx = multiprocessing.get_context("spawn")
    pool = concurrent.futures.ProcessPoolExecutor(
        max_workers=workers, mp_context=ctx, initializer=_start_worker, initargs=(cfg,)
    )
    try:
        pending = {pool.submit(_run_in_worker, trial): i for i, trial in enumerate(trials)}
        for future in concurrent.futures.as_completed(pending):
            yield pending.pop(future), future.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def run_trials(
    cfg: Config, trials: Sequence[Trial], workers: int = 1, progress: Progress | None = None
) -> list[dict[str, Any]]:
    """All trials' records, in trial order; ``workers`` processes (1: in this process)."""
    results: dict[int, dict[str, Any]] = {}
    for index, record in iter_records(cfg, trials, workers):
        results[index] = record
        if progress is not None:
            progress(len(results), len(trials))
    return [results[i] for i in range(len(trials))]


def _median(values: list[float]) -> float | None:
    return float(statistics.median(values)) if values else None


def _quantile(values: list[float], q: float) -> float | None:
    # numpy's default "linear" method: interpolation between order statistics at q (n - 1)
    return float(np.quantile(values, q, method="linear")) if values else None


def _mean(values: list[float]) -> float | None:
    return float(statistics.fmean(values)) if values else None


def aggregate(trials: Sequence[Trial], records: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (scenario, planner, wind, world, direction, sweep point) in first-seen
    order, DESIGN.md's fields plus the resolved ``world`` and ``wind_direction`` (mode),
    the ``sweep`` values (``{}`` without a sweep; ``sweep_label`` too with one) and the
    ``config_sha256`` the row's missions flew with."""
    cells: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for trial, record in zip(trials, records, strict=True):
        cells.setdefault(trial.cell(), []).append(record)
    rows = []
    for (scenario, planner, *_, point), recs in cells.items():

        def col(key: str, recs: list[dict[str, Any]] = recs) -> list[float]:
            return [float(r[key]) for r in recs if r.get(key) is not None]

        successes = [bool(r["success"]) for r in recs if r.get("success") is not None]
        rows.append(
            {
                "scenario": scenario,
                "planner": planner,
                "wind": recs[0]["wind"],
                "world": recs[0].get("world"),
                "wind_direction": recs[0].get("wind_direction"),
                "trials": len(recs),
                "success_rate": sum(successes) / len(successes) if successes else None,
                "success_radius_m": next(
                    (r["success_radius_m"] for r in recs if r.get("success_radius_m")), None
                ),
                "median_error_m": _median(col("error_m")),
                "p90_error_m": _quantile(col("error_m"), 0.9),
                "median_time_s": _median(col("time_s")),
                "median_waypoints": _median(col("waypoints")),
                "mean_battery_left": _mean(col("battery_left")),
                "mean_utility": _mean(col("utility")),
                "median_time_to_localize_s": _median(col("time_to_localize_s")),
                "sweep": point_record(point),
                **({"sweep_label": point_label(point)} if point else {}),
                "config_sha256": recs[0].get("config_sha256"),
                "trials_detail": list(recs),
            }
        )
    return rows


def bench_document(rows: list[dict[str, Any]], meta: dict[str, Any]) -> dict[str, Any]:
    """The ``--json`` document: ``{"rows": [...], ...}`` with the utility weights stated."""
    weights = UtilityWeights()
    return {
        "rows": rows,
        "utility": weights.describe(),
        "utility_weights": weights.to_record(),
        **meta,
    }


TABLE_COLUMNS = (
    ("scenario", "scenario", "{}"),
    ("planner", "planner", "{}"),
    ("wind", "wind", "{}"),
    ("world", "world", "{}"),
    ("wind_direction", "wind dir", "{}"),
    ("sweep_label", "sweep", "{}"),  # only when a row has one
    ("trials", "trials", "{}"),
    ("success_rate", "success", "{:.0%}"),
    ("median_error_m", "med err m", "{:.3f}"),
    ("p90_error_m", "p90 err m", "{:.3f}"),
    ("median_time_s", "med time s", "{:.1f}"),
    ("median_waypoints", "med wps", "{:.0f}"),
    ("mean_battery_left", "battery", "{:.3f}"),
    ("mean_utility", "utility", "{:.3f}"),
)


def _table_columns(rows: list[dict[str, Any]]) -> list[tuple[str, str, str]]:
    swept = any("sweep_label" in r for r in rows)
    return [c for c in TABLE_COLUMNS if c[0] != "sweep_label" or swept]


def table_cells(rows: list[dict[str, Any]]) -> tuple[list[str], list[list[str]]]:
    columns = _table_columns(rows)
    header = [title for _, title, _ in columns]
    body = [
        ["-" if r.get(key) is None else fmt.format(r[key]) for key, _, fmt in columns] for r in rows
    ]
    return header, body


def format_table(rows: list[dict[str, Any]]) -> str:
    """A fixed-width table for the terminal."""
    header, body = table_cells(rows)
    widths = [max(len(h), *(len(line[i]) for line in body)) for i, h in enumerate(header)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True))]
    lines.append("  ".join("-" * w for w in widths))
    lines += ["  ".join(c.ljust(w) for c, w in zip(line, widths, strict=True)) for line in body]
    return "\n".join(lines)


def write_tables(rows: list[dict[str, Any]], out_dir: Path) -> list[Path]:
    """Markdown and CSV tables (used when the report's bench plots are unavailable)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    header, body = table_cells(rows)
    md = out_dir / "bench_table.md"
    md.write_text(
        "| " + " | ".join(header) + " |\n|" + "---|" * len(header) + "\n"
        + "".join("| " + " | ".join(line) + " |\n" for line in body),
        encoding="utf-8",
    )  # fmt: skip
    path_csv = out_dir / "bench_table.csv"
    with open(path_csv, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        columns = _table_columns(rows)
        writer.writerow([key for key, _, _ in columns])
        for r in rows:
            writer.writerow([r.get(key) for key, _, _ in columns])
    return [md, path_csv]
