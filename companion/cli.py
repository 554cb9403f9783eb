"""``companion``: one entry point, one module per subcommand (companion/commands/).

Each command module exposes ``HELP`` (one line), ``add_arguments(parser)`` and
``run(args) -> int``; modules are imported only when their command runs, so
``companion --help`` stays fast and one broken command cannot break the others.
Exit codes: 0 done, 1 mission failed or aborted, 2 bad usage or config.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys
from collections.abc import Sequence

from companion.errors import ConfigError, LogFormatError
from companion.extras import missing_extra

COMMANDS: dict[str, str] = {
    "demo": "fly the paper's experiment 1 against the in-process SITL stand-in and report",
    "fly": "fly a mission on a real or SITL vehicle through MAVSDK",
    "sitl": "run the SITL stand-in autopilot with its simulated world until Ctrl-C",
    "simulate": "fly one mission in the batch simulator (no MAVLink)",
    "bench": "Monte Carlo over scenarios x planners x winds; table, JSON, plots",
    "report": "draw a flight log: path over the likelihood map, estimate, readings",
    "check-config": "validate a config file and print the resolved values",
}


def build_parser() -> tuple[argparse.ArgumentParser, dict[str, argparse.ArgumentParser]]:
    parser = argparse.ArgumentParser(
        prog="companion",
        description="Find an air pollutant's source with one drone (ISA + LMLS, "
        "Yungaicela-Naula et al. 2019). Start with `companion demo`.",
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    subparsers: dict[str, argparse.ArgumentParser] = {}
    for name, help_text in COMMANDS.items():
        subparsers[name] = sub.add_parser(name, help=help_text, description=help_text)
    return parser, subparsers


def _load(name: str) -> object:
    return importlib.import_module(f"companion.commands.{name.replace('-', '_')}")


def main(argv: Sequence[str] | None = None) -> int:
    # The map updates are small matrix products: a multi-threaded BLAS only fights the
    # setpoint loop and the other bench workers for the companion board's few cores.
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    args_list = list(sys.argv[1:] if argv is None else argv)
    parser, subparsers = build_parser()
    # Only the chosen command's module is imported to add its arguments.
    chosen = next((a for a in args_list if a in COMMANDS), None)
    if chosen is not None:
        try:
            module = _load(chosen)
            module.add_arguments(subparsers[chosen])  # type: ignore[attr-defined]
        except ImportError as exc:
            return _missing(chosen, exc)
    args = parser.parse_args(args_list)
    if args.command is None:
        parser.print_help()
        return 2
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO,
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
        stream=sys.stderr,
    )
    try:
        return int(module.run(args))  # type: ignore[attr-defined]
    except ConfigError as exc:
        print(f"companion {args.command}: invalid config: {exc}", file=sys.stderr)
        return 2
    except LogFormatError as exc:
        print(f"companion {args.command}: bad flight log: {exc}", file=sys.stderr)
        return 2
    except ImportError as exc:
        return _missing(args.command, exc)
    except BrokenPipeError:
        return 0  # output piped into e.g. `head`
    except KeyboardInterrupt:
        print(f"companion {args.command}: interrupted", file=sys.stderr)
        return 1


def _missing(command: str, exc: ImportError) -> int:
    """An optional dependency is missing: say which extra installs it (exit 2)."""
    message = missing_extra(exc)
    if message is None:
        raise exc
    print(f"companion {command}: {message}", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
