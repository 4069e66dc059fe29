"""The exact decision before and after a change, in one process: the compiled enumeration's
screen at the paper's size and branch and bound at the large sizes, on the same random problems
as ``empc bench``, the two versions alternating problem by problem.

    .venv/bin/python benchmarks/bench_solve.py --before 852a3df

The code of ``--before`` (its ``empc_core/control/enumeration.py`` and ``solver.py``, from
``git show``) is loaded beside the working tree's as modules of ``empc_core.control``; both use
the working tree's ``MPCProblem``. Printed per size: the median wall time of a call of each
version [ms] and their ratio, and whether every optimum (sequence and cost) is the same. At
``(3, 5)`` twice: in a tight loop (each version over every problem in turn, three times
alternating) and right after a branch and bound of the problem (with the caches as another
search leaves them, as ``empc bench`` took every figure before it timed each method in a loop
of its own). Figures only; nothing is asserted.
"""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def _load_before(commit: str, folder: Path) -> tuple:
    """The enumeration and solver modules of ``commit``."""
    modules = []
    for name in ("solver", "enumeration"):
        path = folder / f"{name}.py"
        path.write_text(subprocess.run(["git", "show", f"{commit}:empc_core/control/{name}.py"], cwd=ROOT, check=True,
                                       capture_output=True, text=True).stdout)
        spec = importlib.util.spec_from_file_location(f"empc_core.control._before_{name}", path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module
        spec.loader.exec_module(module)
        modules.append(module)
    return tuple(modules)


def _problems(actions: int, horizon: int, n: int, seed: int) -> list:
    from empc_core.bench import random_problem

    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        p = random_problem(rng, actions, horizon, "default" if i % 2 == 0 else "general")
        p.lag_contributions(), p.history_workload()
        out.append(p)
    return out


def _same(a, b) -> bool:
    return a.sequence == b.sequence and abs(a.cost - b.cost) <= 1e-9 * max(1.0, abs(a.cost))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--before", required=True, help="the commit to compare the working tree with")
    ap.add_argument("--instances", type=int, default=1500, help="problems at (3, 5)")
    ap.add_argument("--large-instances", type=int, default=60, help="problems at each large size")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    from empc_core.control import enumeration, solver

    with tempfile.TemporaryDirectory() as tmp:
        old_solver, old_enumeration = _load_before(args.before, Path(tmp))
    problems = _problems(3, 5, args.instances, args.seed)
    versions = {"before": old_enumeration.enumerate_solve, "now": enumeration.enumerate_solve}
    for p in problems:  # every structure compiled by both first: the loops time the decision alone
        for solve in versions.values():
            solve(p)
    loop = {name: [] for name in versions}
    for _ in range(3):
        for name, solve in versions.items():
            for p in problems:
                t0 = time.perf_counter()
                solve(p)
                loop[name].append(time.perf_counter() - t0)
    after = {name: [] for name in versions}
    same = 0
    for i, p in enumerate(problems):
        results = {}
        for name in (("before", "now") if i % 2 else ("now", "before")):
            solver.branch_and_bound(p)
            t0 = time.perf_counter()
            results[name] = versions[name](p)
            after[name].append(time.perf_counter() - t0)
        same += _same(results["before"], results["now"])
    for label, times in (("tight loop", loop), ("after a search", after)):
        b, n = (float(np.median(times[k])) * 1e3 for k in ("before", "now"))
        print(f"(3, 5) compiled enumeration, {label}: before {b:.4f} ms, now {n:.4f} ms, {b / n:.2f}x")
    print(f"(3, 5): the same optimum in {same} of {len(problems)} problems")
    for size in ((5, 10), (3, 10), (5, 8)):
        times = {"before": [], "now": []}
        same = 0
        problems = _problems(*size, args.large_instances, args.seed + 1)
        for i, p in enumerate(problems):
            results = {}
            for name, bnb in ((("before", old_solver.branch_and_bound), ("now", solver.branch_and_bound)) if i % 2 else
                              (("now", solver.branch_and_bound), ("before", old_solver.branch_and_bound))):
                t0 = time.perf_counter()
                results[name] = bnb(p)
                times[name].append(time.perf_counter() - t0)
            same += _same(results["before"], results["now"])
        b, n = (float(np.median(times[k])) * 1e3 for k in ("before", "now"))
        print(f"{size} branch and bound: before {b:.3f} ms, now {n:.3f} ms, {b / n:.2f}x; the same optimum in "
              f"{same} of {len(problems)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
