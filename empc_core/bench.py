"""``empc bench``: the exact decision against a vectorised exhaustive search of the same random
problems, in the same run. Figures are printed, never asserted by timed tests.

The solver timed is :func:`~empc_core.control.solve`, the exact decision E-MPC takes (the
compiled enumeration up to 2048 sequences, branch and bound beyond); branch and bound alone is
timed beside it. Each method runs over every problem of a size in turn, a tight loop as a
controller calls it decision after decision, and ``solve`` once more right after each problem's
branch and bound (``solver_ms_median_after_search``: with the caches as another search leaves
them; until this was split, every figure was taken that way, one method after the other per
problem). Each problem's derived arrays (its lag contributions and history workload, computed
once per problem) are computed before any is timed, so that none pays them for another."""

from __future__ import annotations

import time
from typing import Any

import sys

import numpy as np

from .control.enumeration import enumerate_solve
from .control.problem import MPCProblem
from .control import solve
from .control.solver import branch_and_bound

__all__ = ["SIZES", "random_problem", "run_bench"]

#: (|A| including the no-query action, L)
SIZES = ((3, 5), (3, 10), (5, 8), (5, 10))
_SMALL_SIZES = SIZES[:2]
_H = 10


def random_problem(rng: np.random.Generator, actions: int, horizon: int, kernel: str = "default") -> MPCProblem:
    """A random E-MPC problem: integer difficulties 1–3, impacts in [0.2, 1], about one step in
    five forced (a random non-empty subset of the queries allowed), a random history, ``g_tk``,
    age, ``g_des`` and ``τ_w``; the default kernel (0.025 on every lag) or a general one
    (independent weights in [0, 0.05] per lag and component)."""
    loads = np.zeros((actions, 2))
    loads[1:] = rng.integers(1, 4, size=(actions - 1, 2))
    impacts = np.r_[0.0, rng.uniform(0.2, 1.0, actions - 1)]
    allowed = np.ones((horizon, actions), dtype=bool)
    for l in range(horizon):
        if rng.random() < 0.2:
            subset = rng.random(actions) < 0.5
            subset[0] = False
            if not subset.any():
                subset[rng.integers(1, actions)] = True
            allowed[l] = subset
    weights = np.full((_H, 2), 0.025) if kernel == "default" else rng.uniform(0.0, 0.05, (_H, 2))
    history = np.zeros((_H, 2))
    past = rng.integers(0, _H, size=3)
    history[past] = rng.integers(0, 3, size=(3, 2))
    return MPCProblem(
        loads=loads, impacts=impacts, allowed=allowed, g_tk=float(rng.uniform()), age=int(rng.integers(0, 5)),
        step_decay=float(np.exp(-0.5)), kernel=weights, bias=0.0, history=history,
        g_des=float(rng.uniform()), tau_w=float(rng.choice([0.25, 0.5, 0.75, 1.0])), w_engagement=1.0, lambda_w=100.0,
    )


def _row(actions: int, horizon: int, kernel: str, instances: int, rng: np.random.Generator,
         tick: Any = None) -> dict[str, Any]:
    problems = []
    for _ in range(instances):
        problem = random_problem(rng, actions, horizon, kernel)
        problem.lag_contributions(), problem.history_workload()
        problems.append(problem)
    # each method over every problem in turn (a tight loop, as a controller calls it decision
    # after decision); then solve once more right after each problem's branch and bound, with the
    # caches as another search leaves them
    solved, solver_ms = _timed(solve, problems, tick)
    enumerated, enum_ms = _timed(lambda p: enumerate_solve(p, compile_small=False), problems, tick)
    searched, bnb_ms, after_ms = [], [], []
    for problem in problems:
        t0 = time.perf_counter()
        searched.append(branch_and_bound(problem))
        t1 = time.perf_counter()
        solve(problem)
        t2 = time.perf_counter()
        bnb_ms.append((t1 - t0) * 1e3)
        after_ms.append((t2 - t1) * 1e3)
        if tick is not None:
            tick()
    mismatches = sum(any(abs(x.cost - e.cost) > 1e-9 * max(1.0, abs(e.cost)) for x in (s, b))
                     for s, e, b in zip(solved, enumerated, searched))
    sm, em = float(np.median(solver_ms)), float(np.median(enum_ms))
    return {"actions": actions, "horizon": horizon, "kernel": kernel, "instances": instances,
            "mismatches": int(mismatches), "solver_ms_median": round(sm, 4), "enumeration_ms_median": round(em, 4),
            "speedup": round(em / sm, 2), "branch_and_bound_ms_median": round(float(np.median(bnb_ms)), 4),
            "solver_ms_median_after_search": round(float(np.median(after_ms)), 4)}


def _timed(method: Any, problems: list[MPCProblem], tick: Any = None) -> tuple[list, list[float]]:
    """``method`` of every problem in turn: the results and each call's wall time [ms]."""
    results, ms = [], []
    for problem in problems:
        t0 = time.perf_counter()
        results.append(method(problem))
        ms.append((time.perf_counter() - t0) * 1e3)
        if tick is not None:
            tick()
    return results, ms


def run_bench(instances: int = 1000, large_instances: int = 10, seed: int = 0, progress: bool = False) -> list[dict]:
    """Rows for every size with the default kernel, and for the two small sizes with a general
    per-lag kernel. ``instances`` random problems at the small sizes, ``large_instances`` at the
    large ones (where one enumeration takes seconds)."""
    rng = np.random.default_rng(seed)
    plan = [(a, l, "default", instances if (a, l) in _SMALL_SIZES else large_instances) for a, l in SIZES]
    plan += [(a, l, "general", instances) for a, l in _SMALL_SIZES]
    rows = []
    bar = None
    if progress:  # on stderr, so that --json output stays clean; outside the timed calls
        from tqdm import tqdm

        bar = tqdm(total=3 * sum(n for *_, n in plan), desc="bench", unit="call", file=sys.stderr)
    try:
        for a, l, kernel, n in plan:
            if bar is not None:
                bar.set_description(f"bench: |A|={a} L={l} kernel={kernel}")
            rows.append(_row(a, l, kernel, n, rng, None if bar is None else bar.update))
    finally:
        if bar is not None:
            bar.close()
    return rows
