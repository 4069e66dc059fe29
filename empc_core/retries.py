"""The per-skill retry counts: what a run's finished steps of each skill showed.

E-MPC's retry-aware prediction (``retries_in_prediction``, ``docs/model.md``) reads them as
:attr:`~empc_core.control.policy.DecisionState.retry_counts`. A step counts once, at its end,
from its decisions; the same rule serves a running step and a cut-short run's logged decisions
(:mod:`empc_core.resume`), so a resumed run counts as the run it continues.
"""

from __future__ import annotations

from typing import Iterable

__all__ = ["RetryCounts", "step_flags", "count_step"]

#: per skill: ``(steps, steps with a forced query, steps whose first attempt had C(φ, o) ≤ τ_c,
#: steps with both)``
RetryCounts = dict[str, tuple[int, int, int, int]]


def step_flags(decisions: Iterable[tuple[int, float, bool, object]], tau_c: float) -> tuple[bool, bool]:
    """``(low, forced)`` of one step from its decisions ``(attempt, confidence, forced, query)``:
    whether its first attempt's confidence was at or under ``τ_c``, and whether a query was asked
    because the task-success constraint forced it (a forced decision that asks nothing, the
    ``NeverQuery`` baseline's, does not count)."""
    low = forced = False
    for attempt, confidence, was_forced, query in decisions:
        low = low or (attempt == 0 and confidence <= tau_c)
        forced = forced or (bool(was_forced) and query is not None)
    return low, forced


def count_step(counts: RetryCounts, skill: str, low: bool, forced: bool) -> None:
    """Add one finished step of ``skill`` to ``counts`` (in place)."""
    n, k, n_low, k_low = counts.get(skill, (0, 0, 0, 0))
    counts[skill] = (n + 1, k + forced, n_low + low, k_low + (forced and low))
