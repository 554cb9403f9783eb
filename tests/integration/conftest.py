"""Fixtures of the end-to-end flights (helpers in tests/integration/sitl_flight.py)."""

from __future__ import annotations

import pytest

from companion.config import Config, default_config_path, load_config


@pytest.fixture(scope="session")
def qball() -> Config:
    """The paper's Qball mission, config/qball.toml."""
    return load_config(default_config_path())
