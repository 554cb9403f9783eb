"""Generated configs: a valid mission, or exit 2 naming the key; never a traceback.

Each example is config/qball.toml with a few keys changed (any TOML value: numbers far
out of range, NaN and inf, wrong types, tables, arrays), removed, or unknown ones added,
through ``companion check-config`` (in-process: its exit code and stderr). A few valid
ones then fly ``companion simulate`` in a subprocess.
"""

from __future__ import annotations

import contextlib
import io
import subprocess
import sys
import tomllib
from pathlib import Path
from typing import Any

import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from companion.cli import main
from companion.config import default_config_path
from tests.fuzz.budget import examples, timeout_s

BASE: dict[str, Any] = tomllib.loads(default_config_path().read_text(encoding="utf-8"))


def _leaves(table: dict[str, Any], prefix: tuple[str, ...] = ()) -> list[tuple[str, ...]]:
    out: list[tuple[str, ...]] = []
    for key, value in table.items():
        if isinstance(value, dict):
            out.extend(_leaves(value, (*prefix, key)))
        else:
            out.append((*prefix, key))
    return out


LEAVES = _leaves(BASE)
SECTIONS = sorted({leaf[:-1] for leaf in LEAVES if len(leaf) > 1})

scalars = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-1e3, max_value=1e3),
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.integers(min_value=-3, max_value=100),
    st.booleans(),
    st.text(max_size=12),
    st.sampled_from(["", "inf", "nan", "land", "hold", "mavlink", "virtual", "exp3"]),
)
values = st.one_of(
    scalars,
    st.lists(scalars, max_size=4),
    st.lists(st.lists(st.floats(min_value=-3, max_value=3), max_size=3), max_size=5),
    st.dictionaries(st.text(min_size=1, max_size=6), scalars, max_size=2),
)
keys = st.text(alphabet="abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=12)


@st.composite
def mutations(draw: st.DrawFn) -> tuple[dict[str, Any], list[tuple[str, tuple[str, ...]]]]:
    """(the changed config, what was done: ("set" | "add" | "del", the key's path))."""
    data = tomllib.loads(tomli_w.dumps(BASE))  # a deep copy
    done: list[tuple[str, tuple[str, ...]]] = []
    for _ in range(draw(st.integers(min_value=1, max_value=3))):
        kind = draw(st.sampled_from(["set", "set", "set", "add", "del"]))
        if kind == "add":
            section = draw(st.sampled_from([(), *SECTIONS]))
            path = (*section, draw(keys))
        else:
            path = draw(st.sampled_from(LEAVES))
        table = data
        for part in path[:-1]:
            if not isinstance(table.get(part), dict):
                table[part] = {}
            table = table[part]
        if kind == "del":
            table.pop(path[-1], None)
        else:
            table[path[-1]] = draw(values)
        done.append((kind, path))
    return data, done


def _check_config(path: Path) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        rc = main(["check-config", str(path)])
    return rc, err.getvalue()


def _named(err: str, done: list[tuple[str, tuple[str, ...]]]) -> bool:
    """The message names a changed key: its dotted path, or (for a rule across a
    section's keys) its section and the rule's own key names."""
    for _, path in done:
        dotted = ".".join(path)
        section = ".".join(path[:-1])
        if dotted in err or (section and f"{section}: Value error" in err):
            return True
    return False


@pytest.mark.timeout(timeout_s())
@settings(
    max_examples=examples(150, 5000),
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(mutations())
def test_a_changed_config_is_valid_or_exit_2_naming_the_key(
    tmp_path: Path, case: tuple[dict[str, Any], list[tuple[str, tuple[str, ...]]]]
) -> None:
    data, done = case
    path = tmp_path / "fuzzed.toml"
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    rc, err = _check_config(path)  # an exception here (a traceback) fails the test
    assert rc in (0, 2), (rc, err)
    if rc == 2:
        assert _named(err, done), (done, err)
        assert str(path) in err


@st.composite
def nudged(draw: st.DrawFn) -> tuple[dict[str, Any], list[tuple[str, tuple[str, ...]]]]:
    """Numbers moved to the edge of plausible: x 0, 0.5 or 2, or negated."""
    data = tomllib.loads(tomli_w.dumps(BASE))
    numeric = [
        p
        for p in LEAVES
        if p[0] not in ("logging", "sitl")
        and isinstance(_get(BASE, p), int | float)
        and not isinstance(_get(BASE, p), bool)
    ]
    done = []
    for path in draw(st.lists(st.sampled_from(numeric), min_size=1, max_size=2, unique=True)):
        factor = draw(st.sampled_from([0.0, 0.5, 2.0, -1.0]))
        table = data
        for part in path[:-1]:
            table = table[part]
        old = table[path[-1]]
        table[path[-1]] = type(old)(old * factor)
        done.append(("set", path))
    return data, done


def _get(table: dict[str, Any], path: tuple[str, ...]) -> Any:
    for part in path:
        table = table[part]
    return table


@pytest.mark.timeout(timeout_s())
@settings(
    max_examples=examples(6, 100),
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(nudged())
def test_a_nudged_config_simulates_or_exits_2_never_a_traceback(
    tmp_path: Path, case: tuple[dict[str, Any], list[tuple[str, tuple[str, ...]]]]
) -> None:
    data, done = case
    path = tmp_path / "fuzzed.toml"
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    done_run = subprocess.run(
        [sys.executable, "-m", "companion.cli", "simulate", "--config", str(path), "--json"],
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert "Traceback" not in done_run.stderr, (done, done_run.stderr[-3000:])
    assert done_run.returncode in (0, 1, 2), (done, done_run.returncode)
    if done_run.returncode == 2:
        assert _named(done_run.stderr, done), (done, done_run.stderr)
