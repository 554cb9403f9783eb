"""Commands that a stop request can cut short, and bounded retries of refused commands.

``StopRequests`` holds what the signal handlers asked for (SIGTERM/SIGINT: a graceful
stop; SIGUSR1: an emergency stop). ``race(aw, ending)`` awaits a command or a wait unless
a stop comes first, then cancels it and raises ``EndMission``. ``with_retries`` gives a
refused or unanswered command ``retries`` more tries, ``interval_s`` apart, each one
reported, and then ends the mission cleanly with the given ``Ending``.
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import Awaitable, Callable, Coroutine
from typing import Any, TypeVar

from companion.errors import CommandRejected, CommandTimeout, VehicleError
from companion.mission.phases import Ending, EndMission

T = TypeVar("T")


class StopRequests:
    def __init__(self) -> None:
        self.request: tuple[str, bool] | None = None  # (reason, emergency)
        self.source = "signal"  # who asked: "signal", or "background" (a failed task)
        self._event = asyncio.Event()

    def request_stop(self, reason: str, *, emergency: bool = False, source: str = "signal") -> None:
        """A graceful stop, or an emergency one (which wins over a graceful one)."""
        if self.request is None or (emergency and not self.request[1]):
            self.request = (reason, emergency)
            self.source = source
        self._event.set()

    async def race(self, aw: Coroutine[Any, Any, T], on_stop: Callable[[], Ending]) -> T:
        """``await aw`` unless a stop is requested first: then ``EndMission(on_stop())``."""
        if self.request is not None:
            aw.close()
            raise EndMission(on_stop())
        task: asyncio.Task[T] = asyncio.ensure_future(aw)
        stop = asyncio.ensure_future(self._event.wait())
        try:
            await asyncio.wait({task, stop}, return_when=asyncio.FIRST_COMPLETED)
        finally:
            stop.cancel()
        if task.done():
            return task.result()
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError, VehicleError):
            await task
        raise EndMission(on_stop())


async def with_retries(
    what: str,
    call: Callable[[], Awaitable[T]],
    fail: Ending,
    *,
    retries: int,
    interval_s: float,
    run: Callable[[Coroutine[Any, Any, Any]], Awaitable[Any]],
    report: Callable[..., None],
) -> T:
    """``call()`` (through ``run``, e.g. a stop race) with ``retries`` retries on a
    refusal or timeout; each failure is ``report``-ed; after the last, ``EndMission(fail)``."""
    attempts = retries + 1
    for attempt in range(1, attempts + 1):
        try:
            result: T = await run(_as_coroutine(call))
            return result
        except (CommandRejected, CommandTimeout) as exc:
            last = attempt == attempts
            report(
                "command",
                "abort" if last else "retry",
                command=what,
                attempt=attempt,
                error=str(exc),
            )
            if not last:
                await run(asyncio.sleep(interval_s))
    raise EndMission(fail)


def _as_coroutine(call: Callable[[], Awaitable[T]]) -> Coroutine[Any, Any, T]:
    async def wrapped() -> T:
        return await call()

    return wrapped()
