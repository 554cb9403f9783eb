"""``SitlThread``: the stand-in on its own thread and event loop (for in-process use).

The app and ``companion demo`` run their own asyncio loop; giving the stand-in a separate
loop keeps a slow app tick from delaying heartbeats, and the reverse.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import threading
from typing import Any

from companion.config import Config
from sim.scenarios import Scenario
from sim.sitl.autopilot import SitlAutopilot, VehicleState
from sim.sitl.options import SitlOptions
from sim.sitl.world_feed import WorldModel


class SitlThread:
    """``with SitlThread(cfg, scenario, opts) as sitl: ...`` runs a SitlAutopilot."""

    def __init__(
        self,
        cfg: Config,
        scenario: Scenario | None = None,
        opts: SitlOptions | None = None,
        world: WorldModel | None = None,
        start_timeout_s: float = 60.0,
    ) -> None:
        self.autopilot = SitlAutopilot(cfg, scenario, opts, world)
        self._start_timeout_s = start_timeout_s
        self._thread: threading.Thread | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop_event: asyncio.Event | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None

    # ---------------------------------------------------------------- lifecycle
    def start(self) -> None:
        if self._thread is not None:
            return
        self._thread = threading.Thread(target=self._main, name="sitl", daemon=True)
        self._thread.start()
        if not self._ready.wait(self._start_timeout_s):
            raise TimeoutError(f"SITL stand-in did not start within {self._start_timeout_s} s")
        if self._error is not None:
            self._thread.join(5.0)
            self._thread = None
            raise self._error

    def stop(self, timeout_s: float = 10.0) -> None:
        if self._thread is None:
            return
        if self._loop is not None and self._stop_event is not None:
            self._loop.call_soon_threadsafe(self._stop_event.set)
        self._thread.join(timeout_s)
        self._thread = None

    def __enter__(self) -> SitlThread:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _main(self) -> None:
        asyncio.run(self._amain())

    async def _amain(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._stop_event = asyncio.Event()
        try:
            await self.autopilot.start()
        except BaseException as exc:
            self._error = exc
            self._ready.set()
            return
        self._ready.set()
        try:
            await self._stop_event.wait()
        finally:
            await self.autopilot.stop()

    # ---------------------------------------------------------------- the interface
    @property
    def client_url(self) -> str:
        return self.autopilot.client_url

    @property
    def local_port(self) -> int:
        return self.autopilot.local_port

    @property
    def sim_time_s(self) -> float:
        return self.autopilot.sim_time_s

    def vehicle_state(self) -> VehicleState:
        return self._call(self.autopilot.vehicle_state)

    def inject(self, fault: str, **kw: Any) -> None:
        """SitlAutopilot.inject, run on the stand-in's loop."""
        self._call(lambda: self.autopilot.inject(fault, **kw))

    def _call(self, fn: Any) -> Any:
        loop = self._loop
        if loop is None or self._thread is None:
            raise RuntimeError("the SITL stand-in is not running")
        future: concurrent.futures.Future[Any] = concurrent.futures.Future()

        def run() -> None:
            try:
                future.set_result(fn())
            except BaseException as exc:
                future.set_exception(exc)

        loop.call_soon_threadsafe(run)
        return future.result(timeout=10.0)
