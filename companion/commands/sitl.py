"""``companion sitl``: run the SITL stand-in autopilot with its simulated world until Ctrl-C.

Prints one line when it is up (the URL a MAVSDK client should use), a status line every
``--status-interval-s`` (``--status-json``: the vehicle's state as one JSON object a line),
and stops cleanly on SIGINT or SIGTERM (exit 0). ``--param NAME=VALUE`` sets a PX4
parameter at start (e.g. ``COM_OBL_RC_ACT=4``: offboard loss lands); ``--control-stdin``
takes live faults from stdin, one a line (sim/sitl/control.py).
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import dataclasses
import json
import logging
import math
import signal
import sys
from dataclasses import replace
from typing import TYPE_CHECKING

from companion.config import default_config_path, load_config
from companion.errors import ConfigError

if TYPE_CHECKING:
    from sim.sitl import SitlAutopilot

HELP = "run the SITL stand-in autopilot with its simulated world until Ctrl-C"

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", default=str(default_config_path()), help="TOML config")
    parser.add_argument("--scenario", default=None, help="exp1, exp2, exp3 or random")
    parser.add_argument("--seed", type=int, default=None, help="scenario and stand-in seed")
    parser.add_argument(
        "--speed-factor",
        type=float,
        default=None,
        help="simulated seconds per wall second (1 to 20)",
    )
    parser.add_argument(
        "--faults", default=None, help='fault spec, e.g. "loss=10,latency_ms=50,cut=30:5"'
    )
    parser.add_argument("--host", default=None, help="address to bind and send to")
    parser.add_argument("--port", type=int, default=None, help="local UDP port (14580)")
    parser.add_argument(
        "--client-port", type=int, default=None, help="the client's udpin:// port (14540)"
    )
    parser.add_argument(
        "--gcs-port", type=int, default=None, help="ground-station port (14550), 0 = off"
    )
    flavour = parser.add_argument_group(
        "flavour", "which autopilot the stand-in plays, and the real ones' habits"
    )
    flavour.add_argument(
        "--autopilot",
        choices=("px4", "ardupilot"),
        default=None,
        help="px4 (PX4 SIH-like, default) or ardupilot (ArduCopter 4.6-like)",
    )
    flavour.add_argument(
        "--sticky-offboard",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="PX4: back in OFFBOARD after a landing from it, not armable until HOLD (default on)",
    )
    flavour.add_argument(
        "--height-bias-m", type=float, default=None, help="PX4: local NED z on the ground at boot"
    )
    flavour.add_argument(
        "--gps-error-m",
        type=float,
        default=None,
        help="GPS-grade position error, std per horizontal axis (real SIH: 0.3-0.8 m errors)",
    )
    flavour.add_argument(
        "--xy-speed-max-mps",
        type=float,
        default=None,
        help="MPC_XY_VEL_MAX / WPNAV_SPEED at boot (real: 12 / 10 m/s; default the vehicle's)",
    )
    flavour.add_argument(
        "--cold-start-s",
        type=float,
        default=None,
        help="simulated s until a position estimate (real ArduCopter SITL: about 42)",
    )
    flavour.add_argument(
        "--stream-rate",
        action="append",
        default=None,
        metavar="GROUP=HZ",
        help="ArduPilot SR0_<GROUP> at boot, e.g. POSITION=10 (repeat; default all 0)",
    )
    flavour.add_argument(
        "--disarm-delay-s", type=int, default=None, help="ArduPilot DISARM_DELAY (10)"
    )
    parser.add_argument(
        "--status-interval-s",
        type=float,
        default=5.0,
        help="print the vehicle state this often, 0 = never",
    )
    parser.add_argument(
        "--status-json", action="store_true", help="status lines as JSON objects (VehicleState)"
    )
    parser.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="set a PX4 parameter at start, e.g. COM_OBL_RC_ACT=4 (repeatable)",
    )
    parser.add_argument(
        "--control-stdin",
        action="store_true",
        help='inject faults live from stdin, one a line ("cut duration_s=50")',
    )


def run(args: argparse.Namespace) -> int:
    from sim.scenarios import make_scenario
    from sim.sitl import FaultSpec, SitlAutopilot, SitlOptions, parse_param

    cfg = load_config(args.config)
    scenario = make_scenario(cfg, args.scenario, args.seed)
    overrides: dict[str, object] = {}
    for name in (
        "host",
        "port",
        "client_port",
        "speed_factor",
        "seed",
        "autopilot",
        "sticky_offboard",
        "height_bias_m",
        "gps_error_m",
        "xy_speed_max_mps",
        "cold_start_s",
        "disarm_delay_s",
    ):
        value = getattr(args, name)
        if value is not None:
            overrides[name] = value
    if args.gcs_port is not None:
        overrides["gcs_port"] = args.gcs_port or None
    try:
        opts = SitlOptions.from_config(cfg)
        if args.faults is not None:
            overrides["faults"] = FaultSpec.parse(args.faults)
        if args.stream_rate:
            overrides["stream_rates_hz"] = _stream_rates(args.stream_rate)
        if args.param:
            overrides["params"] = tuple(parse_param(text) for text in args.param)
        opts = replace(opts, **overrides)  # type: ignore[arg-type]  # checked in __post_init__
        sitl = SitlAutopilot(cfg, scenario, opts)  # checks the parameters
    except ValueError as exc:
        raise ConfigError(f"companion sitl: {exc}") from exc
    try:
        return asyncio.run(_serve(sitl, args))
    except OSError as exc:
        print(f"companion sitl: cannot open the link: {exc}", file=sys.stderr)
        return 1


def _stream_rates(items: list[str]) -> dict[str, float]:
    """["POSITION=10", ...] -> {"POSITION": 10.0}; a bad item raises ValueError naming it."""
    out: dict[str, float] = {}
    for item in items:
        group, sep, hz = item.partition("=")
        try:
            out[group.strip().upper()] = float(hz)
        except ValueError:
            sep = ""
        if not sep:
            raise ValueError(f"--stream-rate {item!r}: expected GROUP=HZ, e.g. POSITION=10")
    return out


async def _serve(sitl: SitlAutopilot, args: argparse.Namespace) -> int:
    from sim.sitl.control import serve_control

    loop = asyncio.get_running_loop()
    stop = asyncio.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    await sitl.start()
    control = asyncio.create_task(serve_control(sitl.inject)) if args.control_stdin else None
    status_interval_s = args.status_interval_s
    try:
        o = sitl.opts
        scenario = sitl.scenario
        gcs = f", ground station on {o.host}:{o.gcs_port}" if o.gcs_port else ""
        print(
            f"sitl: up; connect MAVSDK with {sitl.client_url} "
            f"(or udpout://{o.host}:{sitl.local_port}){gcs}; "
            f"autopilot {o.autopilot}, "
            f"scenario {scenario.name if scenario else '-'}, speed x{o.speed_factor:g}, "
            f"faults: {str(o.faults) or 'none'}",
            flush=True,
        )
        while not stop.is_set():
            timeout = status_interval_s if status_interval_s > 0 else None
            with contextlib.suppress(TimeoutError):
                async with asyncio.timeout(timeout):
                    await stop.wait()
            if not stop.is_set():
                _print_status(sitl, args.status_json)
    finally:
        if control is not None:
            control.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await control
        await sitl.stop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.remove_signal_handler(sig)
    print("sitl: stopped", flush=True)
    return 0


def _print_status(sitl: SitlAutopilot, as_json: bool) -> None:
    s = sitl.vehicle_state()
    if as_json:
        fields = {
            k: None if isinstance(v, float) and not math.isfinite(v) else v
            for k, v in dataclasses.asdict(s).items()
        }
        print(json.dumps(fields, allow_nan=False), flush=True)
        return
    print(
        f"sitl: t={s.sim_time_s:7.1f} s {s.mode:<8} "
        f"{'armed' if s.armed else 'disarmed':<8} {s.landed_state:<9} "
        f"x={s.x_m:5.2f} y={s.y_m:5.2f} alt={max(0.0, -s.down_m):4.2f} m "
        f"battery {s.battery_remaining:4.0%} gas {s.gas_reading:.3f}",
        flush=True,
    )
