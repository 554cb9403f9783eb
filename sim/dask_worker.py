"""What the bench runs on a Dask worker besides the missions (sim/bench_dask.py).

Imports ``distributed``: import it only where ``--dask`` is in use.
"""

from __future__ import annotations

import signal
import threading
from typing import Any

from distributed import WorkerPlugin

from companion.config import Config
from companion.errors import ConfigError
from companion.provenance import commit, config_hash


class LeaveCtrlCToTheClient(WorkerPlugin):
    """For the LocalCluster's workers: they ignore SIGINT, which a terminal's Ctrl-C sends
    to the whole process group, so the client alone stops the run (cancelling the
    missions) and no worker prints a KeyboardInterrupt traceback. Registered with the
    client, it is set up on every worker, those the nanny restarts too."""

    name = "bench-leave-ctrl-c-to-the-client"

    def setup(self, worker: Any) -> None:
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)


def worker_commit() -> str:
    """The commit of the plume-seeker this worker imports."""
    return commit()


def worker_config(data: dict[str, Any], expected_hash: str) -> Config:
    """The bench's config as this worker resolves it; ConfigError when its hash differs
    from the client's (another version of the config model: the missions would differ)."""
    cfg = Config.model_validate(data)
    if config_hash(cfg) != expected_hash:
        raise ConfigError(
            f"this worker resolves the bench config to {config_hash(cfg)}, the client to"
            f" {expected_hash}: install the client's plume-seeker on every worker"
        )
    return cfg
