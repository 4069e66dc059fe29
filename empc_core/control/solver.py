"""Exact solver of the E-MPC problem: a vectorised breadth-first branch and bound.

The search keeps, level by level, the partial action sequences that can still be optimal. Two
rules remove a partial sequence, and neither can remove an optimal one:

* **Bound.** Its cost so far plus a lower bound on the rest exceeds the cost of a complete
  feasible sequence found so far. The bound adds (a) the workload penalty the future incurs even
  if nothing more is asked (queries only add workload: weights and loads are ≥ 0), and (b) the
  engagement penalty of the distance from ``g_des`` to the interval every future ``g`` must lie
  in: ``g_{t_k}·a^{age}`` from below (impacts are ≥ 0), and from above ``max(g_{t_k}, K_max)``
  once a query can have been asked (a query mixes ``g_{t_k}`` with an impact ``≤ K_max``), else
  ``g_{t_k}·a^{age}`` itself.
* **Dominance.** Two partial sequences with the same step of last query and the same future
  workload contributions differ, for every completion, only through ``g_{t_k}``, on which every
  future ``g_s`` depends linearly with slope ``a^{s − t_k}`` whatever is asked in between. The
  future cost is therefore Lipschitz in ``g_{t_k}`` with constant
  ``M = 2·w_g·max(g_des, 1 − g_des)·Σ_s a^{s − t_k}``; a sequence whose cost exceeds another's
  by more than ``M·|Δg_{t_k}|`` is beaten by it under every completion.

Ties (within a relative 1e-12) go to the sequence whose first action adds the least workload,
then to the lower action index, so "no query" wins a tie.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .problem import MPCProblem

__all__ = ["Solution", "branch_and_bound", "select_best"]

_REL_TOL = 1e-12
_UB_PROBES = 32


@dataclass(frozen=True)
class Solution:
    """The optimal action sequence (indices, length ``L``) and its cost; ``nodes`` counts the
    partial sequences the search generated, ``bounded`` and ``dominated`` how many of them the
    bound and the dominance rule removed (0 for enumeration)."""

    sequence: tuple[int, ...]
    cost: float
    nodes: int
    bounded: int = 0
    dominated: int = 0

    @property
    def first(self) -> int:
        return self.sequence[0]


def select_best(problem: MPCProblem, sequences: np.ndarray, costs: np.ndarray) -> int:
    """Index of the optimal row with the tie rule of the module docstring."""
    best = float(costs.min())
    tied = np.flatnonzero(costs <= best + _REL_TOL * max(1.0, abs(best)))
    if tied.size == 1:
        return int(tied[0])
    first = sequences[tied, 0]
    added = problem.lag_contributions()[0, first]
    order = np.lexsort(tuple(sequences[tied, ::-1].T) + (added,))
    return int(tied[order[0]])


def _greedy_completion(problem: MPCProblem, l: int, g_tk, last, future_w, hist_w, contrib,
                       retry) -> tuple[np.ndarray, np.ndarray]:
    """Complete partial sequences (state after step ``l``) greedily, each step taking the
    feasible action of least stage cost; returns the completed tails, shape (K, L − l − 1), and
    the cost they add (the sum of their stage costs, shape (K,)). Any feasible completion gives
    an upper bound; a greedy one gives a tight one cheaply."""
    n_l = problem.horizon
    k = g_tk.size
    g_tk, last, future_w = g_tk.copy(), last.copy(), future_w.copy()
    tails = np.empty((k, n_l - l - 1), dtype=np.intp)
    added = np.zeros(k)
    rows = np.arange(k)
    for m in range(l + 1, n_l):
        acts = np.flatnonzero(problem.allowed[m])
        decay = problem.step_decay ** (m - last)
        queried = acts != 0
        g = decay[:, None] * g_tk[:, None] + np.where(queried, (1.0 - decay[:, None]) * problem.impacts[acts], 0.0)
        w = hist_w[m] + future_w[:, m, None] + contrib[0, acts][None, :] + retry[m, 0, acts][None, :]
        stage = problem.w_engagement * (problem.g_des - g) ** 2 + problem.lambda_w * np.maximum(0.0, w - problem.tau_w) ** 2
        pick = np.argmin(stage, axis=1)
        added += stage[rows, pick]
        a = acts[pick]
        tails[:, m - l - 1] = a
        q = a != 0
        g_tk = np.where(q, g[rows, pick], g_tk)
        last = np.where(q, m, last)
        future_w[:, m:] += contrib[: n_l - m, a].T + retry[m][: n_l - m, a].T
    return tails, added


def _row_groups(key: np.ndarray) -> np.ndarray:
    """A label per row of ``key`` (K, D), equal for equal rows and only for them (the partition
    ``np.unique(key, axis=0, return_inverse=True)`` gives, several times cheaper: one
    ``lexsort`` of the columns and a comparison of neighbours)."""
    order = np.lexsort(key.T[::-1])
    ordered = key[order]
    starts = np.empty(order.size, dtype=bool)
    starts[0] = True
    np.any(ordered[1:] != ordered[:-1], axis=1, out=starts[1:])
    labels = np.empty(order.size, dtype=np.intp)
    labels[order] = np.cumsum(starts) - 1
    return labels


def branch_and_bound(problem: MPCProblem) -> Solution:
    """The exact minimum of the E-MPC cost over all feasible sequences."""
    n_l = problem.horizon
    dec = problem.step_decay
    impacts = problem.impacts
    gd, wg, lw, tw = problem.g_des, problem.w_engagement, problem.lambda_w, problem.tau_w
    contrib = problem.lag_contributions()
    retry = problem.retry_contributions()
    hist_w = problem.history_workload()
    query_allowed = problem.allowed.copy()
    query_allowed[:, 0] = False
    k_step = np.where(query_allowed, impacts[None, :], -np.inf).max(axis=1)
    k_upto = np.maximum.accumulate(k_step)
    slope = 2.0 * wg * max(gd, 1.0 - gd)

    cost = np.zeros(1)
    g_tk = np.array([problem.g_tk])
    last = np.array([-problem.age])
    future_w = np.zeros((1, n_l))
    seqs = np.zeros((1, 0), dtype=np.intp)
    upper = np.inf
    nodes = bounded = n_dominated = 0

    for l in range(n_l):
        acts = np.flatnonzero(problem.allowed[l])
        parent = np.repeat(np.arange(cost.size), acts.size)
        a = np.tile(acts, cost.size)
        nodes += a.size
        queried = a != 0
        decay = dec ** (l - last[parent])
        g = decay * g_tk[parent] + np.where(queried, (1.0 - decay) * impacts[a], 0.0)
        w_l = hist_w[l] + future_w[parent, l] + contrib[0, a] + retry[l, 0, a]
        cost = cost[parent] + wg * (gd - g) ** 2 + lw * np.maximum(0.0, w_l - tw) ** 2
        g_tk = np.where(queried, g, g_tk[parent])
        last = np.where(queried, l, last[parent])
        future_w = future_w[parent]
        future_w[:, l:] += contrib[: n_l - l, a].T + retry[l][: n_l - l, a].T
        seqs = np.concatenate([seqs[parent], a[:, None]], axis=1)
        if l == n_l - 1:
            break

        ahead = np.arange(l + 1, n_l)
        decay_ahead = dec ** (ahead[None, :] - last[:, None])
        lo = g_tk[:, None] * decay_ahead
        hi = np.where(np.isfinite(k_upto[None, l + 1 :]), np.maximum(g_tk[:, None], k_upto[None, l + 1 :]), lo)
        gap = np.maximum(0.0, lo - gd) + np.maximum(0.0, gd - hi)
        w_rest = np.maximum(0.0, hist_w[None, l + 1 :] + future_w[:, l + 1 :] - tw)
        bound = cost + wg * (gap**2).sum(axis=1) + lw * (w_rest**2).sum(axis=1)

        # the most promising nodes (which of them, not their order, matters: any feasible
        # completion bounds the optimum from above)
        probe = np.argpartition(bound, _UB_PROBES)[:_UB_PROBES] if bound.size > _UB_PROBES else np.arange(bound.size)
        _, added = _greedy_completion(problem, l, g_tk[probe], last[probe], future_w[probe], hist_w, contrib, retry)
        upper = min(upper, float((cost[probe] + added).min()))  # the cost of a feasible sequence
        keep = bound <= upper + _REL_TOL * max(1.0, upper)
        bounded += int(keep.size - np.count_nonzero(keep))

        if keep.sum() > 1:
            idx = np.flatnonzero(keep)
            key = np.round(future_w[idx, l + 1 :] * 1e9)
            if wg > 0:  # without the engagement term g_{t_k} and t_k do not matter
                key = np.concatenate([last[idx, None], key], axis=1)
            group = _row_groups(key)
            order = np.lexsort((cost[idx], group))
            starts = np.flatnonzero(np.r_[True, group[order][1:] != group[order][:-1]])
            best_of = idx[order[starts]][group]
            lipschitz = slope * decay_ahead[idx].sum(axis=1)
            margin = lipschitz * np.abs(g_tk[idx] - g_tk[best_of])
            dominated = cost[best_of] + margin < cost[idx] - _REL_TOL * max(1.0, upper)
            keep[idx[dominated]] = False
            n_dominated += int(np.count_nonzero(dominated))

        cost, g_tk, last, future_w, seqs = cost[keep], g_tk[keep], last[keep], future_w[keep], seqs[keep]

    i = select_best(problem, seqs, cost)
    return Solution(tuple(int(x) for x in seqs[i]), float(cost[i]), nodes, bounded, n_dominated)
