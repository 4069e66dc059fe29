"""Where ``empc robustness`` spends its time: the cost of a session run per method, in one process.

Runs every cell of one seed set of the packaged config (``--seed``, default 1000; ``--rollouts``,
default 30) through :func:`empc_core.experiments.robustness.run_cell` in this process, after one
cell to warm up, and prints per method the seconds, the session runs, the milliseconds per
session run and the share of the time; then the set's total, three times it (the packaged
config's three seed sets), the time spent in the garbage collector (``gc.callbacks``), and the
floor of the per-rollout session design: every E-MPC session at the cost of ``open_loop``'s,
whose decisions are nearly all found in the solutions memory, so that its cost is the session's
own loop (``docs/results.md``). With ``--parts`` it also times, per method, the calls the
sessions make of their estimator of ``g_t`` (its construction, its ``state`` and the members of
:class:`~empc_core.estimators.base.EstimatorCalls`) and of their policy's ``decide`` (E-MPC's
key, solutions memory and solver; a baseline's rule), each call once however deep it nests (a
timer costs about a microsecond a call), and prints what the three seed sets would take if the
estimators cost nothing, and if the decisions did too: what is left is the session's own loop,
the responder, the domain and the workload, the part a batched session would have to run for
many rollouts at once. The collector runs at this process's thresholds (Python's defaults,
unless set before :func:`main`); the default executor's worker raises them
(``empc_core.executors.process.WORKER_GC_THRESHOLD``).

Run from the repository root::

    .venv/bin/python benchmarks/robustness_methods.py [--rollouts 30] [--seed 1000] [--parts]
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import dataclasses
import gc
import time


@contextlib.contextmanager
def timed_parts(spent: dict[str, float]):
    """While the block runs, add to ``spent["estimator"]`` the seconds of every call a session
    makes of its estimator (construction, ``state``, the :class:`EstimatorCalls` members) and to
    ``spent["decision"]`` those of its policy's ``decide``; a call inside another timed call of
    the same part is not counted twice."""
    from empc_core.control import baselines, empc, policy
    from empc_core.estimators import base, open_loop, particle, true_state

    depth = collections.Counter()

    def timed(part, f):
        def call(*args, **kwargs):
            depth[part] += 1
            t0 = time.perf_counter()
            try:
                return f(*args, **kwargs)
            finally:
                depth[part] -= 1
                if not depth[part]:
                    spent[part] += time.perf_counter() - t0
        return call

    def own(modules, kind):
        return [c for m in modules for c in vars(m).values()
                if isinstance(c, type) and issubclass(c, kind) and c.__module__ == m.__name__]

    # (each class's own __init__ and state, or the inherited ones: OpenLoopEstimator's __init__ is
    # OpenLoopEngagement's)
    members = [(c, n, "estimator") for c in own((open_loop, particle, true_state), base.EstimatorBase)
               for n in ("__init__", "state") if any(n in k.__dict__ for k in c.__mro__[:-1])]
    members += [(c, "decide", "decision") for c in own((empc, baselines), policy.Policy) if "decide" in c.__dict__]
    saved = [(c, n, c.__dict__.get(n)) for c, n, _ in members]
    for c, n, part in members:
        m = next(k.__dict__[n] for k in c.__mro__ if n in k.__dict__)
        setattr(c, n, property(timed(part, m.fget)) if isinstance(m, property) else timed(part, m))
    of = base.EstimatorCalls.__dict__["of"]

    def timed_calls(cls, estimator):
        calls = of.__func__(cls, estimator)
        return dataclasses.replace(calls, **{n: timed("estimator", getattr(calls, n)) for n in base._OPTIONAL})

    base.EstimatorCalls.of = classmethod(timed_calls)
    try:
        yield
    finally:
        base.EstimatorCalls.of = of
        for c, n, m in saved:
            if m is None:
                delattr(c, n)
            else:
                setattr(c, n, m)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rollouts", type=int, default=30)
    parser.add_argument("--seed", type=int, default=1000, help="the seed set's first seed")
    parser.add_argument("--parts", action="store_true",
                        help="also time the sessions' estimators and decisions (module docstring)")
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
    spent: dict[str, float] = collections.defaultdict(float)
    parts: dict[str, dict[str, float]] = collections.defaultdict(lambda: collections.defaultdict(float))
    try:
        with timed_parts(spent) if args.parts else contextlib.nullcontext():
            for cell in cells:
                t0, before = time.perf_counter(), dict(spent)
                run_cell(cell)
                seconds[cell.method] += time.perf_counter() - t0
                sessions[cell.method] += len(cell.seeds) * cell.sessions
                for part, s in spent.items():
                    parts[cell.method][part] += s - before.get(part, 0.0)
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
    if args.parts:
        print("ms per session: the estimator's calls, the policy's decide, the rest (timed):")
        for method, s in seconds.items():
            e, d = parts[method]["estimator"], parts[method]["decision"]
            per = 1000 / sessions[method]
            print(f"  {method:22s} {e * per:6.2f}  {d * per:6.2f}  {(s - e - d) * per:6.2f}")
        e, d = sum(p["estimator"] for p in parts.values()), sum(p["decision"] for p in parts.values())
        print(f"{sets} seed sets with every estimator free {sets * (total - e):.1f} s; with every decision free "
              f"too {sets * (total - e - d):.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
