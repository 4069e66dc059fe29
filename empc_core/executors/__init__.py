"""Executors: where many independent tasks run (rollouts, shards of a study or a sweep).

``serial`` runs them in this process, ``process`` in a pool of local processes (the default),
``dask`` on Dask distributed. They are a registered kind: a plugin adds its own through the
``empc_register_executors`` hook, and ``--executor NAME`` picks one.

The public entry points::

    from empc_core.executors import map_ordered

    squares = map_ordered(math_square, range(10), "process", workers=2, progress="squares")

Results come back in the items' order whatever the executor; workers run with BLAS pinned to
one thread (:func:`pin_blas_threads`). See docs/sweeps.md.
"""

from .base import Executor, ExecutorOptions, Failure, TaskFailed, call_guarded
from .blas import BLAS_THREAD_VARIABLES, pin_blas_threads
from .mapping import DEFAULT_EXECUTOR, map_ordered, open_executor

__all__ = ["Executor", "ExecutorOptions", "TaskFailed", "Failure", "call_guarded", "BLAS_THREAD_VARIABLES",
           "pin_blas_threads", "DEFAULT_EXECUTOR", "map_ordered", "open_executor"]
