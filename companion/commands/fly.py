"""``companion fly --config F [--scenario S] [--log-dir D] [--json]``: fly one mission.

Connects to the autopilot at ``vehicle.connection_url`` (or ``--connection-url``), flies
the whole mission through mavsdk and writes one flight log in the log directory. With
``--json`` the last line on stdout is the summary record. Exit 0 when the mission
completed (and found the source, when the scenario knows it), 1 when it failed or was
aborted (a summary is still written), 2 for bad usage or config.

Signals: SIGUSR1 emergency stop (hold, land); SIGTERM / SIGINT graceful stop (finish,
then hold or land per ``failsafe.on_signal``).
"""

from __future__ import annotations

import argparse
import asyncio
import logging
import sys
from pathlib import Path
from typing import Any

from companion.config import Config, default_config_path, load_config
from companion.errors import ConfigError
from companion.flight_log import json_line

HELP = "fly a mission on a real or SITL vehicle through MAVSDK"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", default=str(default_config_path()), help="TOML config")
    from sim.scenarios import SCENARIO_NAMES

    parser.add_argument(
        "--scenario",
        choices=SCENARIO_NAMES,
        help="simulated world and truth (default: the config's, when a sensor is virtual)",
    )
    parser.add_argument("--log-dir", help="flight log directory (default: logging.log_dir)")
    parser.add_argument("--connection-url", help="override vehicle.connection_url")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON, last")


def resolve_config(args: argparse.Namespace) -> Config:
    cfg = load_config(args.config)
    if args.connection_url:
        try:
            cfg = cfg.with_overrides(vehicle={"connection_url": args.connection_url})
        except ValueError as exc:
            raise ConfigError(f"--connection-url: {exc}") from exc
    return cfg


def apply_log_level(cfg: Config, verbose: bool) -> None:
    """The root logger at ``[logging] level``; ``-v`` (DEBUG) wins over it."""
    logging.getLogger().setLevel(logging.DEBUG if verbose else cfg.logging.level)


def run(args: argparse.Namespace) -> int:
    from companion.mission.flight import fly_mission
    from companion.vehicle.mavsdk_logs import route_mavsdk_logs

    cfg = resolve_config(args)
    apply_log_level(cfg, bool(getattr(args, "verbose", False)))
    log_dir = Path(args.log_dir if args.log_dir else cfg.logging.log_dir)
    route_mavsdk_logs()
    notifier = _notifier()
    try:
        result = asyncio.run(
            fly_mission(cfg, log_dir=log_dir, scenario_name=args.scenario, notifier=notifier)
        )
    finally:
        if notifier is not None:
            notifier.close()
    if args.json:
        print(json_line(result.summary))
    else:
        print_summary(result.summary, result.log_path)
    sys.stdout.flush()
    return result.exit_code


def _notifier() -> Any:
    """systemd's notifier (a no-op without NOTIFY_SOCKET)."""
    from companion.systemd import Notifier

    return Notifier()


def _fmt(value: Any, spec: str, unit: str = "") -> str:
    return "-" if value is None else f"{value:{spec}}{unit}"


def print_summary(s: dict[str, Any], log_path: Path) -> None:
    est = s.get("estimate") or {}
    print(f"status      {s.get('status')} ({s.get('stop_reason')})")
    x, y = _fmt(est.get("x"), ".3f", " m"), _fmt(est.get("y"), ".3f", " m")
    print(f"estimate    x = {x}, y = {y} ({est.get('method')})")
    source = s.get("source")
    if source is not None:
        print(f"source      x = {source['x']:.3f} m, y = {source['y']:.3f} m")
        print(
            f"error       {_fmt(s.get('error_m'), '.3f', ' m')}"
            f"  ({'success' if s.get('success') else 'not within 0.10 m'})"
        )
    print(
        f"waypoints   {s.get('waypoints')}   mission time {_fmt(s.get('time_s'), '.1f', ' s')}"
        f"   wall time {_fmt(s.get('wall_time_s'), '.1f', ' s')}"
    )
    battery, path = _fmt(s.get("battery_left"), ".2f"), _fmt(s.get("path_m"), ".2f", " m")
    print(f"battery     {battery} left   path {path}")
    print(
        f"loop lag    p50 {_fmt(s.get('loop_lag_p50_ms'), '.2f', ' ms')}"
        f"   p99 {_fmt(s.get('loop_lag_p99_ms'), '.2f', ' ms')}"
    )
    failsafes = s.get("failsafes") or []
    if failsafes:
        print(f"failsafes   {', '.join(failsafes)}")
    print(f"flight log  {log_path}")
