"""Running a command's conditions as shards: resume what ``OUT/.shards`` holds, run the rest on
an executor, store each shard as it finishes, and hand back every condition's rows in order."""

from __future__ import annotations

import re
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ..errors import WorkFailed
from ..executors import DEFAULT_EXECUTOR, TaskFailed, map_ordered, open_executor
from .progress import RolloutNotes, rollouts_noted
from .rollouts import ROLLOUT_COLUMNS, run_shard
from .store import ShardStore
from .units import DEFAULT_SHARD_SIZE, Condition, cut_shards

__all__ = ["ExecutionSettings", "run_conditions", "package_versions", "shard_versions"]


class ExecutionSettings:
    """How a command runs its rollouts (``--executor``, ``--workers``, ``--scheduler``,
    ``--shard-size``, ``--fresh``); none of it changes a result.

    Attributes:
        executor: a registered executor's name.
        workers: tasks at once.
        scheduler: a running Dask scheduler's address, or ``None``.
        shard_size: rollouts per shard at most.
        fresh: ignore (and remove) shards a previous run left.
    """

    def __init__(self, executor: str = DEFAULT_EXECUTOR, workers: int = 1, scheduler: str | None = None,
                 shard_size: int = DEFAULT_SHARD_SIZE, fresh: bool = False):
        self.executor, self.workers, self.scheduler = executor, workers, scheduler
        self.shard_size, self.fresh = shard_size, fresh

    def describe(self) -> str:
        """``--executor process --workers 2`` as it was given."""
        return (f"--executor {self.executor}" + (f" --scheduler {self.scheduler}" if self.scheduler
                                                 else f" --workers {self.workers}"))

    def summary(self) -> str:
        """``executor process, 2 workers`` or ``executor dask, the cluster at ADDRESS``."""
        where = (f"the cluster at {self.scheduler}" if self.scheduler
                 else f"{self.workers} worker{'s' if self.workers != 1 else ''}")
        return f"executor {self.executor}, {where}"


def package_versions() -> dict[str, str]:
    """Version of empc and of every installed plugin: part of every shard's name."""
    from ..plugins import get_registry

    return {name: info.version for name, info in get_registry().plugins.items()}


def shard_versions() -> dict[str, str]:
    """What enters every shard's name besides its conditions: :func:`package_versions` and
    the digest of the code a rollout runs (``"code"``, :mod:`.code`), so a shard computed by
    other code, edited or not, is never resumed."""
    from .code import rollout_code_digest

    return {**package_versions(), "code": rollout_code_digest()}


def run_conditions(conditions: Sequence[Condition], out: str | Path, kind: str, command: str,
                   settings: ExecutionSettings | None = None, progress: str | None = None,
                   say: Callable[[str], None] | None = None, seeds_together: bool = False) -> list[np.ndarray]:
    """Rows of every rollout of every condition: ``result[i]`` has shape
    (conditions[i].rollouts, len(ROLLOUT_COLUMNS)), row ``k`` the rollout with seed ``k``.

    ``seeds_together``: every shard holds the same few seeds of every condition
    (:func:`~.units.cut_shards` with ``piece`` = shard size // conditions), for conditions
    whose runs repeat work per seed across conditions (an embodied domain's planned motions).

    Shards already in ``out/.shards`` from the same command are reused (a note says how many);
    shards of another command or configuration are removed first (a note says so). ``say``
    receives the notes (default: printed on stderr); ``progress`` labels a bar counting rollouts.

    Raises:
        WorkFailed: a shard raised in its worker; the message names the shard and the error, and
            the shards finished until then are kept.
    """
    settings = settings or ExecutionSettings()
    say = say or (lambda text: print(text, file=sys.stderr))
    piece = max(1, settings.shard_size // max(1, len(conditions))) if seeds_together else None
    shards = cut_shards(conditions, settings.shard_size, shard_versions(), piece=piece)
    store = ShardStore(out, kind, shards, command)
    note = store.open(fresh=settings.fresh)
    if note:
        say(note)
    rows: list[list[np.ndarray] | None] = [store.load(s) for s in shards]
    todo = [s for s, r in zip(shards, rows) if r is None]
    done_rollouts = sum(s.rollouts for s, r in zip(shards, rows) if r is not None)
    if not todo:
        say(f"{store.folder}: all {len(shards)} shards ({done_rollouts} rollouts) are done already: nothing to run")
    elif len(todo) < len(shards):
        say(f"{store.folder}: resuming: {len(shards) - len(todo)} of {len(shards)} shards ({done_rollouts} rollouts) "
            f"are done; running the other {len(todo)}")
    if todo:
        def keep(index: int, result: list[np.ndarray]) -> None:
            store.save(todo[index], result)
            rows[todo[index].index] = result

        weights = [s.rollouts for s in todo]
        notes_dir = None if progress is None else Path(tempfile.mkdtemp(prefix="empc-progress-"))
        finished: set[int] = set()

        def kept(index: int, result: list[np.ndarray]) -> None:
            finished.add(index)
            keep(index, result)

        def running() -> int:  # rollouts finished inside the shards still running
            return sum(rollouts_noted(path) for path in notes_dir.iterdir() if int(path.stem) not in finished)

        try:
            with open_executor(settings.executor, settings.workers, settings.scheduler) as executor:
                if notes_dir is None:
                    map_ordered(run_shard, todo, executor, on_result=keep)
                else:
                    map_ordered(_run_noted, [(s, str(notes_dir / f"{i}.txt")) for i, s in enumerate(todo)], executor,
                                progress=f"{progress} ({executor.name} × {executor.workers})", weights=weights,
                                initial=done_rollouts, on_result=kept, partial=running)
        except TaskFailed as exc:
            shard = todo[exc.index]
            kept_count = store.finished()
            raise WorkFailed(f"{shard.describe()} failed: {exc.error}{_where(exc.where)}; the {kept_count} finished "
                             f"shard{'s are' if kept_count != 1 else ' is'} kept in {store.folder}: run the same command "
                             "again to finish the rest") from None
        finally:
            if notes_dir is not None:
                shutil.rmtree(notes_dir, ignore_errors=True)
    per_condition: list[list[tuple[int, np.ndarray]]] = [[] for _ in conditions]
    for shard, result in zip(shards, rows):
        for unit, part in zip(shard.units, result):
            per_condition[unit.condition].append((unit.start, part))
    width = len(ROLLOUT_COLUMNS)
    return [np.concatenate([part for _, part in sorted(parts, key=lambda p: p[0])]) if parts
            else np.empty((0, width)) for parts in per_condition]


def _run_noted(item: tuple) -> list[np.ndarray]:
    """:func:`run_shard` of ``item = (shard, note file)``, noting its finished rollouts there
    for the progress bar (a module-level function: executors pickle it)."""
    shard, path = item
    notes = RolloutNotes(path)
    try:
        return run_shard(shard, notes)
    finally:
        notes.flush()


def _where(trace: str) -> str:
    """`` (at file:line)`` of the innermost frame of a worker's traceback text."""
    frames = re.findall(r'File "([^"]+)", line (\d+)', trace or "")
    return f" (at {frames[-1][0]}:{frames[-1][1]})" if frames else ""
