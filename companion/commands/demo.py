"""``companion demo``: the README's main job, from a fresh clone with no arguments.

Starts the SITL stand-in in this process (``sim.sitl.SitlThread``) on the paper's
experiment 1 at speed factor 5, flies the whole mission through mavsdk exactly as
``companion fly`` would, prints where the source is and the error, and writes the
flight log and its report picture (``<log>.png``) into the log directory.
"""

from __future__ import annotations

import argparse
import asyncio
import logging
import socket
import sys
from pathlib import Path
from typing import Any

from companion.config import default_config_path, load_config
from companion.extras import missing_extra
from companion.flight_log import json_line

HELP = "fly the paper's experiment 1 against the in-process SITL stand-in and report"

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", default=str(default_config_path()), help="TOML config")
    from sim.scenarios import SCENARIO_NAMES

    parser.add_argument("--scenario", default="exp1", choices=SCENARIO_NAMES)
    parser.add_argument(
        "--speed-factor", type=float, default=5.0, help="stand-in time per wall second (default 5)"
    )
    parser.add_argument("--log-dir", help="flight log directory (default: logging.log_dir)")
    parser.add_argument("--no-report", action="store_true", help="skip the report picture")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON, last")


def free_udp_port(host: str = "127.0.0.1") -> int:
    """A UDP port nobody holds right now (the OS picks it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind((host, 0))
        return int(sock.getsockname()[1])


def run(args: argparse.Namespace) -> int:
    from companion.commands.fly import print_summary
    from companion.mission.flight import fly_mission
    from companion.vehicle.mavsdk_logs import route_mavsdk_logs
    from sim.scenarios import make_scenario
    from sim.sitl import SitlOptions, SitlThread

    cfg = load_config(args.config)
    scenario = make_scenario(cfg, args.scenario)
    log_dir = Path(args.log_dir if args.log_dir else cfg.logging.log_dir)
    options = SitlOptions.from_config(
        cfg,
        port=free_udp_port(),
        client_port=free_udp_port(),
        gcs_port=None,
        speed_factor=args.speed_factor,
        seed=scenario.seed,
    )
    route_mavsdk_logs()
    print(
        f"demo: {scenario.name}, source hidden at ({scenario.source_x_m:.2f}, "
        f"{scenario.source_y_m:.2f}) m; stand-in at {args.speed_factor:g}x real time",
        file=sys.stderr,
    )
    with SitlThread(cfg, scenario, options) as sitl:
        flight_cfg = cfg.with_overrides(vehicle={"connection_url": sitl.client_url})
        result = asyncio.run(fly_mission(flight_cfg, log_dir=log_dir, scenario_name=scenario.name))
    picture = None if args.no_report else render_picture(result.log_path)
    if args.json:
        print(json_line(result.summary))
    else:
        print_summary(result.summary, result.log_path)
        if picture is not None:
            print(f"report      {picture}")
    sys.stdout.flush()
    return result.exit_code


def render_picture(log_path: Path) -> Path | None:
    """The report picture beside the log, or None (with a note) if it cannot be drawn."""
    try:
        from companion.report.html_report import png_bytes
        from companion.report.log_data import load_flight
    except ImportError as exc:
        print(f"report      skipped: the report module is not available ({exc})", file=sys.stderr)
        return None
    out_png = log_path.with_suffix(".png")
    try:
        png: Any = png_bytes(load_flight(log_path))
        out_png.write_bytes(png)
    except Exception as exc:  # the flight is done; a picture failure must not hide it
        log.warning("report picture failed: %s", exc)
        print(f"report      skipped: {missing_extra(exc) or exc}", file=sys.stderr)
        return None
    return out_png
