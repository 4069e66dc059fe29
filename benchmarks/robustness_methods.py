"""Where ``empc robustness`` spends its time: the cost of a session run per method, in one process.

Runs every cell of one seed set of the packaged config (``--seed``, default 1000; ``--rollouts``,
default 30) through :func:`empc_core.experiments.robustness.run_cell` in this process, after one
cell to warm up, and prints per method the seconds, the session runs, the milliseconds per
session run and the share of the time; then the set's total, three times it (the packaged
config's three seed sets), the time spent in the garbage collector (``gc.callbacks``), and the
floor of the per-rollout session design: every E-MPC session at the cost of ``open_loop``'s,
whose decisions are nearly all found in the solutions memory, so that its cost is the session's
own loop (``docs/results.md``). The collector runs at this process's thresholds (Python's
defaults, unless set before :func:`main`); the default executor's worker raises them
(``empc_core.executors.process.WORKER_GC_THRESHOLD``).

Run from the repository root::

    .venv/bin/python benchmarks/robustness_methods.py [--rollouts 30] [--seed 1000]
"""

from __future__ import annotations

import argparse
import collections
import gc
import time


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rollouts", type=int, default=30)
    parser.add_argument("--seed", type=int, default=1000, help="the seed set's first seed")
    args = parser.parse_args(argv)

    from empc_core.experiments.robustness import load_robustness_config, robustness_cells, run_cell

    cfg = load_robustness_config()
    cells = robustness_cells(cfg, args.rollouts, seeds=[args.seed])
    run_cell(cells[0])  # (imports, plugins, compiled tensors)
    collected = [0.0]
    began: list[float] = []

    def timed(phase: str, info: dict) -> None:
        if phase == "start":
            began.append(time.perf_counter())
        elif began:
            collected[0] += time.perf_counter() - began.pop()

    gc.callbacks.append(timed)
    seconds: dict[str, float] = collections.defaultdict(float)
    sessions: collections.Counter = collections.Counter()
    try:
        for cell in cells:
            t0 = time.perf_counter()
            run_cell(cell)
            seconds[cell.method] += time.perf_counter() - t0
            sessions[cell.method] += len(cell.seeds) * cell.sessions
    finally:
        gc.callbacks.remove(timed)
    total = sum(seconds.values())
    sets = len(cfg.seeds)
    print(f"robustness, seed set {args.seed}, {args.rollouts} rollouts, one process:")
    for method, s in seconds.items():
        print(f"  {method:22s} {s:7.2f} s  {sessions[method]:6d} session runs  {1000 * s / sessions[method]:6.2f} ms each"
              f"  {100 * s / total:5.1f} %")
    print(f"one seed set {total:.1f} s; {sets} seed sets {sets * total:.1f} s; the garbage collector "
          f"{collected[0]:.1f} s of it ({100 * collected[0] / total:.1f} %)")
    floor_ms = 1000 * seconds["EMPC[open_loop]"] / sessions["EMPC[open_loop]"]
    empc = sum(n for m, n in sessions.items() if m.startswith("EMPC["))
    baselines = sum(s for m, s in seconds.items() if not m.startswith("EMPC["))
    print(f"every E-MPC session at open_loop's {floor_ms:.2f} ms: {sets} seed sets would take "
          f"{sets * (empc * floor_ms / 1000 + baselines):.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
