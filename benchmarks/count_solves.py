"""How many exact solves E-MPC makes in the paper study's E-MPC runs, for how many decisions.

Runs every distinct condition of ``empc reproduce`` whose policy is E-MPC or one of its
variants that reads both targets (EMPC, NoFakeQueries, the appendix's query-impact and λ_g
sweeps), ``--rollouts`` seeds each, in one process from a cold cache, and counts the calls of
the exact solver. A solve happens only when E-MPC's remembered solutions have no equal problem.

Run from the repository root (or with a checkout of another commit first on ``PYTHONPATH``)::

    .venv/bin/python benchmarks/count_solves.py
"""

from __future__ import annotations

import argparse
import json
import time


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rollouts", type=int, default=30)
    args = parser.parse_args(argv)

    import empc_core.control.empc as empc
    from empc_core.config import parse_run_config
    from empc_core.experiments.simulation import PAPER_SIMULATION, load_simulation_config, simulation_jobs
    from empc_core.runner import build_session

    solves = [0]
    real = empc.solve

    def counting(problem):
        solves[0] += 1
        return real(problem)

    empc.solve = counting
    cfg = load_simulation_config(PAPER_SIMULATION)
    runs: dict[str, dict] = {}
    for job in simulation_jobs(cfg, args.rollouts):
        if job.key[0][0] in ("EMPC", "NoFakeQueries", "A2", "A3"):
            resolved = parse_run_config(job.run, "study").model_dump(mode="json")
            runs.setdefault(json.dumps(resolved, sort_keys=True), resolved)
    decisions = 0
    t0 = time.process_time()
    for run in runs.values():
        session = build_session(parse_run_config(run, "study"))
        for seed in range(args.rollouts):
            decisions += sum(step.attempts for step in session.run(seed).steps)
    print(f"{len(runs)} distinct conditions × {args.rollouts} rollouts: {decisions} decisions, {solves[0]} exact "
          f"solves ({time.process_time() - t0:.1f} s CPU)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
