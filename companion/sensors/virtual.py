"""Virtual sensors: a real (or SITL) vehicle flying through a simulated plume.

The paper's set-up: the Qball flies for real, the pollutant is simulated. Each sensor
samples a ``SimulatedWorld`` (``sim.world.World`` or any object with the same two
methods, see DESIGN.md "External plume models") at the vehicle's current arena-frame
position and the current mission time, ``sample_rate_hz`` times per *mission* second.

The mission clock may run faster than the wall clock (the stand-in at a speed factor),
so the sampler paces itself on the mission clock: it measures how fast that clock
advances against ``loop.time()`` and sleeps just long enough to wake at the next
sample time. One world call is cheap (an interpolation in a grid), so it runs on the
event loop.
"""

from __future__ import annotations

import asyncio
import logging
import math
from typing import Protocol

from companion.sensors.base import (
    Clock,
    GasReading,
    LatestReading,
    Position,
    SensorStats,
    SensorTask,
    Velocity,
    WindReading,
)

log = logging.getLogger(__name__)


class SimulatedWorld(Protocol):
    """The two questions a virtual sensor asks of a simulated world (arena frame, SI)."""

    def concentration(self, x: float, y: float, t: float) -> float:
        """Gas reading at (x, y) m at mission time t s (noise included if the world adds it)."""
        ...

    def wind(self, x: float, y: float, t: float) -> tuple[float, float]:
        """Wind (u, v) m/s, arena frame, at (x, y) m at mission time t s."""
        ...


class _MissionClockPacer:
    """Sleeps until the mission clock reaches the next sample time.

    The mission clock's rate against the loop's clock (the speed factor) is measured
    over baselines of at least ``baseline_s`` loop seconds, ``k = Δmission / Δloop``
    (a clock that follows time_boot_ms may advance in steps, so short baselines would
    lie); until it is known the pacer polls every ``min_sleep_s``. Each sleep is
    ``(t_next − t_now) / k`` loop seconds, clamped to [min_sleep_s, max_sleep_s].
    """

    def __init__(
        self,
        clock: Clock,
        period_s: float,
        min_sleep_s: float = 0.002,
        max_sleep_s: float = 0.5,
        baseline_s: float = 0.05,
    ) -> None:
        self._clock = clock
        self._period_s = period_s
        self._min_sleep_s = min_sleep_s
        self._max_sleep_s = max_sleep_s
        self._baseline_s = baseline_s
        self._speed: float | None = None
        self._ref: tuple[float, float] | None = None  # (loop time, mission time)
        self._next_s: float | None = None

    def _measure(self, now_loop: float, now_s: float) -> None:
        if self._ref is None or now_s < self._ref[1]:
            self._ref = (now_loop, now_s)  # first call, or the clock went back (reboot)
            return
        d_loop, d_mission = now_loop - self._ref[0], now_s - self._ref[1]
        if d_loop >= self._baseline_s:
            if d_mission > 0.0:
                self._speed = d_mission / d_loop
            self._ref = (now_loop, now_s)

    async def wait(self) -> float:
        """Return the mission time once it has reached the next sample time."""
        loop = asyncio.get_running_loop()
        while True:
            now_loop, now_s = loop.time(), self._clock()
            self._measure(now_loop, now_s)
            next_s = self._next_s
            # A clock standing still (no telemetry) sits exactly one period before next_s;
            # only a jump of more than 1.5 periods restarts the grid. At exactly one period
            # a rounding error could restart it on every call, returning the same time
            # again and again without ever sleeping: a busy loop that starves the event loop.
            if next_s is None or abs(now_s - next_s) > 1.5 * self._period_s:
                next_s = now_s  # first sample, or the clock jumped: restart the grid
            if now_s >= next_s:
                self._next_s = next_s + self._period_s
                return now_s
            self._next_s = next_s
            speed = self._speed
            sleep_s = self._min_sleep_s if speed is None else (next_s - now_s) / speed
            await asyncio.sleep(min(max(sleep_s, self._min_sleep_s), self._max_sleep_s))


class _VirtualSensor(SensorTask):
    """Shared task handling of the virtual gas and wind sensors."""

    def __init__(self, clock: Clock, position: Position, sample_rate_hz: float) -> None:
        if not sample_rate_hz > 0.0:
            raise ValueError("sample_rate_hz must be positive")
        super().__init__()
        self.stats = SensorStats()
        self._clock = clock
        self._position = position
        self._period_s = 1.0 / sample_rate_hz
        self.no_position = 0  # samples skipped because the vehicle's position was unknown

    async def start(self) -> None:
        if self._task is None:
            self._launch(self._run(), type(self).__name__)

    async def _run(self) -> None:
        pacer = _MissionClockPacer(self._clock, self._period_s)
        while True:
            t_s = await pacer.wait()
            pos = self._position()
            if pos is None or not (math.isfinite(pos[0]) and math.isfinite(pos[1])):
                self.no_position += 1
                continue
            try:
                self._sample(pos[0], pos[1], t_s)
            except (ArithmeticError, ValueError, IndexError) as exc:
                # A world model that fails at one point must not end the sampling.
                self.stats.malformed += 1
                self.stats.last_error = f"world call failed at ({pos[0]:.2f}, {pos[1]:.2f}): {exc}"
                log.warning("virtual sensor: %s", self.stats.last_error)

    def _sample(self, x_m: float, y_m: float, t_s: float) -> None:
        raise NotImplementedError


class VirtualGasSensor(_VirtualSensor):
    """Gas readings of a simulated plume at the vehicle's real position."""

    def __init__(
        self, world: SimulatedWorld, clock: Clock, position: Position, sample_rate_hz: float
    ) -> None:
        super().__init__(clock, position, sample_rate_hz)
        self._world = world
        self._held: LatestReading[GasReading] = LatestReading(self.stats)

    def _sample(self, x_m: float, y_m: float, t_s: float) -> None:
        value = float(self._world.concentration(x_m, y_m, t_s))
        self._held.offer(GasReading(t_s, value))

    def latest(self, now_s: float, max_age_s: float) -> GasReading | None:
        return self._held.latest(now_s, max_age_s)


class VirtualWindSensor(_VirtualSensor):
    """Wind of a simulated world at the vehicle's real position (arena frame): the true
    wind over the ground, or, given the vehicle's ``velocity``, what a mast anemometer
    riding the vehicle reads (``sensors.wind_frame = "body-relative"``): wind minus the
    vehicle's velocity, which the sampler adds back."""

    def __init__(
        self,
        world: SimulatedWorld,
        clock: Clock,
        position: Position,
        sample_rate_hz: float,
        velocity: Velocity | None = None,
    ) -> None:
        super().__init__(clock, position, sample_rate_hz)
        self._world = world
        self._velocity = velocity
        self._held: LatestReading[WindReading] = LatestReading(self.stats)

    def _sample(self, x_m: float, y_m: float, t_s: float) -> None:
        u_mps, v_mps = self._world.wind(x_m, y_m, t_s)
        if self._velocity is not None:  # an anemometer on the moving vehicle
            vx_mps, vy_mps = self._velocity()
            u_mps, v_mps = u_mps - vx_mps, v_mps - vy_mps
        self._held.offer(WindReading(t_s, float(u_mps), float(v_mps)))

    def latest(self, now_s: float, max_age_s: float) -> WindReading | None:
        return self._held.latest(now_s, max_age_s)
