"""The ``process`` executor: a pool of local worker processes (``--workers N``, default 1).

Workers are started with ``spawn``, so that each begins with a clean interpreter whatever
threads the parent runs, and pin BLAS to one thread before numpy loads. A worker whose parent
is gone (the command was killed) exits within a second instead of waiting for work forever."""

from __future__ import annotations

import gc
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

__all__ = ["ProcessExecutor", "start_worker", "WORKER_GC_THRESHOLD"]


#: The worker's youngest-generation threshold of the cyclic garbage collector (Python's default
#: is 700). A worker runs thousands of rollouts and holds their results and the solvers' caches
#: (E-MPC's 200,000 solutions): at the default, every 70,000 allocations a full collection walks
#: all of them (`empc robustness`, one seed set of 30 rollouts: 30 full collections, 2.7 of its
#: 70 s). At this threshold a full collection comes about 30 times more rarely, and garbage in
#: cycles waits longer for it (`empc robustness --rollouts 30`'s peak: 247 MB with this and the
#: other changes of its round, 237 MB before them).
WORKER_GC_THRESHOLD = 20_000


def start_worker(parent: int) -> None:
    """What every worker does first: BLAS on one thread, a batch's garbage collector (what is
    loaded now is frozen, never walked again; :data:`WORKER_GC_THRESHOLD`), and a watch on
    ``parent`` (its pid)."""
    pin_blas_threads()
    gc.freeze()
    gc.set_threshold(WORKER_GC_THRESHOLD, *gc.get_threshold()[1:])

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

