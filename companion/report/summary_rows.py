"""The short text of a flight: the rows of the picture's text block and the HTML table."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from companion.report.credible import credible_mask
from companion.report.log_data import FlightData

CUT_SHORT_NOTE = "log ends without a summary (cut short?)"


def _fmt(value: Any, spec: str, unit: str = "") -> str:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        return "—"
    return f"{value:{spec}}{unit}"


def summary_lines(flight: FlightData) -> list[tuple[str, str]]:
    """(label, value) pairs of the text block; the same rows as the HTML table."""
    rows: list[tuple[str, str]] = []
    s = flight.summary
    if s is None:
        rows.append(("status", "unknown"))
        rows.append(("last record", _fmt(flight.last_t_s, ".1f", " s")))
        rows.append(("waypoints", str(int(flight.waypoint_k.size))))
    else:
        status = str(s.get("status", "—"))
        if s.get("stop_reason"):
            status += f" ({s['stop_reason']})"
        rows.append(("status", status))
        if isinstance(s.get("success"), bool):
            radius = s.get("success_radius_m", 0.10)  # logs before issue 16: the Qball's
            radius = radius if isinstance(radius, int | float) else 0.10
            rows.append(("success", f"yes (error ≤ {radius:.2f} m)" if s["success"] else "no"))
        rows.append(("error", _fmt(s.get("error_m"), ".3f", " m")))
        rows.append(("mission time", _fmt(s.get("time_s"), ".1f", " s")))
        rows.append(("waypoints", _fmt(s.get("waypoints"), "d")))
        rows.append(("path", _fmt(s.get("path_m"), ".2f", " m")))
        battery = s.get("battery_left")
        percent = 100.0 * battery if isinstance(battery, int | float) else None
        rows.append(("battery left", _fmt(percent, ".0f", " %")))
        rows.append(("utility", _fmt(s.get("utility"), ".3f")))
        if "time_to_localize_s" in s:
            ttl = s["time_to_localize_s"]
            rows.append(("localized at", "never" if ttl is None else _fmt(ttl, ".1f", " s")))
        if "loop_lag_p99_ms" in s:
            rows.append(("loop lag p99", _fmt(s.get("loop_lag_p99_ms"), ".1f", " ms")))
    est = flight.final_estimate_m
    if est is not None:
        logged = (flight.summary or {}).get("estimate")
        method = logged.get("method") if isinstance(logged, dict) else None
        how = f" from {method}" if isinstance(method, str) and method else ""
        rows.append(("estimate", f"({est[0]:.3f}, {est[1]:.3f}) m{how}"))
    src = flight.source_m
    if src is not None:
        rows.append(("true source", f"({src[0]:.3f}, {src[1]:.3f}) m"))
    if flight.maps:
        last = flight.maps[-1]
        cell_area = last.cell_x_m * last.cell_y_m
        for q in (0.5, 0.9):
            cells = int(credible_mask(last.credible_p, q).sum())
            noun = "cell" if cells == 1 else "cells"
            rows.append((f"{q:.0%} region", f"{cells} {noun}, {cells * cell_area:.2f} m²"))
    if flight.wind_u_mps.size and np.any(np.isfinite(flight.wind_u_mps)):
        u = float(np.nanmean(flight.wind_u_mps))
        v = float(np.nanmean(flight.wind_v_mps))
        towards_deg = math.degrees(math.atan2(v, u)) % 360.0
        rows.append(("mean wind", f"{math.hypot(u, v):.3f} m/s to {towards_deg:.0f}°"))
    if flight.failsafes:
        kinds = sorted({str(f.get("name", f.get("kind", "?"))) for f in flight.failsafes})
        rows.append(("failsafes", f"{len(flight.failsafes)} ({', '.join(kinds)})"))
    return rows


def _is_num(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _section(cfg: dict[str, Any], key: str) -> dict[str, Any]:
    value = cfg.get(key)
    return value if isinstance(value, dict) else {}


def flight_title(flight: FlightData) -> str:
    cfg = flight.config
    truth = flight.scenario or {}
    summary = flight.summary or {}
    scenario = _section(cfg, "scenario")
    planner = _section(cfg, "planner")
    parts = [flight.path.name]
    name = truth.get("name", scenario.get("name"))
    if name is not None:
        parts.append(f"scenario {name}, seed {truth.get('seed', scenario.get('seed', '?'))}")
    wind = summary.get("wind", truth.get("wind_kind"))
    if wind is not None:
        parts.append(f"wind {wind}")
    planner_name = summary.get("planner", planner.get("name"))
    if planner_name is not None:
        parts.append(f"planner {planner_name}")
    return "  ·  ".join(parts)
