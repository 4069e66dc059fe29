"""The ``dask`` executor: Dask distributed, on a cluster it starts or on one already running.

``--executor dask --workers N`` starts a ``LocalCluster`` of ``N`` single-threaded worker
processes on 127.0.0.1 for the command's duration; ``--executor dask --scheduler ADDRESS``
joins a running scheduler (its workers need empc, the plugins the runs use and the same
versions; see docs/sweeps.md). Needs the optional extra: ``pip install 'empc[dask]'``."""

from __future__ import annotations

import logging
import time
from typing import Any, Callable, Iterator, Sequence

from ..errors import ConfigError
from .base import ExecutorOptions, call_guarded
from .blas import pin_blas_threads
from .futures import drain

__all__ = ["DaskExecutor", "in_worker", "QUIET_WORKERS"]

#: Dask settings of the local cluster's workers. A worker's own threads take the GIL from the
#: rollouts each time they wake: the statistical profiler samples every stack every 10 ms and the
#: event-loop tick runs every 20 ms, for a dashboard nobody watches here; the system monitor
#: every 0.5 s; the memory monitor every 0.1 s (at 1 s it still enforces the spill and pause
#: limits, once a second). With these, a Dask worker is within a few per cent of a process
#: worker per rollout (benchmarks/bench_executors.py, docs/results.md); docs/sweeps.md gives
#: them for a cluster of your own.
QUIET_WORKERS = {"distributed.worker.profile.enabled": False, "distributed.admin.tick.interval": "1s",
                 "distributed.admin.system-monitor.interval": "5s",
                 "distributed.worker.memory.monitor-interval": "1s"}


def _distributed():
    try:
        import distributed
    except ImportError:
        raise ConfigError("--executor dask needs Dask distributed, the optional dask extra: "
                          "pip install 'empc[dask]'") from None
    return distributed


def in_worker(fn: Callable[[Any], Any], item: Any) -> Any:
    """What a Dask worker runs: BLAS pinned to one thread, then ``fn(item)`` guarded."""
    pin_blas_threads()
    return call_guarded(fn, item)


class DaskExecutor:
    """A Dask client; the cluster it started (if any) is closed with it.

    Attributes:
        scheduler: the scheduler's address (``tcp://127.0.0.1:PORT`` for a local cluster).
    """

    name = "dask"
    Options = ExecutorOptions

    def __init__(self, options: ExecutorOptions | None = None):
        options = options or ExecutorOptions()
        distributed = _distributed()
        self._cluster = None
        if options.scheduler is not None:
            if options.workers != 1:
                raise ConfigError(f"--workers {options.workers} with --scheduler: a running cluster has the workers "
                                  "it has; give one of the two")
            try:
                self._client = distributed.Client(options.scheduler, timeout="20s")
            except (OSError, TimeoutError) as exc:
                raise ConfigError(f"--scheduler {options.scheduler}: cannot reach a Dask scheduler there ({exc})") from None
            threads = self._client.nthreads()
            self.workers = max(1, sum(threads.values()))
        else:
            import dask

            with dask.config.set(QUIET_WORKERS):
                self._cluster = distributed.LocalCluster(
                    n_workers=options.workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                    dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR)
            self._client = distributed.Client(self._cluster)
            self.workers = options.workers
        self.scheduler = self._client.scheduler.address

    def run(self, fn: Callable[[Any], Any], items: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        distributed = _distributed()
        futures = {self._client.submit(in_worker, fn, item, pure=False): i for i, item in enumerate(items)}

        def wait_any(pending: set) -> tuple[set, set]:
            gone = {f for f in pending if f.cancelled()}  # cancelled after a failure: done, with no result
            if gone:
                return gone, pending - gone
            try:
                res = distributed.wait(list(pending), return_when="FIRST_COMPLETED")
            except distributed.client.FuturesCancelledError:
                time.sleep(0.01)  # the cancellation is under way; the next call sees it
                return set(), pending
            return set(res.done), set(res.not_done)

        def cancel(future) -> None:
            future.cancel()

        yield from drain(futures, wait_any, cancel)

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None
