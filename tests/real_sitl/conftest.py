"""Real-SITL tests: opt-in (``-m real_sitl`` or ``PLUME_SEEKER_REAL_SITL=1``) and
skipped unless the autopilot's binaries are found (tests/real_sitl/autopilots.py)."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.real_sitl.autopilots import (
    ArduCopterSitl,
    Px4Sih,
    RealAutopilot,
    arducopter_binary,
    px4_build_dir,
)


def _asked_for(config: pytest.Config) -> bool:
    markexpr = str(config.getoption("markexpr", "") or "")
    return "real_sitl" in markexpr or os.environ.get("PLUME_SEEKER_REAL_SITL") == "1"


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if _asked_for(config):
        return
    why = "real SITL is opt-in: -m real_sitl (or PLUME_SEEKER_REAL_SITL=1)"
    skip = pytest.mark.skip(reason=why)
    for item in items:
        if "real_sitl" in item.keywords:
            item.add_marker(skip)


def start_autopilot(name: str, workdir: Path) -> RealAutopilot:
    """A started autopilot (the caller stops it), or a skip when it is not built."""
    autopilot: RealAutopilot
    if name == "px4":
        build = px4_build_dir()
        if build is None:
            pytest.skip("PX4 SIH not built (PLUME_SEEKER_PX4 or ~/.cache/plume-seeker/px4)")
        autopilot = Px4Sih(build, workdir)
    else:
        binary = arducopter_binary()
        if binary is None:
            pytest.skip("ArduCopter SITL not built (PLUME_SEEKER_ARDUCOPTER or the cache)")
        autopilot = ArduCopterSitl(binary, workdir)
    try:
        autopilot.start()
    except BaseException:
        autopilot.stop()
        raise
    return autopilot


@pytest.fixture(params=["arducopter", "px4"])
def autopilot(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[RealAutopilot]:
    ap = start_autopilot(str(request.param), tmp_path / str(request.param))
    try:
        yield ap
    finally:
        ap.stop()
