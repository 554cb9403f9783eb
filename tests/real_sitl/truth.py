"""The autopilot simulator's ground truth, as the tests measure it.

``TruthTrack`` holds what the simulator itself says the vehicle did (PX4 SIH:
HIL_STATE_QUATERNION from its ground-truth topics; ArduPilot SITL: SIM_STATE), on the
test's ``time.monotonic`` clock, in a local NED frame whose origin is where the vehicle
stood at the first sample: north and east in metres, ``height_m`` above that ground.
Both carry the position as 1e-7 degrees (about 1 cm here); the velocities are the
simulator's own (PX4: cm/s, ArduPilot: float m/s).
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np

from sim.sitl.geo import GeoOrigin


@dataclass(frozen=True, slots=True)
class TruthSample:
    t: float  # time.monotonic()
    north_m: float
    east_m: float
    height_m: float  # above the ground where the first sample stood
    vn_mps: float
    ve_mps: float
    vd_mps: float

    @property
    def speed_mps(self) -> float:
        return math.hypot(self.vn_mps, self.ve_mps)


@dataclass(frozen=True, slots=True)
class TruthStats:
    samples: int
    max_speed_mps: float
    p95_speed_mps: float
    min_height_m: float
    median_height_m: float
    max_height_m: float
    min_height_at_s: float  # seconds into the window

    def to_record(self) -> dict[str, float | int]:
        return {
            "truth_samples": self.samples,
            "true_max_speed_mps": self.max_speed_mps,
            "true_p95_speed_mps": self.p95_speed_mps,
            "true_min_height_m": self.min_height_m,
            "true_median_height_m": self.median_height_m,
            "true_max_height_m": self.max_height_m,
            "true_min_height_at_s": self.min_height_at_s,
        }


class TruthTrack:
    """Thread-safe list of ground-truth samples (appended by a link's reader thread)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._samples: list[TruthSample] = []
        self.origin: GeoOrigin | None = None

    def add_geodetic(
        self,
        t: float,
        lat_deg: float,
        lon_deg: float,
        alt_m: float,
        vn_mps: float,
        ve_mps: float,
        vd_mps: float,
    ) -> TruthSample:
        if self.origin is None:
            self.origin = GeoOrigin(lat_deg, lon_deg, alt_m)
        north, east, down = self.origin.to_ned(lat_deg, lon_deg, alt_m)
        sample = TruthSample(t, north, east, -down, vn_mps, ve_mps, vd_mps)
        with self._lock:
            self._samples.append(sample)
        return sample

    def last(self) -> TruthSample | None:
        with self._lock:
            return self._samples[-1] if self._samples else None

    def between(self, t0: float, t1: float) -> list[TruthSample]:
        with self._lock:
            return [s for s in self._samples if t0 <= s.t <= t1]

    def __len__(self) -> int:
        with self._lock:
            return len(self._samples)

    def stats(self, t0: float, t1: float) -> TruthStats | None:
        window = self.between(t0, t1)
        if not window:
            return None
        speed = np.array([s.speed_mps for s in window])
        height = np.array([s.height_m for s in window])
        return TruthStats(
            samples=len(window),
            max_speed_mps=float(speed.max()),
            p95_speed_mps=float(np.percentile(speed, 95)),
            min_height_m=float(height.min()),
            median_height_m=float(np.median(height)),
            max_height_m=float(height.max()),
            min_height_at_s=window[int(height.argmin())].t - t0,
        )
