"""``companion bench``: Monte Carlo over scenarios × planners × winds × worlds × wind
directions × config sweeps (batch simulator).

A progress bar on stderr, a table on stdout, ``--json FILE`` writes ``{"rows": [...]}``
(DESIGN.md's row fields plus ``world``, ``wind_direction``, ``sweep`` and the row's
``config_sha256``, with ``trials_detail``) and the run's meta: the options, the seeds
(``first_seed``, ``trials``) and ``companion.provenance`` (``commit``, ``config_sha256``);
``--out DIR`` the report's box plots and tables. ``--worlds`` replaces ``[world] model``
per trial, ``--wind-directions`` the ``[world.wind] direction`` mode; without them every
row carries the config's own. ``--sweep section.key=v1,v2`` (repeatable: their product)
makes each value a row of its own (sim/sweep.py).

``--workers K`` runs the missions in K processes, ``--dask ADDRESS`` on a Dask cluster
(``local:N``: a LocalCluster here; sim/bench_dask.py), with the same results as one
process. Each mission's record goes to the stream file (``--stream``; with ``--json
FILE`` by default FILE's ``.jsonl``) the moment it finishes; ``--resume`` runs only the
missions the stream does not hold. Ctrl-C stops the run and writes the rows of the
missions done (``"complete": false``) before exiting 130.
Exit 0 when the bench ran, 2 for bad usage (unknown names, trials < 1) or config,
130 when interrupted.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import platform
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any, TextIO

from companion.config import default_config_path, load_config
from companion.errors import ConfigError

HELP = "Monte Carlo over scenarios x planners x winds; table, JSON, plots"


def _names(text: str) -> list[str]:
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise argparse.ArgumentTypeError("expected a comma-separated list of names")
    return names


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", default=str(default_config_path()), help="TOML config")
    parser.add_argument("--scenarios", type=_names, required=True, help="e.g. exp1,exp2,random")
    parser.add_argument("--planners", type=_names, required=True, help="e.g. isa-lmls,gs")
    parser.add_argument(
        "--winds", type=_names, help="constant,gusty,variant (default: each scenario's own)"
    )
    parser.add_argument(
        "--worlds",
        type=_names,
        help="builtin,filament or package.module:factory, each replacing [world] model"
        " (default: the config's own)",
    )
    parser.add_argument(
        "--wind-directions",
        "--wind-direction",
        dest="wind_directions",
        type=_names,
        help="towards-start,random: the mean wind from the source towards the arena's middle,"
        " or drawn from each seed (default: [world.wind] direction; direction_deg wins)",
    )
    parser.add_argument("--trials", type=int, required=True, help="seeds per cell (>= 1)")
    parser.add_argument("--first-seed", type=int, default=0, help="seed of trial 0")
    parser.add_argument(
        "--sweep",
        action="append",
        default=[],
        metavar="SECTION.KEY=V1,V2",
        help="config values, each a row of its own (e.g. planner.gamma_m=0.2,0.3,0.4);"
        " repeat for their product",
    )
    parser.add_argument("--workers", type=int, help="processes on this machine (default 1)")
    parser.add_argument(
        "--dask",
        metavar="ADDRESS",
        help="run on a dask.distributed scheduler (tcp://host:8786), or local:N for a"
        " LocalCluster of N workers here (needs the [cluster] extra)",
    )
    parser.add_argument("--json", dest="json_file", help="write the rows as JSON here")
    parser.add_argument(
        "--stream",
        help="JSON lines, one per mission as it finishes (default with --json: its .jsonl)",
    )
    parser.add_argument(
        "--resume", action="store_true", help="keep the stream's missions, run only the rest"
    )
    parser.add_argument("--out", help="write plots and tables into this directory")


class ProgressBar:
    """A one-line bar on a terminal; a line every 10% otherwise."""

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream
        self.tty = stream.isatty()
        self.start = time.monotonic()
        self._last_decile = -1

    def __call__(self, done: int, total: int) -> None:
        if total == 0:
            return
        elapsed = time.monotonic() - self.start
        frac = done / total
        if self.tty:
            width = 30
            bar = "#" * round(frac * width)
            self.stream.write(f"\r[{bar:<{width}}] {done}/{total} trials {elapsed:6.1f} s")
            if done == total:
                self.stream.write("\n")
        elif int(frac * 10) != self._last_decile or done == total:
            self._last_decile = int(frac * 10)
            self.stream.write(f"bench: {done}/{total} trials, {elapsed:.1f} s\n")
        self.stream.flush()


def run(args: argparse.Namespace) -> int:
    from companion.provenance import provenance
    from sim.bench import check_names, make_trials
    from sim.bench_stream import resume_records, stream_path_for
    from sim.sweep import apply_point, parse_sweep, sweep_points

    cfg = load_config(args.config)
    winds: list[str | None] = list(args.winds) if args.winds else [None]
    worlds: list[str | None] = list(args.worlds) if args.worlds else [None]
    directions: list[str | None] = list(args.wind_directions) if args.wind_directions else [None]
    try:
        check_names(
            args.scenarios,
            args.planners,
            args.winds or [],
            args.worlds or [],
            args.wind_directions or [],
        )
        if args.dask is not None and args.workers is not None:
            raise ConfigError("--workers and --dask exclude each other (--dask local:N)")
        if args.workers is not None and args.workers < 1:
            raise ConfigError(f"--workers must be at least 1 (got {args.workers})")
        if args.first_seed < 0:
            raise ConfigError(f"--first-seed must be >= 0 (got {args.first_seed})")
        points = sweep_points([parse_sweep(spec) for spec in args.sweep])
        for point in points:
            apply_point(cfg, point)  # every swept value checked before any mission flies
        trials = make_trials(
            args.scenarios,
            args.planners,
            winds,
            args.trials,
            args.first_seed,
            worlds,
            directions,
            points,
        )
        stream_path = (
            Path(args.stream)
            if args.stream
            else (stream_path_for(args.json_file) if args.json_file else None)
        )
        if args.resume and stream_path is None:
            raise ConfigError("--resume needs --stream FILE or --json FILE")
        header = {**provenance(cfg), "total_trials": len(trials)}
        done: dict[int, dict[str, Any]] = {}
        if args.resume and stream_path is not None and stream_path.exists():
            done, old = resume_records(stream_path, trials, header)
            if old.get("commit") != header["commit"]:
                print(
                    f"companion bench: warning: {stream_path} was written at commit"
                    f" {old.get('commit')}, this is {header['commit']}",
                    file=sys.stderr,
                )
            print(f"bench: {len(done)} of {len(trials)} missions from {stream_path}",
                  file=sys.stderr)  # fmt: skip
        with _runner(args, cfg) as (meta, run_missions):
            started = time.monotonic()
            finished = _run_missions(trials, done, run_missions, stream_path, header, args.resume)
            wall_s = time.monotonic() - started
    except ConfigError as exc:
        print(f"companion bench: {exc}", file=sys.stderr)
        return 2
    return _report(args, cfg, trials, done, finished, {**meta, "wall_s": wall_s})


@contextlib.contextmanager
def _runner(args: argparse.Namespace, cfg: Any) -> Iterator[tuple[dict[str, Any], Any]]:
    """The run's meta and a function trials -> iterator of (index, record): the process
    pool, or the Dask cluster (connected here, closed afterwards)."""
    from sim.bench import iter_records

    if args.dask is None:
        workers = args.workers or 1
        yield {"workers": workers}, lambda trials: iter_records(cfg, trials, workers)
        return
    from sim.bench_dask import check_workers, dask_client, iter_records_dask

    log_level = logging.DEBUG if getattr(args, "verbose", False) else logging.WARNING
    with dask_client(args.dask, log_level=log_level) as client:
        meta = {"workers": None, "dask": args.dask, **check_workers(client)}
        print(
            f"bench: dask scheduler {meta['dask_scheduler']},"
            f" {meta['dask_workers']} workers ({meta['dask_threads']} threads)",
            file=sys.stderr,
        )
        yield meta, lambda trials: iter_records_dask(client, cfg, trials)


def _run_missions(
    trials: list[Any],
    done: dict[int, dict[str, Any]],
    run_missions: Any,
    stream_path: Path | None,
    header: dict[str, Any],
    append: bool,
) -> bool:
    """Fill ``done`` with the missions not in it yet, streaming each to the stream file;
    True when all finished, False on Ctrl-C."""
    from sim.bench_stream import StreamWriter

    todo = [i for i in range(len(trials)) if i not in done]
    progress = ProgressBar(sys.stderr)
    progress(len(done), len(trials))
    stream = None
    if stream_path is not None:
        stream = StreamWriter(stream_path, header, append=append and stream_path.exists())
    missions = run_missions([trials[i] for i in todo])
    try:
        for j, record in missions:
            index = todo[j]
            done[index] = record
            if stream is not None:
                stream.write(trials[index], record)
            progress(len(done), len(trials))
    except KeyboardInterrupt:
        return False
    finally:
        with contextlib.suppress(KeyboardInterrupt):
            missions.close()  # cancels the missions not started, waits for the pool
        if stream is not None:
            stream.close()
    return True


def _report(
    args: argparse.Namespace,
    cfg: Any,
    trials: list[Any],
    done: dict[int, dict[str, Any]],
    finished: bool,
    meta: dict[str, Any],
) -> int:
    from companion.provenance import provenance
    from sim.bench import aggregate, bench_document, format_table, write_tables

    order = sorted(done)  # trial order: the rows come out the same whoever ran what
    rows = aggregate([trials[i] for i in order], [done[i] for i in order])
    if not finished:
        print(
            f"\ncompanion bench: interrupted: {len(done)} of {len(trials)} missions done",
            file=sys.stderr,
        )
    if rows:
        print(format_table(rows))
    doc = bench_document(
        rows,
        {
            **_meta(args, len(trials), meta),
            "complete": finished,
            "trials_done": len(done),
            **provenance(cfg),
        },
    )
    print(doc["utility"])
    if args.json_file:
        path = Path(args.json_file)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n", encoding="utf-8")
        print(f"rows written to {path}")
    if args.out and rows:
        for written in _write_outputs(rows, Path(args.out), write_tables, doc["utility"]):
            print(f"wrote {written}")
    sys.stdout.flush()
    return 0 if finished else 130


def _write_outputs(
    rows: list[dict[str, Any]], out: Path, fallback: Any, note: str | None = None
) -> list[Path]:
    try:
        from companion.report.bench_plots import write_bench_outputs
    except ImportError:
        written: list[Path] = fallback(rows, out)
        return written
    return list(write_bench_outputs(rows, out, note=note))


def _meta(args: argparse.Namespace, n_trials: int, run_meta: dict[str, Any]) -> dict[str, Any]:
    return {
        "config": args.config,
        "scenarios": args.scenarios,
        "planners": args.planners,
        "winds": args.winds,
        "worlds": args.worlds,
        "wind_directions": args.wind_directions,
        "trials_per_cell": args.trials,
        "first_seed": args.first_seed,  # trial i of every cell has seed first_seed + i
        "trials": args.trials,
        "sweeps": args.sweep,
        "total_trials": n_trials,
        **run_meta,  # workers (or the dask cluster), wall_s
        "machine": f"{platform.system()} {platform.release()} {platform.machine()}",
    }
