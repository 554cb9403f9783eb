"""Reading a flight log into arrays: complete, cut short, corrupt."""

from __future__ import annotations

import json
import random
from pathlib import Path

import numpy as np
import pytest

from companion.errors import LogFormatError
from companion.report.flight_report import build_flight_figure
from companion.report.log_data import load_flight
from companion.report.snapshots import snapshot_indices
from companion.report.summary_rows import summary_lines


def test_load_flight_gives_one_array_entry_per_record(flight_log: Path) -> None:
    records = [json.loads(line) for line in flight_log.read_text().splitlines()]
    kinds = [r["type"] for r in records]
    flight = load_flight(flight_log)
    assert flight.sample_t_s.size == kinds.count("sample")
    assert flight.waypoint_k.size == kinds.count("waypoint")
    assert len(flight.maps) == kinds.count("map")
    assert flight.summary is not None and not flight.cut_short
    first = next(r for r in records if r["type"] == "sample")
    assert flight.sample_x_m[0] == pytest.approx(first["x"])
    assert bool(flight.detection[0]) == first["detection"]


def test_maps_keep_rows_as_y_and_columns_as_x(flight_log: Path) -> None:
    record = next(
        json.loads(line) for line in flight_log.read_text().splitlines() if '"map"' in line
    )
    snap = load_flight(flight_log).maps[0]
    assert snap.p.shape == tuple(record["shape"])
    x_left, x_right, y_bottom, y_top = snap.extent
    assert x_right - x_left == pytest.approx(record["shape"][1] * record["cell_m"][0])
    assert y_top - y_bottom == pytest.approx(record["shape"][0] * record["cell_m"][1])


def test_phase_names_are_case_insensitive(synthetic_log: Path) -> None:
    flight = load_flight(synthetic_log)  # the synthetic log writes "seek" in lower case
    assert [name for _, name in flight.phases] == ["SURVEY", "SEEK", "FINISH"]
    t_seek = flight.phases[1][0]
    assert flight.phase_at(np.array([t_seek - 0.1, t_seek + 0.1])).tolist() == ["SURVEY", "SEEK"]


def test_a_log_cut_mid_line_loads_without_a_summary(truncated_log: Path) -> None:
    flight = load_flight(truncated_log)
    assert flight.cut_short
    assert flight.sample_t_s.size > 0


def test_a_garbage_line_in_the_middle_names_that_line(corrupt_log: tuple[Path, int]) -> None:
    path, line = corrupt_log
    with pytest.raises(LogFormatError, match=rf"{path.name}:{line}:"):
        load_flight(path)


def test_a_sample_without_a_position_names_its_line(tmp_path: Path, synthetic_log: Path) -> None:
    lines = synthetic_log.read_text().splitlines()
    index = next(i for i, line in enumerate(lines) if '"sample"' in line)
    record = json.loads(lines[index])
    del record["x"]
    lines[index] = json.dumps(record)
    bad = tmp_path / "no_x.jsonl"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(LogFormatError, match=rf"no_x.jsonl:{index + 1}: 'sample' .* 'x'"):
        load_flight(bad)


def test_a_map_whose_p_disagrees_with_its_shape_is_rejected(
    tmp_path: Path, synthetic_log: Path
) -> None:
    lines = synthetic_log.read_text().splitlines()
    index = next(i for i, line in enumerate(lines) if '"map"' in line)
    record = json.loads(lines[index])
    record["p"] = record["p"][:-1]
    lines[index] = json.dumps(record)
    bad = tmp_path / "bad_map.jsonl"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(LogFormatError, match=rf"bad_map.jsonl:{index + 1}: 'map' p has shape"):
        load_flight(bad)


JUNK_VALUES = [None, "x", [], {}, -1, 0, 1e300, True, 3.5, [1, 2], {"x": 1}]


@pytest.mark.parametrize("seed", range(40))
def test_a_mangled_field_gives_a_flight_or_a_named_line_never_a_crash(
    seed: int, synthetic_log: Path, tmp_path: Path
) -> None:
    """One field of one record replaced by junk: loads (and draws) or names its line."""
    rng = random.Random(seed)
    lines = synthetic_log.read_text(encoding="utf-8").splitlines()
    index = rng.randrange(len(lines))
    record = json.loads(lines[index])
    key = rng.choice([k for k in record if k != "type"])
    record[key] = rng.choice(JUNK_VALUES)
    lines[index] = json.dumps(record)
    log = tmp_path / "mangled.jsonl"
    log.write_text("\n".join(lines) + "\n", encoding="utf-8")
    try:
        flight = load_flight(log)
    except LogFormatError as exc:
        assert f"mangled.jsonl:{index + 1}:" in str(exc)
        return
    assert summary_lines(flight)
    snapshot_indices(flight)
    if seed == 0:  # drawing is slow: one whole picture is enough
        build_flight_figure(flight)


@pytest.mark.parametrize(("radius", "shown"), [(None, "0.10"), (1.5, "1.50")])
def test_the_success_row_states_the_missions_own_radius(
    tmp_path: Path, synthetic_log: Path, radius: float | None, shown: str
) -> None:
    """A field log says "error ≤ 1.50 m" (its summary's success_radius_m), an older log
    without the field the Qball's 0.10 m."""
    records = [json.loads(line) for line in synthetic_log.read_text().splitlines()]
    summary = records[-1]
    assert summary["type"] == "summary"
    summary["success"] = True
    summary.pop("success_radius_m", None)
    if radius is not None:
        summary["success_radius_m"] = radius
    path = tmp_path / "flight.jsonl"
    path.write_text("".join(json.dumps(r) + "\n" for r in records))
    rows = dict(summary_lines(load_flight(path)))
    assert rows["success"] == f"yes (error ≤ {shown} m)"
