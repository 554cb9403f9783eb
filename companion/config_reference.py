"""The configuration reference (docs/config.md), written from the pydantic models.

One source of truth: every key, its type and bounds, its default and its value in
config/qball.toml come from ``companion.config`` itself, so the reference cannot drift.
``python -m companion.config_reference > docs/config.md`` rewrites it; a test checks that
the committed file is current.
"""

from __future__ import annotations

import json
import sys
from typing import Any

from pydantic import BaseModel
from pydantic.fields import FieldInfo

from companion.config import Config, default_config_path, load_config

_BOUNDS = (("gt", ">"), ("ge", "≥"), ("lt", "<"), ("le", "≤"))


def _type_name(info: FieldInfo) -> str:
    text = str(info.annotation).replace("typing.", "")
    for noise in ("<class '", "'>"):
        text = text.replace(noise, "")
    return text.replace("|", "or").replace("Literal", "one of ")


def _bounds(info: FieldInfo) -> str:
    parts = []
    for meta in info.metadata:
        for attr, symbol in _BOUNDS:
            value = getattr(meta, attr, None)
            if value is not None:
                parts.append(f"{symbol} {value}")
        for attr, label in (("min_length", "length ≥"), ("max_length", "length ≤")):
            value = getattr(meta, attr, None)
            if value is not None:
                parts.append(f"{label} {value}")
    return ", ".join(parts)


def _show(value: Any) -> str:
    if isinstance(value, BaseModel):
        value = value.model_dump(mode="json")
    text = json.dumps(value, default=str)
    return text.replace("|", "\\|")


def _section(
    lines: list[str], name: str, model: type[BaseModel], default: BaseModel, mission: BaseModel
) -> None:
    doc = (model.__doc__ or "").strip().split("\n\n")[0].replace("\n", " ")
    lines += [f"### `[{name}]`", ""]
    if doc:
        lines += [doc, ""]
    lines += [
        "| key | type (bounds) | default | qball.toml | meaning |",
        "| --- | --- | --- | --- | --- |",
    ]
    nested: list[tuple[str, type[BaseModel], BaseModel, BaseModel]] = []
    for key, info in model.model_fields.items():
        default_value = getattr(default, key)
        mission_value = getattr(mission, key)
        if isinstance(default_value, BaseModel):
            nested.append((f"{name}.{key}", type(default_value), default_value, mission_value))
            continue
        kind = _type_name(info)
        bounds = _bounds(info)
        typed = f"{kind} ({bounds})" if bounds else kind
        same = mission_value == default_value
        lines.append(
            f"| `{key}` | {typed} | `{_show(default_value)}` | "
            f"{'=' if same else '`' + _show(mission_value) + '`'} | {info.description or ''} |"
        )
    lines.append("")
    for sub_name, sub_model, sub_default, sub_mission in nested:
        _section(lines, sub_name, sub_model, sub_default, sub_mission)


def render() -> str:
    """The whole reference as Markdown."""
    default = Config()
    mission = load_config(default_config_path())
    lines = [
        "# Configuration reference",
        "",
        "Written by `python -m companion.config_reference` from the models in",
        "`companion/config.py`; do not edit by hand. Every section and key is optional;",
        "unknown keys are an error. *default* is the built-in value, *qball.toml* the",
        "paper's mission (`=` where it keeps the default). `companion check-config FILE`",
        "prints the resolved values of any file.",
        "",
    ]
    for key in Config.model_fields:
        value = getattr(default, key)
        _section(lines, key, type(value), value, getattr(mission, key))
    return "\n".join(lines).rstrip() + "\n"


if __name__ == "__main__":
    sys.stdout.write(render())
