"""docs/config.md is written from the config models: it must be current and complete."""

from __future__ import annotations

from pathlib import Path

from companion.config import Config
from companion.config_reference import render

DOC = Path(__file__).resolve().parent.parent / "docs" / "config.md"


def test_the_committed_reference_is_current() -> None:
    assert DOC.read_text(encoding="utf-8") == render(), (
        "docs/config.md is stale: run `python -m companion.config_reference > docs/config.md`"
    )


def test_every_section_and_key_is_listed() -> None:
    text = render()
    for section, value in Config().model_dump().items():
        assert f"### `[{section}]`" in text
        for key, sub in value.items():
            if isinstance(sub, dict) and key != "params":
                assert f"### `[{section}.{key}]`" in text
            else:
                assert f"| `{key}` |" in text
