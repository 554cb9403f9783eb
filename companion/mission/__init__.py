"""The asyncio mission: runner (phases), failsafes, the mission clock, loop-lag probe."""
