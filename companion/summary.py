"""Mission metrics and the records built from them (DESIGN.md, "Metrics" and "The flight log").

The same names everywhere (bench, flight log, report): ``error_m``, ``success``,
``waypoints``, ``time_s``, ``path_m``, ``battery_left``, ``mean_reading``, ``utility``,
``time_to_localize_s``, ``credible_50`` / ``credible_90``. ``MissionMetrics`` is fed by the
batch simulator and by the flight app alike; ``summary_record`` turns it and the seeker
into the ``summary`` record, ``map_record`` and ``estimate_record`` the others.

Utility (paper section 4.3, eqs. 17–20), our reading of the paper's loose ends:

    U = U_EC + U_PL + U_DS                                                 (17)
    U_EC =  η_ec · B̄        B̄: battery left at the end, in [0, 1]          (18)
    U_PL =  η_pl · P_a      P_a: mean reading / highest reading, in [0, 1]  (19)
    U_DS = −η_ds · d_s      d_s: final distance UAV–source, m               (20)

with η_ec = 1.0 > η_ds = 0.5 /m > η_pl = 0.25 (``UtilityWeights``). P_a is scaled by the
mission's own highest reading so the utility does not depend on the sensor's units; d_s
is the UAV's distance as the paper defines it (the estimate's distance is ``error_m``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from companion.samples import Sample

SUCCESS_RADIUS_M = 0.10  # DESIGN.md: success is error_m <= 0.10 m (the Qball's 2 m arena)
SUCCESS_FRACTION = 0.05  # ... 5 % of the arena's shorter side: 1.5 m over a 30 m field


def success_radius_m(bounds: tuple[float, float, float, float]) -> float:
    """Success radius for an arena (x_min, x_max, y_min, y_max): 5 % of its shorter side.

    The Qball's 2 m arena gives DESIGN.md's 0.10 m exactly; config/field.toml's 30 m
    field 1.5 m (issue 16).
    """
    x_min, x_max, y_min, y_max = bounds
    return SUCCESS_FRACTION * min(x_max - x_min, y_max - y_min)


@dataclass(frozen=True)
class UtilityWeights:
    """η_ec > η_ds > η_pl of eqs. 18–20."""

    eta_ec: float = 1.0
    eta_ds: float = 0.5  # per metre
    eta_pl: float = 0.25

    def __post_init__(self) -> None:
        if not self.eta_ec > self.eta_ds > self.eta_pl >= 0.0:
            raise ValueError("utility weights must satisfy eta_ec > eta_ds > eta_pl >= 0")

    def describe(self) -> str:
        return (
            f"U = {self.eta_ec}*battery_left + {self.eta_pl}*mean_reading/max_reading"
            f" - {self.eta_ds}*final_distance_m (eqs. 17-20)"
        )

    def to_record(self) -> dict[str, float]:
        return {"eta_ec": self.eta_ec, "eta_ds": self.eta_ds, "eta_pl": self.eta_pl}


def utility(
    battery_left: float,
    mean_reading: float,
    max_reading: float,
    final_distance_m: float,
    weights: UtilityWeights,
) -> float:
    """Eqs. 17–20 with P_a = mean_reading / max_reading (0 when nothing was read)."""
    p_a = mean_reading / max_reading if max_reading > 0.0 else 0.0
    u_ec = weights.eta_ec * battery_left  # eq. 18
    u_pl = weights.eta_pl * p_a  # eq. 19
    u_ds = -weights.eta_ds * final_distance_m  # eq. 20
    return u_ec + u_pl + u_ds  # eq. 17


class MissionMetrics:
    """Accumulates what the summary needs while the mission runs (pure, no clock).

    ``source_xy`` is the truth when the scenario knows it (simulation); with it the
    running estimate gives ``time_to_localize_s``: the first time after which the
    estimate stayed within ``success_radius_m`` (default ``SUCCESS_RADIUS_M``; a mission
    passes :func:`success_radius_m` of its arena) to the end.
    """

    def __init__(
        self,
        source_xy: tuple[float, float] | None = None,
        success_radius_m: float = SUCCESS_RADIUS_M,
    ) -> None:
        if not success_radius_m > 0.0:
            raise ValueError("success_radius_m must be positive")
        self.source_xy = source_xy
        self.success_radius_m = float(success_radius_m)
        self.samples = 0
        self._reading_sum = 0.0
        self.max_reading = 0.0
        self.path_m = 0.0
        self.time_s = 0.0
        self.position: tuple[float, float] | None = None
        self._localized_since: float | None = None

    def on_sample(self, sample: Sample) -> None:
        """A reading (counts for mean_reading) at the UAV's position; path accumulates."""
        self.on_position(sample.t_s, sample.x_m, sample.y_m)
        self.samples += 1
        self._reading_sum += sample.reading
        self.max_reading = max(self.max_reading, sample.reading)

    def on_position(self, t_s: float, x_m: float, y_m: float) -> None:
        if self.position is not None:
            self.path_m += math.hypot(x_m - self.position[0], y_m - self.position[1])
        self.position = (x_m, y_m)
        self.time_s = max(self.time_s, t_s)

    def on_estimate(self, t_s: float, x_m: float, y_m: float) -> None:
        """The running source estimate at t_s (for time_to_localize_s)."""
        if self.source_xy is None:
            return
        err = math.hypot(x_m - self.source_xy[0], y_m - self.source_xy[1])
        if err <= self.success_radius_m:
            if self._localized_since is None:
                self._localized_since = t_s
        else:
            self._localized_since = None

    @property
    def mean_reading(self) -> float:
        return self._reading_sum / self.samples if self.samples else 0.0

    @property
    def time_to_localize_s(self) -> float | None:
        return self._localized_since


def estimate_record(x_m: float, y_m: float, method: str) -> dict[str, Any]:
    """Fields of an ``estimate`` log record."""
    return {"x": x_m, "y": y_m, "method": method}


def map_record(seeker: Any) -> dict[str, Any]:
    """Fields of a ``map`` log record: shape [n_y, n_x], cell_m, origin_m, p (rows y), and
    ``region_p``, the map the credible regions are taken from, when it is not ``p``."""
    lmap = seeker.lmap
    record: dict[str, Any] = dict(lmap.to_record())
    region_p = seeker.credible_p()
    if region_p is not lmap.p:
        record["region_p"] = region_p.tolist()
    return record


def _credible(seeker: Any, mass: float) -> dict[str, Any]:
    """{"mass", "cells", "bbox_m": [x_min, x_max, y_min, y_max]} of the credible region."""
    record: dict[str, Any] = seeker.credible_region(mass).to_record()
    return record


def summary_record(
    seeker: Any,
    metrics: MissionMetrics,
    battery_left: float,
    status: str,
    weights: UtilityWeights | None = None,
) -> dict[str, Any]:
    """Fields of the ``summary`` record (DESIGN.md): status, estimate, credible regions,
    the metrics, and with a known truth ``source`` and ``error_m``.

    ``seeker`` is a :class:`companion.seeker.Seeker` (typed loosely to keep this module
    free of the estimator import).
    """
    weights = UtilityWeights() if weights is None else weights
    est = seeker.estimate()
    position = metrics.position
    rec: dict[str, Any] = {
        "status": status,
        "stop_reason": seeker.stop_reason,
        "planner": seeker.planner,
        "estimate": {"x": est.x_m, "y": est.y_m, "method": est.method},
        "credible_50": _credible(seeker, 0.5),
        "credible_90": _credible(seeker, 0.9),
        "waypoints": len(seeker.waypoints),
        "time_s": metrics.time_s,
        "path_m": metrics.path_m,
        "battery_left": battery_left,
        "mean_reading": metrics.mean_reading,
        "max_reading": metrics.max_reading,
        "samples": metrics.samples,
        "detections": int(seeker.detections),
        "final_position": None if position is None else {"x": position[0], "y": position[1]},
        "utility_weights": weights.to_record(),
    }
    if metrics.source_xy is not None:
        sx, sy = metrics.source_xy
        error_m = math.hypot(est.x_m - sx, est.y_m - sy)
        final_distance_m = (
            error_m if position is None else math.hypot(position[0] - sx, position[1] - sy)
        )
        rec.update(
            source={"x": sx, "y": sy},
            error_m=error_m,
            success=error_m <= metrics.success_radius_m,
            success_radius_m=metrics.success_radius_m,
            final_distance_m=final_distance_m,
            utility=utility(
                battery_left, metrics.mean_reading, metrics.max_reading, final_distance_m, weights
            ),
            time_to_localize_s=metrics.time_to_localize_s,
        )
    else:
        rec.update(
            error_m=None,
            success=None,
            final_distance_m=None,
            utility=None,
            time_to_localize_s=None,
        )
    return rec
