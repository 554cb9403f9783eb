"""``--sweep section.key=v1,v2``: parsing, the product, the config each point flies, rows."""

from __future__ import annotations

import pytest

from companion.cli import main
from companion.config import default_config_path, load_config
from companion.errors import ConfigError
from companion.provenance import config_hash
from sim.bench import aggregate, format_table, make_trials, run_trials
from sim.sweep import Sweep, apply_point, parse_sweep, point_label, sweep_points

QBALL = load_config(default_config_path())
CONFIG = str(default_config_path())


def test_values_are_read_as_toml_and_bare_words_as_strings() -> None:
    assert parse_sweep("planner.gamma_m=0.2,0.3") == Sweep("planner.gamma_m", (0.2, 0.3))
    assert parse_sweep(" world.model = builtin, filament ") == Sweep(
        "world.model", ("builtin", "filament")
    )
    sweep = parse_sweep('a.b=true,3,"x y",inf')
    assert sweep.values == (True, 3, "x y", float("inf"))
    assert isinstance(sweep.values[1], int)


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("planner.gamma_m", "expected section.key=v1,v2"),
        ("gamma_m=0.2", "expected section.key=v1,v2"),
        ("=0.2", "expected section.key=v1,v2"),
        ("planner.gamma_m=0.2,,0.3", "comma-separated list of values"),
        ("planner.gamma_m=0.2,0.2", "given twice"),
        ("arena.x=[1]", "only single values"),
    ],
)
def test_bad_specs_are_config_errors(spec: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        parse_sweep(spec)


def test_several_sweeps_make_their_product_the_first_varying_slowest() -> None:
    points = sweep_points([parse_sweep("a.x=1,2"), parse_sweep("b.y=u,v,w")])
    assert points == [
        (("a.x", x), ("b.y", y)) for x in (1, 2) for y in ("u", "v", "w")
    ]  # fmt: skip
    assert sweep_points([]) == [()]
    with pytest.raises(ConfigError, match="swept twice"):
        sweep_points([parse_sweep("a.x=1"), parse_sweep("a.x=2")])
    assert point_label(points[0]) == "a.x=1 b.y=u"


def test_a_point_sets_nested_keys_and_validates_them() -> None:
    cfg = apply_point(QBALL, (("planner.gamma_m", 0.2), ("world.wind.direction", "random")))
    assert cfg.planner.gamma_m == 0.2 and cfg.world.wind.direction == "random"
    assert QBALL.planner.gamma_m == 0.30  # the config itself is untouched
    assert apply_point(QBALL, ()) is QBALL
    with pytest.raises(ConfigError, match="no config section 'planer'"):
        apply_point(QBALL, (("planer.gamma_m", 0.2),))
    with pytest.raises(ConfigError, match="unknown key 'gama_m'"):
        apply_point(QBALL, (("planner.gamma_m", 0.2), ("planner.gama_m", 0.2)))
    with pytest.raises(ConfigError, match=r"planner\.gamma_m=-0\.1: planner\.gamma_m"):
        apply_point(QBALL, (("planner.gamma_m", -0.1),))


def test_each_point_is_a_row_flying_the_same_seeds_with_its_own_config() -> None:
    points = sweep_points([parse_sweep("planner.gamma_m=0.2,0.3")])
    trials = make_trials(["exp1"], ["isa-lmls"], [None], 1, first_seed=3, sweeps=points)
    rows = aggregate(trials, run_trials(QBALL, trials))
    assert [r["sweep"] for r in rows] == [{"planner.gamma_m": 0.2}, {"planner.gamma_m": 0.3}]
    assert [r["sweep_label"] for r in rows] == ["planner.gamma_m=0.2", "planner.gamma_m=0.3"]
    for row, point in zip(rows, points, strict=True):
        flown = config_hash(apply_point(QBALL, point))
        assert row["config_sha256"] == flown
        assert [t["config_sha256"] for t in row["trials_detail"]] == [flown]
        assert [t["seed"] for t in row["trials_detail"]] == [3]
    # the spacing changes the mission: the waypoints differ
    assert rows[0]["trials_detail"][0]["path_m"] != rows[1]["trials_detail"][0]["path_m"]
    header = format_table(rows).splitlines()[0].split()
    assert "sweep" in header
    unswept = make_trials(["exp1"], ["isa-lmls"], [None], 1, first_seed=3)
    plain = aggregate(unswept, run_trials(QBALL, unswept))
    assert plain[0]["sweep"] == {} and "sweep_label" not in plain[0]
    assert plain[0]["config_sha256"] == config_hash(QBALL)
    assert "sweep" not in format_table(plain).splitlines()[0].split()


@pytest.mark.parametrize(
    ("sweep", "message"),
    [
        ("planner.gamma_m=0.2,-1", "planner.gamma_m=-1"),
        ("planner.nope=1", "unknown key 'nope'"),
        ("planner.gamma_m", "expected section.key=v1,v2"),
    ],
)
def test_a_bad_sweep_exits_2_before_any_mission(
    sweep: str, message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["bench", "--config", CONFIG, "--scenarios", "exp1", "--planners", "gs",
            "--trials", "1", "--sweep", sweep]  # fmt: skip
    assert main(args) == 2
    captured = capsys.readouterr()
    assert "companion bench: --sweep" in captured.err and message in captured.err
    assert "trials" not in captured.err  # no progress: nothing flew
