"""What every gas and wind sensor looks like to the mission runner.

A sensor runs on its own (an asyncio task started by ``start()``) and keeps only its
newest valid reading. The runner asks ``latest(now_s, max_age_s)`` whenever it builds a
``Sample``: the answer is that reading if it is no older than ``max_age_s`` on the
mission clock, else ``None``. NaN, infinite and stale readings therefore never reach
the estimator; they are counted in ``stats`` instead.

Times are mission time in seconds (``t_s``): the autopilot's clock when flying, the
simulator's clock in a simulation. Wind is in the arena frame (``u`` along x, ``v``
along y, m/s), whatever frame the instrument reports in; as the instrument measures it:
relative to the vehicle for an anemometer riding it (``sensors.wind_frame``), which the
mission's sampler corrects to the wind over the ground.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
from collections.abc import Callable, Coroutine
from dataclasses import dataclass, field
from typing import Any, Generic, Protocol, TypeVar

Clock = Callable[[], float]  # the mission clock: seconds of mission time now
Position = Callable[[], tuple[float, float] | None]  # the vehicle's arena (x, y) now, if known
Velocity = Callable[[], tuple[float, float]]  # the vehicle's arena (vx, vy) now, NaN if unknown


@dataclass(frozen=True, slots=True)
class GasReading:
    """One gas concentration reading (sensor units) taken at mission time ``t_s``."""

    t_s: float
    value: float


@dataclass(frozen=True, slots=True)
class WindReading:
    """One wind vector (arena frame, m/s) measured at mission time ``t_s``."""

    t_s: float
    u_mps: float
    v_mps: float


@dataclass(slots=True)
class SensorStats:
    """Counters a sensor keeps about what it saw; logged by the runner, read by tests.

    ``received``      readings (lines, messages, samples) that arrived at all
    ``accepted``      of those, finite and stored as the newest reading
    ``malformed``     lines or messages that could not be parsed
    ``rejected_nan``  parsed but NaN or infinite (MAVLink sends NaN as JSON null)
    ``out_of_order``  older than the reading already held, dropped
    ``stale``         ``latest()`` calls that found only a too-old reading
    ``errors``        I/O failures (port vanished, open failed), each logged once
    ``reopens``       successful re-opens after an I/O failure
    """

    received: int = 0
    accepted: int = 0
    malformed: int = 0
    rejected_nan: int = 0
    out_of_order: int = 0
    stale: int = 0
    errors: int = 0
    reopens: int = 0
    last_error: str | None = field(default=None)


class GasSensor(Protocol):
    """A source of gas readings (virtual plume, MAVLink, serial)."""

    stats: SensorStats

    async def start(self) -> None:
        """Open the device and start reading in the background; SensorError if it cannot."""
        ...

    async def stop(self) -> None:
        """Stop the background reading and release the device; safe to call twice."""
        ...

    def latest(self, now_s: float, max_age_s: float) -> GasReading | None:
        """The newest valid reading no older than ``max_age_s`` at ``now_s``, else None."""
        ...


class WindSensor(Protocol):
    """A source of wind vectors in the arena frame (virtual, MAVLink, serial, constant)."""

    stats: SensorStats

    async def start(self) -> None:
        """Open the device and start reading in the background; SensorError if it cannot."""
        ...

    async def stop(self) -> None:
        """Stop the background reading and release the device; safe to call twice."""
        ...

    def latest(self, now_s: float, max_age_s: float) -> WindReading | None:
        """The newest valid reading no older than ``max_age_s`` at ``now_s``, else None."""
        ...


R = TypeVar("R", GasReading, WindReading)


def _is_finite(reading: GasReading | WindReading) -> bool:
    if isinstance(reading, GasReading):
        return math.isfinite(reading.t_s) and math.isfinite(reading.value)
    return (
        math.isfinite(reading.t_s) and math.isfinite(reading.u_mps) and math.isfinite(reading.v_mps)
    )


class LatestReading(Generic[R]):
    """Holds one sensor's newest valid reading and applies the age rule of ``latest()``.

    Every adapter feeds its readings through ``offer()``; the counters land in the
    ``SensorStats`` it was given.
    """

    def __init__(self, stats: SensorStats) -> None:
        self._stats = stats
        self._newest: R | None = None

    def offer(self, reading: R) -> bool:
        """Keep ``reading`` if it is finite and not older than the one held; True if kept."""
        self._stats.received += 1
        if not _is_finite(reading):
            self._stats.rejected_nan += 1
            return False
        if self._newest is not None and reading.t_s < self._newest.t_s:
            self._stats.out_of_order += 1
            return False
        self._newest = reading
        self._stats.accepted += 1
        return True

    def latest(self, now_s: float, max_age_s: float) -> R | None:
        """The held reading if ``|now_s - t_s| <= max_age_s``, else None.

        A reading from the future by more than ``max_age_s`` is refused as well: its
        clock is not the mission clock (e.g. the autopilot rebooted), so its age is unknown.
        """
        newest = self._newest
        if newest is None:
            return None
        if abs(now_s - newest.t_s) > max_age_s:
            self._stats.stale += 1
            return None
        return newest

    def clear(self) -> None:
        """Forget the held reading (after the device went away)."""
        self._newest = None


class SensorTask:
    """The lifecycle every adapter shares: one background task, started once, cancelled
    and awaited by ``stop()`` (idempotent)."""

    def __init__(self) -> None:
        self._task: asyncio.Task[None] | None = None

    def _launch(self, run: Coroutine[Any, Any, None], name: str) -> None:
        """Run ``run`` as the adapter's task (call from ``start()`` when none is running)."""
        self._task = asyncio.get_running_loop().create_task(run, name=name)

    async def stop(self) -> None:
        task, self._task = self._task, None
        if task is not None:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task
