"""``companion simulate``: one mission in the batch simulator (no MAVLink).

Same summary record as ``companion fly``; ``--log FILE`` writes DESIGN.md's flight log;
``--json`` prints the summary as the last line. ``--world`` replaces ``[world] model``
(``builtin``, ``filament`` or ``package.module:factory``), ``--wind-direction`` the
``[world.wind] direction`` mode (``towards-start`` or ``random``; ``direction_deg``, when
set, still wins). Exit 0 when the mission completed and
found the source (or the truth is unknown), 1 when it failed or was aborted, 2 for bad
usage or config.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from companion.config import default_config_path, load_config
from companion.errors import ConfigError
from companion.flight_log import FlightLogWriter, json_line
from companion.seeker import PLANNER_NAMES

HELP = "fly one mission in the batch simulator (no MAVLink)"


def _world(text: str) -> str:
    from sim.scenarios import WORLD_NAMES, is_world_model

    if not is_world_model(text):
        raise argparse.ArgumentTypeError(
            f"unknown world {text!r} (expected {', '.join(WORLD_NAMES)}"
            ' or "package.module:factory")'
        )
    return text


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", default=str(default_config_path()), help="TOML config")
    from sim.scenarios import DIRECTION_MODES, SCENARIO_NAMES, WIND_KINDS

    parser.add_argument("--scenario", choices=SCENARIO_NAMES, help="default: config's")
    parser.add_argument("--planner", choices=PLANNER_NAMES, help="default: config's")
    parser.add_argument("--seed", type=int, help="scenario seed (default: config's)")
    parser.add_argument("--wind", choices=WIND_KINDS, help="default: the scenario's own")
    parser.add_argument(
        "--wind-direction",
        choices=DIRECTION_MODES,
        help="the mean wind from the source towards the arena's middle, or drawn from the"
        " seed (default: [world.wind] direction; direction_deg, when set, wins)",
    )
    parser.add_argument(
        "--world",
        type=_world,
        metavar="{builtin,filament,package.module:factory}",
        help="the plume world, replacing [world] model (default: the config's)",
    )
    parser.add_argument("--log", help="write the flight log (JSON Lines) here")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")


def run(args: argparse.Namespace) -> int:
    from sim.batch import run_mission  # heavy imports only when the command runs
    from sim.scenarios import make_scenario

    cfg = load_config(args.config)
    if args.seed is not None and args.seed < 0:
        raise ConfigError(f"--seed must be >= 0 (got {args.seed})")
    if args.world is not None:
        cfg = cfg.with_overrides(world={"model": args.world})
    scenario = make_scenario(cfg, args.scenario, args.seed, args.wind, args.wind_direction)
    if args.log:
        with FlightLogWriter(args.log, cfg.logging.fsync_interval_s) as log:
            summary = run_mission(cfg, scenario, args.planner, log=log)
    else:
        summary = run_mission(cfg, scenario, args.planner)
    if args.json:
        print(json_line(summary))
    else:
        _print_summary(summary, args.log)
    sys.stdout.flush()
    ok = summary["status"] == "completed" and summary.get("success") is not False
    return 0 if ok else 1


def _fmt(value: Any, spec: str, unit: str = "") -> str:
    return "-" if value is None else f"{value:{spec}}{unit}"


def _print_summary(s: dict[str, Any], log_path: str | None) -> None:
    est = s["estimate"]
    print(f"scenario {s['scenario']} (seed {s['seed']}, wind {s['wind']}), planner {s['planner']}")
    print(f"status      {s['status']} ({s['stop_reason']})")
    print(f"estimate    ({est['x']:.3f}, {est['y']:.3f}) m from {est['method']}")
    if s.get("source") is not None:
        src = s["source"]
        verdict = "success" if s["success"] else "FAILED"
        print(
            f"source      ({src['x']:.3f}, {src['y']:.3f}) m, error {s['error_m']:.3f} m: {verdict}"
        )
    print(
        f"mission     {s['waypoints']} waypoints, {s['time_s']:.1f} s, {s['path_m']:.2f} m,"
        f" battery left {s['battery_left']:.3f}"
    )
    print(
        f"readings    mean {s['mean_reading']:.3f}, max {s['max_reading']:.3f},"
        f" time to localize {_fmt(s.get('time_to_localize_s'), '.1f', ' s')}"
    )
    print(f"utility     {_fmt(s.get('utility'), '.3f')}")
    for key in ("credible_50", "credible_90"):
        c = s[key]
        x0, x1, y0, y1 = c["bbox_m"]
        print(f"{key} {c['cells']} cells in x [{x0:.2f}, {x1:.2f}] y [{y0:.2f}, {y1:.2f}] m")
    if log_path:
        print(f"flight log  {log_path}")
