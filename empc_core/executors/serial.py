"""The ``serial`` executor: every task in this process, one after the other, in order."""

from __future__ import annotations

from typing import Any, Callable, Iterator, Sequence

from ..errors import ConfigError
from .base import ExecutorOptions, Failure, TaskFailed, call_guarded

__all__ = ["SerialExecutor"]


class SerialExecutor:
    """Runs each task here, in the items' order (no pickling: test doubles and closures work)."""

    name = "serial"
    Options = ExecutorOptions

    def __init__(self, options: ExecutorOptions | None = None):
        options = options or ExecutorOptions()
        if options.workers != 1:
            raise ConfigError(f"--workers {options.workers}: the serial executor runs in this process; "
                              "give --workers 1, or --executor process or dask for more")
        if options.scheduler is not None:
            raise ConfigError("--scheduler is for --executor dask; the serial executor runs in this process")
        self.workers = 1

    def run(self, fn: Callable[[Any], Any], items: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        for index, item in enumerate(items):
            result = call_guarded(fn, item)
            if isinstance(result, Failure):
                raise TaskFailed(index, result.error, result.where)
            yield index, result

    def close(self) -> None:
        pass
