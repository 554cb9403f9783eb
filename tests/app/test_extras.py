"""A board install has no matplotlib or pymavlink: the commands that need them say which
extra to install and exit 2, and ``companion fly`` needs neither."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from companion.extras import missing_extra


def run_without(module: str, argv: list[str]) -> subprocess.CompletedProcess[str]:
    """``companion ARGV`` in a fresh interpreter where ``module`` cannot be imported."""
    code = (
        "import sys\n"
        f"sys.modules[{module!r}] = None  # import fails with ModuleNotFoundError\n"
        "from companion.cli import main\n"
        f"sys.exit(main({argv!r}))\n"
    )
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize(
    ("module", "argv", "extra"),
    [
        ("matplotlib", ["report", "flight.jsonl"], "report"),
        ("pymavlink", ["sitl"], "sitl"),
        ("pymavlink", ["demo", "--no-report"], "sitl"),
    ],
)
def test_a_command_without_its_extra_exits_2_naming_the_extra(
    module: str, argv: list[str], extra: str
) -> None:
    proc = run_without(module, argv)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr
    assert f"plume-seeker[{extra}]" in proc.stderr
    assert module in proc.stderr


def test_fly_imports_neither_matplotlib_nor_pymavlink_nor_scipy(tmp_path: Path) -> None:
    code = (
        "import sys\n"
        "for name in ('matplotlib', 'pymavlink', 'scipy'):\n"
        "    sys.modules[name] = None\n"
        "import companion.mission.flight, companion.commands.fly, companion.sensors.factory\n"
        "import companion.vehicle.mavsdk_vehicle, sim.world, sim.scenarios\n"
        "print('ok')\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "ok"


def test_other_import_errors_are_not_dressed_up_as_a_missing_extra() -> None:
    assert missing_extra(ModuleNotFoundError("x", name="numpy")) is None
    assert missing_extra(ValueError("matplotlib")) is None
    assert "plume-seeker[report]" in str(
        missing_extra(ModuleNotFoundError("x", name="matplotlib.figure"))
    )
