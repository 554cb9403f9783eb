"""Fault injection: the ``--faults`` spec (``FaultSpec``) and the live fault state.

Spec syntax (comma-separated ``key=value`` items; a key may repeat; times are simulated
seconds since the stand-in started, a window is ``T:D`` = from T for D seconds, ``T`` alone
or ``D = inf`` = from T on, a bare key = the whole run):

    loss=10                 drop 10 % of the datagrams, each direction, independently
    latency_ms=50           add 50 ms (wall clock) to every datagram, each direction
    cut=30:5                no datagram in or out from t = 30 s for 5 s
    drop_setpoints=30:1.5   offboard setpoints are dropped on arrival (a gap in the stream)
    glitch=40:1.5[:-0.5]    at t = 40 s the position estimate jumps 1.5 m north (-0.5 m east)
    gas_nan=20:5            the gas reading is NaN
    gas_stuck=20:5          the gas reading freezes at its last value
    gas_dropout=20:5        no gas message at all
    wind_missing[=T:D]      no WIND_COV
    battery_unknown=T:D     the charge is reported unknown (battery_remaining -1)
    drain=3                 the battery drains 3x faster
    reject_offboard=2       the next 2 OFFBOARD mode requests get TEMPORARILY_REJECTED
    reject_arm=1            the next arm request gets TEMPORARILY_REJECTED
    low_battery=60          at t = 60 s the charge drops to the low-battery threshold

``SitlAutopilot.inject`` applies the same faults live.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

# The faults that are time windows (FaultState's list attributes of the same names).
WINDOW_FAULTS = (
    "cut",
    "drop_setpoints",
    "gas_nan",
    "gas_stuck",
    "gas_dropout",
    "wind_missing",
    "battery_unknown",
)


@dataclass(frozen=True)
class Window:
    """A time window in simulated seconds: [start_s, start_s + duration_s)."""

    start_s: float
    duration_s: float = math.inf

    def contains(self, t_s: float) -> bool:
        return self.start_s <= t_s < self.start_s + self.duration_s

    def __str__(self) -> str:
        if math.isinf(self.duration_s):
            return f"{self.start_s:g}"
        return f"{self.start_s:g}:{self.duration_s:g}"


@dataclass(frozen=True)
class Glitch:
    t_s: float
    north_m: float
    east_m: float = 0.0


@dataclass(frozen=True)
class FaultSpec:
    """Faults scheduled for a run (see the module docstring for the text form)."""

    loss_percent: float = 0.0
    latency_ms: float = 0.0
    cut: tuple[Window, ...] = ()
    drop_setpoints: tuple[Window, ...] = ()
    glitch: tuple[Glitch, ...] = ()
    gas_nan: tuple[Window, ...] = ()
    gas_stuck: tuple[Window, ...] = ()
    gas_dropout: tuple[Window, ...] = ()
    wind_missing: tuple[Window, ...] = ()
    battery_unknown: tuple[Window, ...] = ()
    drain: float = 1.0
    reject_offboard: int = 0
    reject_arm: int = 0
    low_battery: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if not 0.0 <= self.loss_percent <= 100.0:
            raise ValueError(f"loss must be within 0..100 %, got {self.loss_percent:g}")
        if not 0.0 <= self.latency_ms <= 10_000.0:
            raise ValueError(f"latency_ms must be within 0..10000, got {self.latency_ms:g}")
        if not 0.0 < self.drain <= 1000.0:
            raise ValueError(f"drain must be a factor in (0, 1000], got {self.drain:g}")
        if self.reject_offboard < 0 or self.reject_arm < 0:
            raise ValueError("reject_offboard / reject_arm must be >= 0")

    @classmethod
    def parse(cls, text: str) -> FaultSpec:
        """Parse the spec text; ValueError names the offending item."""
        values: dict[str, object] = {}
        windows: dict[str, list[Window]] = {k: [] for k in WINDOW_FAULTS}
        glitches: list[Glitch] = []
        low: list[float] = []
        for raw in text.split(","):
            item = raw.strip()
            if not item:
                continue
            key, _, value = item.partition("=")
            key = key.strip()
            value = value.strip()
            try:
                if key in WINDOW_FAULTS:
                    windows[key].append(_window(value))
                elif key == "glitch":
                    glitches.append(_glitch(value))
                elif key == "low_battery":
                    low.append(_number(value or "0", nonneg=True))
                elif key in ("loss", "latency_ms", "drain"):
                    values[key] = _number(value, nonneg=True)
                elif key in ("reject_offboard", "reject_arm"):
                    values[key] = _count(value)
                else:
                    raise ValueError("unknown fault")
            except ValueError as exc:
                raise ValueError(f"fault spec item {item!r}: {exc}") from exc
        return cls(
            loss_percent=float(values.get("loss", 0.0)),  # type: ignore[arg-type]
            latency_ms=float(values.get("latency_ms", 0.0)),  # type: ignore[arg-type]
            drain=float(values.get("drain", 1.0)),  # type: ignore[arg-type]
            reject_offboard=int(values.get("reject_offboard", 0)),  # type: ignore[call-overload]
            reject_arm=int(values.get("reject_arm", 0)),  # type: ignore[call-overload]
            glitch=tuple(glitches),
            low_battery=tuple(low),
            **{k: tuple(v) for k, v in windows.items()},
        )

    def __str__(self) -> str:
        items: list[str] = []
        if self.loss_percent:
            items.append(f"loss={self.loss_percent:g}")
        if self.latency_ms:
            items.append(f"latency_ms={self.latency_ms:g}")
        for key in WINDOW_FAULTS:
            items.extend(f"{key}={w}" for w in getattr(self, key))
        for g in self.glitch:
            items.append(f"glitch={g.t_s:g}:{g.north_m:g}:{g.east_m:g}")
        if self.drain != 1.0:
            items.append(f"drain={self.drain:g}")
        if self.reject_offboard:
            items.append(f"reject_offboard={self.reject_offboard}")
        if self.reject_arm:
            items.append(f"reject_arm={self.reject_arm}")
        items.extend(f"low_battery={t:g}" for t in self.low_battery)
        return ",".join(items)

    def merged(self, other: FaultSpec) -> FaultSpec:
        """Both specs' faults (scalars: ``other`` wins where it sets one)."""
        base = FaultSpec()
        return replace(
            self,
            loss_percent=other.loss_percent or self.loss_percent,
            latency_ms=other.latency_ms or self.latency_ms,
            drain=other.drain if other.drain != base.drain else self.drain,
            reject_offboard=other.reject_offboard or self.reject_offboard,
            reject_arm=other.reject_arm or self.reject_arm,
            cut=self.cut + other.cut,
            drop_setpoints=self.drop_setpoints + other.drop_setpoints,
            glitch=self.glitch + other.glitch,
            gas_nan=self.gas_nan + other.gas_nan,
            gas_stuck=self.gas_stuck + other.gas_stuck,
            gas_dropout=self.gas_dropout + other.gas_dropout,
            wind_missing=self.wind_missing + other.wind_missing,
            battery_unknown=self.battery_unknown + other.battery_unknown,
            low_battery=self.low_battery + other.low_battery,
        )


def _number(text: str, *, nonneg: bool = False) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{text!r} is not a number") from None
    if math.isnan(value) or (nonneg and value < 0.0):
        raise ValueError(f"{text!r} must be a number >= 0")
    return value


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise ValueError(f"{text!r} is not a whole number") from None
    if value < 0:
        raise ValueError(f"{text!r} must be >= 0")
    return value


def _window(text: str) -> Window:
    if not text:
        return Window(0.0)
    start, _, duration = text.partition(":")
    t = _number(start, nonneg=True)
    if math.isinf(t):
        raise ValueError("the start time must be finite")
    d = _number(duration, nonneg=True) if duration else math.inf
    if d == 0.0:
        raise ValueError("the duration must be > 0")
    return Window(t, d)


def _glitch(text: str) -> Glitch:
    parts = text.split(":")
    if len(parts) not in (2, 3):
        raise ValueError("expected T:NORTH_M[:EAST_M]")
    t = _number(parts[0], nonneg=True)
    north = _number(parts[1])
    east = _number(parts[2]) if len(parts) == 3 else 0.0
    if not all(math.isfinite(v) for v in (t, north, east)) or max(abs(north), abs(east)) > 1e3:
        raise ValueError("glitch values must be finite, jumps within 1000 m")
    return Glitch(t, north, east)


@dataclass
class FaultState:
    """The faults in force now; the scheduled ones plus whatever ``inject`` added live."""

    loss_percent: float = 0.0
    latency_ms: float = 0.0
    cut: list[Window] = field(default_factory=list)
    drop_setpoints: list[Window] = field(default_factory=list)
    gas_nan: list[Window] = field(default_factory=list)
    gas_stuck: list[Window] = field(default_factory=list)
    gas_dropout: list[Window] = field(default_factory=list)
    wind_missing: list[Window] = field(default_factory=list)
    battery_unknown: list[Window] = field(default_factory=list)
    pending_glitches: list[Glitch] = field(default_factory=list)
    pending_low_battery: list[float] = field(default_factory=list)
    drain: float = 1.0
    reject_offboard: int = 0
    reject_arm: int = 0
    reject_land: int = 0  # live only (inject): the next n land / RTL requests are refused
    reject_rtl: int = 0

    @classmethod
    def from_spec(cls, spec: FaultSpec) -> FaultState:
        return cls(
            loss_percent=spec.loss_percent,
            latency_ms=spec.latency_ms,
            cut=list(spec.cut),
            drop_setpoints=list(spec.drop_setpoints),
            gas_nan=list(spec.gas_nan),
            gas_stuck=list(spec.gas_stuck),
            gas_dropout=list(spec.gas_dropout),
            wind_missing=list(spec.wind_missing),
            battery_unknown=list(spec.battery_unknown),
            pending_glitches=sorted(spec.glitch, key=lambda g: g.t_s),
            pending_low_battery=sorted(spec.low_battery),
            drain=spec.drain,
            reject_offboard=spec.reject_offboard,
            reject_arm=spec.reject_arm,
        )

    def clear(self) -> None:
        """End every fault (scheduled and live), in place: the links keep this object."""
        for name, value in vars(FaultState()).items():
            setattr(self, name, value)

    @staticmethod
    def active(windows: list[Window], t_s: float) -> bool:
        return any(w.contains(t_s) for w in windows)

    def link_cut(self, t_s: float) -> bool:
        return self.active(self.cut, t_s)

    def drop_datagram(self, rng: np.random.Generator) -> bool:
        return self.loss_percent > 0.0 and float(rng.random()) * 100.0 < self.loss_percent

    def due_glitches(self, t_s: float) -> list[Glitch]:
        due = [g for g in self.pending_glitches if g.t_s <= t_s]
        self.pending_glitches = [g for g in self.pending_glitches if g.t_s > t_s]
        return due

    def due_low_battery(self, t_s: float) -> bool:
        due = any(t <= t_s for t in self.pending_low_battery)
        self.pending_low_battery = [t for t in self.pending_low_battery if t > t_s]
        return due

    def take_rejection(self, kind: str) -> bool:
        """Consume one queued rejection of ``kind`` ("offboard", "arm", "land" or "rtl")."""
        name = f"reject_{kind}"
        left = getattr(self, name, 0)
        if left > 0:
            setattr(self, name, left - 1)
            return True
        return False
