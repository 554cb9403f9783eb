"""``companion check-config FILE``: print the resolved config, or one clear error (exit 2).

The resolved config prints as TOML that ``load_config`` reads back to the same values
(tomli-w writes it; ``inf`` is a TOML float; keys left unset, such as
``[world.wind] kind``, are listed in a closing comment, since TOML has no null). With
``--json`` it is valid JSON: an infinite float is the string ``"inf"`` (JSON has no
infinity), an unset key ``null``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

import tomli_w

from companion.config import Config, load_config


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", help="TOML config file, e.g. config/qball.toml")
    parser.add_argument("--json", action="store_true", help="print the resolved config as JSON")


def run(args: argparse.Namespace) -> int:
    cfg = load_config(args.file)  # ConfigError -> exit 2 in cli.main
    resolved = _plain(cfg.model_dump())
    if args.json:
        print(json.dumps(_json_safe(resolved), indent=2, allow_nan=False))
    else:
        print(f"# {args.file}: valid")
        print(to_toml(resolved), end="")
    sys.stdout.flush()
    return 0


def _plain(value: Any) -> Any:
    """Tuples as lists, all the way down (TOML arrays, JSON lists)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def _json_safe(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return value


def config_toml(cfg: Config) -> str:
    """``cfg`` as a TOML file ``load_config`` reads back to the same config."""
    return to_toml(_plain(cfg.model_dump()))


def to_toml(resolved: dict[str, Any]) -> str:
    """The resolved config as TOML; the unset (None) keys listed in a closing comment."""
    unset: list[str] = []

    def drop_none(table: dict[str, Any], path: str) -> dict[str, Any]:
        kept = {}
        for key, value in table.items():
            if value is None:
                unset.append(f"{path}{key}")
            elif isinstance(value, dict):
                kept[key] = drop_none(value, f"{path}{key}.")
            else:
                kept[key] = value
        return kept

    text = tomli_w.dumps(drop_none(resolved, ""))
    if unset:
        text += (
            "\n# not set (each has a default rule; see docs/config.md): " + ", ".join(unset) + "\n"
        )
    return text
