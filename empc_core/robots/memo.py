"""Planned motions remembered per kinematic chain.

IK from a given start (:meth:`KinematicChain.ik <empc_core.robots.chain.KinematicChain.ik>` with
a seeded or no ``rng``), :func:`~empc_core.robots.trajectory.plan_joint_motion` and
:func:`~empc_core.robots.trajectory.plan_cartesian_path` are deterministic functions of the
chain and their arguments. Simulated runs plan the same motions over and over: every method of
a comparison meets the same seeds, so the same perceived target at the same step, and a run
goes back home the same way after the same bite. This module keeps each result, keyed by the
exact bytes of every argument, on the chain that computed it, and hands the same (read-only)
result back for the same arguments. A remembered result is the object the computation returned
(:class:`~empc_core.robots.trajectory.JointTrajectory` and
:class:`~empc_core.robots.ik.IKResult` hold read-only arrays), so sharing it changes no number.

A call whose arguments cannot be keyed exactly (a ``numpy`` Generator whose state the call
advances, an object that is not a number, a string, ``None``, an array or a sequence of them)
is computed afresh every time. A :class:`~empc_core.robots.trajectory.TrajectoryError` is
remembered too and raised again (a new exception with the same message and waypoint); other
errors (bad arguments) are never remembered.

At most :data:`SIZE` results are kept per chain; the memory is emptied when it is full.
"""

from __future__ import annotations

from typing import Any, Callable, TypeVar

import numpy as np

__all__ = ["SIZE", "remembered", "forget", "argument_key"]

#: Results kept per chain (a planned motion is 10–60 kB); emptied when it reaches this size.
SIZE = 2048

T = TypeVar("T")


class _Unkeyable(Exception):
    """An argument has no exact key."""


def _part(value: Any) -> Any:
    if value is None or isinstance(value, (bool, str)):
        return (type(value).__name__, value)
    if isinstance(value, (int, float, np.integer, np.floating)):
        return (type(value).__name__, repr(value))  # repr tells -0.0 from 0.0
    if isinstance(value, np.ndarray):
        if value.dtype == object:
            raise _Unkeyable
        return ("ndarray", value.dtype.str, value.shape, value.tobytes())
    if isinstance(value, (list, tuple)):
        return (type(value).__name__, tuple(_part(v) for v in value))
    if isinstance(value, dict):
        return ("dict", tuple(sorted((str(k), _part(v)) for k, v in value.items())))
    raise _Unkeyable


def argument_key(*args: Any, **kwargs: Any) -> tuple | None:
    """An exact, hashable key of the arguments (arrays by dtype, shape and bytes; numbers by type
    and ``repr``), or ``None`` when one of them cannot be keyed exactly."""
    try:
        return (_part(args), _part(kwargs))
    except _Unkeyable:
        return None


def _memory(chain: Any) -> dict:
    memory = chain.__dict__.get("_remembered_motions")
    if memory is None:
        memory = chain.__dict__["_remembered_motions"] = {}
    return memory


def remembered(chain: Any, kind: str, key: tuple | None, compute: Callable[[], T]) -> T:
    """``compute()``'s result for ``(kind, key)`` on ``chain``: the one remembered, or computed
    now and remembered; ``key`` ``None`` computes without remembering."""
    if key is None:
        return compute()
    from .trajectory import TrajectoryError

    memory = _memory(chain)
    found = memory.get((kind, key))
    if found is None:
        try:
            found = ("value", compute())
        except TrajectoryError as exc:
            found = ("error", str(exc), exc.waypoint_index)
        if len(memory) >= SIZE:
            memory.clear()
        memory[(kind, key)] = found
    if found[0] == "error":
        raise TrajectoryError(found[1], waypoint_index=found[2])
    return found[1]


def forget(chain: Any) -> None:
    """Empty ``chain``'s memory of planned motions."""
    _memory(chain).clear()
