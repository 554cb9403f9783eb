"""``companion check-config FILE``: print the resolved config, or one clear error (exit 2)."""

from __future__ import annotations

import argparse
import json
import sys

from companion.config import load_config


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", help="TOML config file, e.g. config/qball.toml")
    parser.add_argument("--json", action="store_true", help="print the resolved config as JSON")


def run(args: argparse.Namespace) -> int:
    cfg = load_config(args.file)  # ConfigError -> exit 2 in cli.main
    resolved = cfg.model_dump(mode="json")
    if args.json:
        print(json.dumps(resolved, indent=2))
    else:
        print(f"# {args.file}: valid")
        for section, values in resolved.items():
            _print_section(section, values)
    sys.stdout.flush()
    return 0


def _print_section(name: str, values: dict[str, object]) -> None:
    print(f"\n[{name}]")
    nested = {}
    for key, value in values.items():
        if isinstance(value, dict) and key != "params":
            nested[key] = value
        else:
            print(f"{key} = {json.dumps(value)}")
    for key, value in nested.items():
        _print_section(f"{name}.{key}", value)
