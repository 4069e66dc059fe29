"""The ``process`` executor: a pool of local worker processes (``--workers N``, default 1).

Workers are started with ``spawn``, so that each begins with a clean interpreter whatever
threads the parent runs, and pin BLAS to one thread before numpy loads. A worker whose parent
is gone (the command was killed) exits within a second instead of waiting for work forever."""

from __future__ import annotations

import multiprocessing
import os
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any, Callable, Iterator, Sequence

from ..errors import ConfigError
from .base import ExecutorOptions, call_guarded
from .blas import pin_blas_threads
from .futures import drain

__all__ = ["ProcessExecutor", "start_worker"]


def start_worker(parent: int) -> None:
    """What every worker does first: BLAS on one thread, and a watch on ``parent`` (its pid)."""
    pin_blas_threads()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)  # orphaned: nothing will ever collect this worker's results

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


class ProcessExecutor:
    """``options.workers`` local processes; the pool starts on first use and lives until
    :meth:`close`."""

    name = "process"
    Options = ExecutorOptions

    def __init__(self, options: ExecutorOptions | None = None):
        options = options or ExecutorOptions()
        if options.scheduler is not None:
            raise ConfigError("--scheduler is for --executor dask; the process executor starts local processes")
        self.workers = options.workers
        self._pool: ProcessPoolExecutor | None = None

    def _started(self) -> ProcessPoolExecutor:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"),
                                             initializer=start_worker, initargs=(os.getpid(),))
        return self._pool

    def run(self, fn: Callable[[Any], Any], items: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        pool = self._started()
        futures = {pool.submit(call_guarded, fn, item): i for i, item in enumerate(items)}
        yield from drain(futures, lambda pending: wait(pending, return_when=FIRST_COMPLETED), lambda f: f.cancel())

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

