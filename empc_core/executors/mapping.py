"""Building an executor by name and mapping a function over items with it, in order."""

from __future__ import annotations

import contextlib
import sys
import threading
from typing import Any, Callable, Iterator, Sequence

from pydantic import ValidationError

from ..errors import ConfigError
from .base import Executor, ExecutorOptions

__all__ = ["open_executor", "map_ordered", "DEFAULT_EXECUTOR"]

#: The executor of every command that runs many rollouts unless ``--executor`` says otherwise.
DEFAULT_EXECUTOR = "process"


@contextlib.contextmanager
def open_executor(name: str = DEFAULT_EXECUTOR, workers: int = 1, scheduler: str | None = None) -> Iterator[Executor]:
    """The executor registered as ``name`` (``serial``, ``process``, ``dask`` or a plugin's),
    closed on leaving the block. An unknown name lists the registered executors."""
    from ..plugins import get_registry

    try:
        options = ExecutorOptions(workers=workers, scheduler=scheduler)
    except ValidationError as exc:
        raise ConfigError(f"--workers {workers}: {exc.errors()[0]['msg']}") from None
    executor = get_registry().create("executor", name, options)
    try:
        yield executor
    finally:
        executor.close()


def map_ordered(fn: Callable[[Any], Any], items: Sequence[Any], executor: Executor | str = DEFAULT_EXECUTOR, *,
                workers: int = 1, scheduler: str | None = None, progress: str | None = None,
                weights: Sequence[int] | None = None, initial: int = 0,
                on_result: Callable[[int, Any], None] | None = None,
                partial: Callable[[], int] | None = None) -> list[Any]:
    """``[fn(item) for item in items]``, computed on ``executor`` (an :class:`Executor`, or a
    registered name opened with ``workers`` and ``scheduler`` for this call and closed after).

    The list is in the items' order whatever order the work finishes in, so the result does not
    depend on the executor or the number of workers as long as ``fn`` depends on its item alone.

    Args:
        fn: a module-level function of one item (picklable, for every executor but ``serial``).
        items: picklable inputs.
        progress: a tqdm bar on stderr with this label (``None``: no bar); it counts ``weights``
            (e.g. rollouts per item; default 1 per item) and shows the time left.
        initial: where the bar starts (e.g. the rollouts an earlier run already did); its total
            is ``initial`` plus the weights.
        on_result: called in this process as ``on_result(index, result)`` when each item is done,
            in completion order (e.g. to store it at once).
        partial: with ``progress``, how much of the items still running is done (in the units
            of ``weights``), asked twice a second so that the bar moves inside long items.

    Raises:
        TaskFailed: an item's ``fn`` raised; the results finished before were given to
            ``on_result``.
    """
    if isinstance(executor, str):
        with open_executor(executor, workers, scheduler) as opened:
            return map_ordered(fn, items, opened, progress=progress, weights=weights, initial=initial,
                               on_result=on_result, partial=partial)
    results: list[Any] = [None] * len(items)
    bar = None
    done = initial
    lock = threading.Lock()
    stop = threading.Event()

    def show() -> None:  # under the lock
        bar.n = min(bar.total, done + (partial() if partial is not None else 0))
        bar.refresh()

    def tick() -> None:
        while not stop.wait(0.5):
            with lock:
                show()

    if progress is not None:
        from tqdm import tqdm

        bar = tqdm(total=initial + (sum(weights) if weights is not None else len(items)), initial=initial,
                   desc=progress, file=sys.stderr, smoothing=0.05, unit="rollout" if weights is not None else "item")
        if partial is not None:
            threading.Thread(target=tick, name="empc-progress", daemon=True).start()
    try:
        for index, result in executor.run(fn, items):
            results[index] = result
            if on_result is not None:
                on_result(index, result)
            if bar is not None:
                with lock:
                    done += weights[index] if weights is not None else 1
                    show()
    finally:
        stop.set()
        if bar is not None:
            with lock:
                bar.close()
    return results
