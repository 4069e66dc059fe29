"""One BLAS thread per worker: ``N`` workers on ``N`` cores must not each start ``N`` BLAS
threads (oversubscription), and a result must not depend on how a BLAS library split its sums."""

from __future__ import annotations

import os

__all__ = ["BLAS_THREAD_VARIABLES", "pin_blas_threads"]

#: Environment variables that OpenBLAS, MKL, BLIS, Accelerate and OpenMP read when they load.
BLAS_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS",
                         "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")


def pin_blas_threads() -> None:
    """Limit BLAS to one thread in this process.

    Sets the variables of :data:`BLAS_THREAD_VARIABLES` to ``1``, which every BLAS honours when it
    loads: call it before numpy is imported (the ``process`` executor's workers do, first thing;
    Dask's nanny sets the same variables before it starts a worker). When ``threadpoolctl`` is
    installed, BLAS libraries already loaded are limited too."""
    for name in BLAS_THREAD_VARIABLES:
        os.environ[name] = "1"
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return
    threadpool_limits(1)
