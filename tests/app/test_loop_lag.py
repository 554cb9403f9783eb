"""The loop-lag probe sees a blocked event loop."""

from __future__ import annotations

import asyncio
import time

from companion.mission.loop_lag import LoopLagMonitor


def test_no_samples_means_no_percentiles() -> None:
    monitor = LoopLagMonitor()
    assert monitor.summary_fields() == {"loop_lag_p50_ms": None, "loop_lag_p99_ms": None}


def test_a_blocking_call_shows_up_in_the_p99_lag() -> None:
    async def scenario() -> LoopLagMonitor:
        monitor = LoopLagMonitor(interval_s=0.005)
        async with asyncio.TaskGroup() as tg:
            task = tg.create_task(monitor.run())
            await asyncio.sleep(0.1)
            time.sleep(0.08)  # block the loop on purpose
            await asyncio.sleep(0.05)
            task.cancel()
        return monitor

    monitor = asyncio.run(scenario())
    fields = monitor.summary_fields()
    assert monitor.count >= 5
    assert fields["loop_lag_p99_ms"] is not None and fields["loop_lag_p50_ms"] is not None
    assert fields["loop_lag_p99_ms"] >= fields["loop_lag_p50_ms"]
    assert max(monitor.percentile_ms(100.0) or 0.0, 0.0) >= 60.0
