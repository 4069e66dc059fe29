"""One simulated run for every value of a target its policy does not read.

A rollout is a function of its resolved run config and its seed. When the policy does not read
``g_des`` or ``τ_w`` (:attr:`~empc_core.control.policy.Policy.targets_read`; checked on every
run, :class:`~empc_core.control.targets.UnreadTarget`), nothing else in a non-interactive run
reads them either: the domain, the responder and the estimator are built without them, and the
session only records them. Runs whose configs differ in such a target alone therefore take the
same steps, attempts, answers, engagement and workload; only their metrics, which compare the
run with the targets, differ. This module keeps a run's per-step arrays, keyed by its config
without those targets and its seed, so that a worker simulates it once and computes the metrics
for each condition that shares it (the paper study: 1,440 distinct conditions, 660 distinct runs).

The memory is per process and bounded; sharing changes no number (the metrics are computed by
the same function from the same arrays as the session computes them), only how often a run is
simulated.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ..control.targets import TARGETS, targets_read
from ..metrics import compute_metrics
from .units import canonical_json

__all__ = ["Trajectory", "step_counts", "shared_key", "trajectory_of", "metrics_row", "forget"]

#: Runs remembered per process (about 1 kB each with T = 10); emptied when it reaches this size.
_SIZE = 1 << 16
_RUNS: dict[tuple[str, int], "Trajectory"] = {}
#: What each policy section reads, and whether each responder section follows its session, by
#: (kind, canonical JSON of the section).
_PROBED: dict[tuple[str, str], Any] = {}


def step_counts(steps: list) -> tuple[int, int, int, int]:
    """``(steps, attempts, queries answered, steps succeeded)`` of a run's step records."""
    return (len(steps), sum(s.attempts for s in steps), sum(len(s.queries) for s in steps),
            sum(s.success for s in steps))


@dataclass(frozen=True)
class Trajectory:
    """What a run's metrics and counts are computed from, per step (shape (T,) each): the
    engagement ``g_t``, the workload ``w_t`` (clipped to [0, 1], as recorded), the step's
    success, and ``g_des``, ``τ_w`` as the run recorded them; and the run's counts ``(steps,
    attempts, queries answered, steps succeeded)``."""

    engagement: np.ndarray
    workload: np.ndarray
    success: np.ndarray
    g_des: np.ndarray
    tau_w: np.ndarray
    counts: tuple[int, int, int, int]

    @classmethod
    def of(cls, steps: list) -> "Trajectory":
        """From a run's :class:`~empc_core.session.StepRecord` list."""
        return cls(
            engagement=np.array([s.engagement for s in steps]),
            workload=np.array([s.workload for s in steps]),
            success=np.array([s.success for s in steps]),
            g_des=np.array([s.g_des for s in steps]),
            tau_w=np.array([s.tau_w for s in steps]),
            counts=step_counts(steps),
        )


def _probe(kind: str, section: dict[str, Any], read: Callable[[Any], Any]) -> Any:
    """``read`` of the component the run-config section ``{"name", "options"}`` of ``kind``
    builds (``"policy"``, ``"responder"``), built once per process and section."""
    key = (kind, canonical_json(section))
    if key not in _PROBED:
        from ..plugins import get_registry
        from ..components import build_component

        built = build_component(get_registry(), kind, kind, section["name"], section.get("options") or {}, "shard")
        _PROBED[key] = read(built)
        close = getattr(built, "close", None)  # (a probe: nothing of it is used again)
        if close is not None:
            close()
    return _PROBED[key]


def _follows_session(responder: Any) -> bool:
    """A responder that binds to its session (``bind``: the tablet) could read the targets there."""
    return getattr(responder, "bind", None) is not None


def shared_key(run: dict[str, Any]) -> tuple[str, frozenset[str]] | None:
    """The key of ``run``'s simulated runs and the targets left out of it (those its policy does
    not read); ``None`` when nothing is left out, or the run is not one that can be shared: it
    has observers (they see every event, the targets included), a responder that follows its
    session (it could read them there) or a scripted ``g_des`` change (the recorded ``g_des``
    then varies by step).

    ``run`` is a resolved run config (merged over the defaults and validated, as JSON)."""
    if run.get("observers") or _probe("responder", run["responder"], _follows_session):
        return None
    unread = set(TARGETS - _probe("policy", run["policy"], targets_read))
    if run["user"].get("g_des_schedule"):
        unread.discard("g_des")
    if not unread:
        return None
    user = dict(run["user"])
    for target in unread:
        user.pop(target, None)
    return canonical_json({**run, "user": user}), frozenset(unread)


def trajectory_of(key: str, seed: int, simulate: Callable[[int], list]) -> Trajectory:
    """The run of ``key`` with ``seed``: remembered, or ``simulate(seed)``'s steps, then remembered."""
    found = _RUNS.get((key, seed))
    if found is None:
        if len(_RUNS) >= _SIZE:
            _RUNS.clear()
        found = _RUNS[(key, seed)] = Trajectory.of(simulate(seed))
    return found


def metrics_row(traj: Trajectory, names: tuple[str, ...], g_des: float | None = None,
                tau_w: float | None = None) -> tuple:
    """The four metrics (in ``names`` order) and the counts of ``traj`` for a condition whose
    ``g_des`` / ``τ_w`` (when given: a target the run did not read) replace the recorded ones."""
    n = traj.engagement.shape[0]
    m = compute_metrics(engagement=traj.engagement, workload=traj.workload,
                        g_des=traj.g_des if g_des is None else np.full(n, g_des),
                        tau_w=traj.tau_w if tau_w is None else np.full(n, tau_w), success=traj.success)
    return (*(getattr(m, name) for name in names), *traj.counts)


def forget() -> None:
    """Empty this process's memory of runs (tests)."""
    _RUNS.clear()
    _PROBED.clear()
