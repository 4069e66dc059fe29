"""Collecting the futures of a pool or a cluster: results as they complete, failures reported
once, finished work never thrown away."""

from __future__ import annotations

from typing import Any, Callable, Iterator

from .base import Failure, TaskFailed

__all__ = ["drain"]


def drain(futures: dict[Any, int], wait_any: Callable[[set], tuple[set, set]], cancel: Callable[[Any], Any],
          outcome: Callable[[Any], Any] = lambda f: f.result()) -> Iterator[tuple[int, Any]]:
    """Yield ``(index, result)`` of ``futures`` (``future -> item index``) as they complete.

    ``wait_any(pending)`` blocks until at least one is done and returns ``(done, not_done)``;
    ``outcome(future)`` is its result (a :class:`Failure` when the task raised). On the first
    failure every future not yet done is ``cancel``-ed; those already running and finishing well
    are still yielded, then :class:`TaskFailed` is raised for the first failure (the lowest index
    among those failing together)."""
    pending = set(futures)
    failed: TaskFailed | None = None
    while pending:
        done, pending = wait_any(pending)
        for future in sorted(done, key=futures.__getitem__):
            index = futures[future]
            try:
                result = outcome(future)
            except BaseException as exc:  # the worker died, or the future was cancelled after a failure
                if failed is None:
                    failed = TaskFailed(index, f"{type(exc).__name__}: {exc}".rstrip(": "))
                continue
            if isinstance(result, Failure):
                if failed is None:
                    failed = TaskFailed(index, result.error, result.where)
                continue
            yield index, result
        if failed is not None:
            for future in pending:
                cancel(future)
    if failed is not None:
        raise failed
