"""The bench's missions on a Dask cluster (``companion bench --dask ADDRESS``).

``ADDRESS`` is a running ``dask.distributed`` scheduler (``tcp://host:8786``), or
``local:N`` for a LocalCluster of N single-threaded worker processes on this machine
(scheduler and workers on 127.0.0.1, no dashboard). ``dask`` and ``distributed`` come
with the ``cluster`` extra (``pip install 'plume-seeker[cluster]'``) and are imported
only here, only when ``--dask`` is given.

Each mission is one task, a pure function of (resolved config, trial): ``run_trial``,
the very function the process pool runs, so the records are the same whatever the
workers, their number or the order they finish in. The config goes to the cluster
once, as a task of its own that every mission depends on: a worker checks that it
resolves it to the same hash (another version of plume-seeker would not fly the same
missions), and if the worker holding it dies the scheduler computes it again. A task's
key is a hash of the config and the trial, so two clients asking for the same mission
share one run.

A worker that dies mid-mission (killed, out of memory, its machine lost) costs only that
mission: the scheduler runs it again on another worker (up to
``distributed.scheduler.allowed-failures`` times, 3 by default, before the mission
fails with ``KilledWorker``). A mission that raises is not retried: it would raise again.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import sys
from collections.abc import Iterator, Sequence
from typing import Any

from companion.config import Config
from companion.errors import ConfigError
from companion.provenance import commit, config_hash
from sim.bench import Trial, run_trial
from sim.bench_stream import trial_key

LOCAL_PREFIX = "local:"
INSTALL_HINT = "pip install 'plume-seeker[cluster]' (or .[cluster] in a checkout)"


def _distributed() -> Any:
    """The ``distributed`` module, or a ConfigError saying how to install it."""
    try:
        import distributed
    except ImportError as exc:
        raise ConfigError(f"--dask needs dask and distributed: {INSTALL_HINT}") from exc
    return distributed


def _dask() -> Any:
    import dask

    return dask


# The LocalCluster's workers (the nanny hands its config to each): no statistical
# profiler, which samples every thread's stack every 10 ms for a dashboard nobody looks
# at here; it cost a mission ~15 % more CPU (docs/benchmarks/dask.md). Remote workers:
# DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False in their environment (README).
LOCAL_WORKER_CONFIG = {"distributed.worker.profile.enabled": False}


def local_workers(address: str) -> int | None:
    """N for ``local:N``; None for a scheduler's address. ConfigError for ``local:0``."""
    if not address.startswith(LOCAL_PREFIX):
        return None
    text = address[len(LOCAL_PREFIX) :]
    if not text.isdigit() or int(text) < 1:
        raise ConfigError(f"--dask {address}: expected local:N with N >= 1 workers")
    return int(text)


@contextlib.contextmanager
def _quiet(level: int) -> Iterator[None]:
    """distributed's loggers at ``level`` for a while (their INFO lines would bury the
    bench's progress)."""
    logger = logging.getLogger("distributed")
    old = logger.level
    logger.setLevel(level)
    try:
        yield
    finally:
        logger.setLevel(old)


@contextlib.contextmanager
def dask_client(
    address: str, timeout_s: float = 30.0, log_level: int = logging.WARNING
) -> Iterator[Any]:
    """A ``distributed.Client`` to ``address``; for ``local:N`` a LocalCluster of N
    processes (one thread each) on 127.0.0.1 without dashboards, closed afterwards."""
    n_local = local_workers(address)
    distributed = _distributed()
    if n_local is not None:  # its shutdown warnings (a mission cut short) are expected
        log_level = max(log_level, logging.ERROR)
    with contextlib.ExitStack() as stack:
        stack.enter_context(_quiet(log_level))
        if n_local is not None:
            # (entered first, left last: the cluster's threads read it until it closes)
            stack.enter_context(_dask().config.set(LOCAL_WORKER_CONFIG))
            cluster = stack.enter_context(
                distributed.LocalCluster(
                    n_workers=n_local,
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    scheduler_port=0,
                    dashboard_address=None,  # no dashboard; the scheduler's HTTP server
                    # (health and metrics routes only) on a free port of 127.0.0.1
                    scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                    silence_logs=log_level,
                )
            )
            client = stack.enter_context(distributed.Client(cluster, timeout=timeout_s))
            from sim.dask_worker import LeaveCtrlCToTheClient

            client.register_plugin(LeaveCtrlCToTheClient())  # workers restarted too
        else:
            try:
                client = stack.enter_context(distributed.Client(address, timeout=timeout_s))
            except OSError as exc:  # refused, unreachable, timed out
                raise ConfigError(f"--dask {address}: no scheduler there ({exc})") from exc
        yield client


def check_workers(client: Any) -> dict[str, Any]:
    """The cluster as the bench's meta (scheduler, workers, threads); a warning on stderr
    for each worker that runs another commit than this client (its missions may differ)."""
    info = client.scheduler_info()
    workers = info.get("workers", {})
    from sim.dask_worker import worker_commit

    mine = commit()
    others = {addr: c for addr, c in client.run(worker_commit).items() if c != mine}
    for addr, theirs in sorted(others.items()):
        print(
            f"companion bench: warning: worker {addr} runs commit {theirs}, this client"
            f" {mine}: its missions may not match",
            file=sys.stderr,
        )
    return {
        "dask_scheduler": info.get("address"),
        "dask_workers": len(workers),
        "dask_threads": sum(int(w.get("nthreads", 0)) for w in workers.values()),
    }


def mission_key(cfg_hash: str, trial: Trial) -> str:
    """The mission's task key: a hash of the config and the trial."""
    text = cfg_hash + trial_key(trial.to_record())
    return "bench-mission-" + hashlib.sha256(text.encode("utf-8")).hexdigest()[:24]


def iter_records_dask(
    client: Any, cfg: Config, trials: Sequence[Trial]
) -> Iterator[tuple[int, dict[str, Any]]]:
    """``(index into trials, record)`` for each mission as it finishes on the cluster.
    Closing the iterator (or Ctrl-C while it waits) cancels the missions not done."""
    distributed = _distributed()
    from sim.dask_worker import worker_config

    cfg_hash = config_hash(cfg)
    cfg_future = client.submit(
        worker_config, cfg.model_dump(), cfg_hash, key=f"bench-config-{cfg_hash}", pure=False
    )
    keys = [mission_key(cfg_hash, t) for t in trials]
    futures = client.map(run_trial, [cfg_future] * len(trials), list(trials), key=keys, pure=False)
    index_of = {key: i for i, key in enumerate(keys)}
    pending = {f.key: f for f in futures}
    done = distributed.as_completed(futures, with_results=True)
    del futures
    try:
        for future, record in done:
            del pending[future.key]
            yield index_of[future.key], record
    finally:
        if pending:
            client.cancel(list(pending.values()))
        client.cancel([cfg_future])
