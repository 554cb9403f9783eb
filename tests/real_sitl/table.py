"""``python -m tests.real_sitl.table RESULTS.jsonl``: the rows the real-SITL tests recorded
(``PLUME_SEEKER_REAL_SITL_RESULTS``) as the Markdown table of docs/benchmarks/real-sitl.md."""

from __future__ import annotations

import json
import sys
from typing import Any

COLUMNS = (
    ("autopilot", "autopilot", "{}"),
    ("run", "run", "{}"),
    ("rc", "rc", "{}"),
    ("status", "status (reason)", "{}"),
    ("error_m", "error", "{:.3f} m"),
    ("waypoints", "wp", "{}"),
    ("time_s", "mission", "{:.0f} s"),
    ("true_max_speed_mps", "true max speed", "{:.3f} m/s"),
    ("true_p95_speed_mps", "true p95 speed", "{:.3f} m/s"),
    ("true_min_height_m", "true min height in SEARCH", "{:.3f} m"),
    ("true_median_height_m", "median height", "{:.3f} m"),
    ("failsafes", "failsafes", "{}"),
)


def cell(row: dict[str, Any], key: str, fmt: str) -> str:
    value = row.get(key)
    if key == "status" and value is not None:
        reason = str(row.get("stop_reason"))
        return f"{value} ({reason if len(reason) <= 60 else reason[:57] + '...'})"
    if key == "failsafes" and value is not None:
        return ", ".join(value) if value else "none"
    if value is None:
        return "-"
    return fmt.format(value)


def table(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| " + " | ".join(title for _, title, _ in COLUMNS) + " |",
        "|" + " --- |" * len(COLUMNS),
    ]
    for row in rows:
        lines.append("| " + " | ".join(cell(row, k, f) for k, _, f in COLUMNS) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print(__doc__, file=sys.stderr)
        return 2
    with open(args[0], encoding="utf-8") as f:
        rows = [json.loads(line) for line in f if line.strip()]
    print(table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
