"""Vectorised exhaustive search of the E-MPC problem: the reference the solver is checked
against (tests and ``empc bench``). Cost grows as ``A^L``; keep it for small problems."""

from __future__ import annotations

import numpy as np

from .problem import MPCProblem, evaluate
from .solver import Solution, select_best

__all__ = ["enumerate_solve", "all_sequences"]

_CHUNK = 1 << 18


def all_sequences(problem: MPCProblem, start: int = 0, stop: int | None = None) -> np.ndarray:
    """Rows ``start..stop`` of every action sequence in lexicographic order, shape (N, L),
    infeasible ones included."""
    a, n_l = problem.n_actions, problem.horizon
    stop = a**n_l if stop is None else stop
    codes = np.arange(start, stop, dtype=np.int64)
    powers = a ** np.arange(n_l - 1, -1, -1, dtype=np.int64)
    return ((codes[:, None] // powers[None, :]) % a).astype(np.intp)


def enumerate_solve(problem: MPCProblem) -> Solution:
    """Evaluate every feasible sequence (in chunks) and return the optimum."""
    total = problem.n_actions**problem.horizon
    best_seq, best_cost = None, np.inf
    steps = np.arange(problem.horizon)
    for start in range(0, total, _CHUNK):
        seqs = all_sequences(problem, start, min(total, start + _CHUNK))
        seqs = seqs[problem.allowed[steps, seqs].all(axis=1)]
        if seqs.size == 0:
            continue
        costs = evaluate(problem, seqs).cost
        i = select_best(problem, seqs, costs)
        if best_seq is None:
            best_seq, best_cost = seqs[i], costs[i]
        else:
            pair = np.stack([best_seq, seqs[i]])
            j = select_best(problem, pair, np.array([best_cost, costs[i]]))
            best_seq, best_cost = pair[j], (best_cost, costs[i])[j]
    return Solution(tuple(int(x) for x in best_seq), float(best_cost), int(total))
