"""What every executor is: :class:`Executor`, its options and how a failed task is reported.

An executor runs ``fn(item)`` for many independent items and hands back each result with the
item's index as soon as it is done, in whatever order the work finishes; putting results back
in the items' order is :func:`empc_core.executors.map_ordered`'s job. ``fn`` and the items must
be picklable (a module-level function and plain data) for any executor but ``serial``.
"""

from __future__ import annotations

import traceback
from dataclasses import dataclass
from typing import Any, Callable, Iterator, Protocol, Sequence, runtime_checkable

from pydantic import BaseModel, ConfigDict, Field

from ..errors import EmpcError

__all__ = ["Executor", "ExecutorOptions", "TaskFailed", "Failure", "call_guarded"]


class ExecutorOptions(BaseModel):
    """The options every executor is built with (``--workers``, ``--scheduler``)."""

    model_config = ConfigDict(extra="forbid")

    workers: int = Field(1, ge=1, description="tasks run at once (processes, or Dask workers it starts)")
    scheduler: str | None = Field(None, description="address of a running Dask scheduler, e.g. tcp://10.0.0.5:8786")


@runtime_checkable
class Executor(Protocol):
    """Runs independent tasks; see the module docstring.

    Attributes:
        name: the registered name (``serial``, ``process``, ``dask``, or a plugin's).
        workers: how many tasks run at once (for a joined Dask cluster, its worker threads).
    """

    name: str
    workers: int

    def run(self, fn: Callable[[Any], Any], items: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        """Yield ``(index, fn(items[index]))`` for every item as each finishes. A task that raises
        ends the iteration with :class:`TaskFailed`, after the tasks already running have been
        let finish and yielded; tasks not started are cancelled."""
        ...

    def close(self) -> None:
        """Release the workers (idempotent)."""
        ...


class TaskFailed(EmpcError):
    """A task raised in a worker (or its worker died).

    Attributes:
        index: the failed item's position in the items given.
        error: ``"ExceptionType: message"``.
        where: the worker-side traceback's text (may be empty).
    """

    def __init__(self, index: int, error: str, where: str = ""):
        super().__init__(f"task {index} failed: {error}")
        self.index, self.error, self.where = index, error, where


@dataclass(frozen=True)
class Failure:
    """What a task that raised returns through :func:`call_guarded`: picklable whatever the
    exception was."""

    error: str
    where: str


def call_guarded(fn: Callable[[Any], Any], item: Any) -> Any:
    """``fn(item)``, or a :class:`Failure` naming what it raised (run in the worker, so that an
    exception that cannot be pickled still comes back described)."""
    try:
        return fn(item)
    except Exception as exc:  # reported to the caller with the item that failed
        return Failure(f"{type(exc).__name__}: {exc}", traceback.format_exc())
