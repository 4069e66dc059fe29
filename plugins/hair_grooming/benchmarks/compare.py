"""E-MPC against the baselines on the hair-grooming domain.

Every method runs the same seeded rollouts (common random numbers) of ``configs/hair_grooming.yaml``
for g_des 0.2 / 0.5 / 0.8 at tau_w 0.5 and prints the mean Satisfaction, Engagement Accuracy,
Workload Compliance and Skill Success per method and g_des.

    python plugins/hair_grooming/benchmarks/compare.py [--seeds 30] [--jobs 8]
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from empc_core.config import parse_run_config, read_yaml
from empc_core.defaults import deep_merge
from empc_core.runner import build_session

CONFIG = Path(__file__).resolve().parents[3] / "configs" / "hair_grooming.yaml"
METHODS = {
    "EMPC": {"name": "empc"},
    "NoFakeQueries": {"name": "no_fake_queries"},
    "AlwaysQuery": {"name": "always_query"},
    "NeverQuery": {"name": "never_query"},
    "TaskConfidenceAware": {"name": "task_confidence_aware"},
    "WorkloadAware(g=2)": {"name": "workload_aware", "options": {"gamma_scale": 2.0}},
    "Random": {"name": "random"},
    "Periodic": {"name": "periodic"},
}
G_DES = (0.2, 0.5, 0.8)
COLUMNS = ("satisfaction", "engagement_acc", "workload_compliance", "skill_success")


def _cell(job: tuple[str, float, int]) -> tuple[str, float, np.ndarray]:
    method, g_des, seeds = job
    data = deep_merge(read_yaml(CONFIG), {"policy": METHODS[method], "user": {"g_des": g_des, "tau_w": 0.5}})
    session = build_session(parse_run_config(data, str(CONFIG)), str(CONFIG))
    rows = []
    for seed in range(seeds):
        m = session.run(seed).metrics.as_dict()
        rows.append([m[c] for c in COLUMNS])
    return method, g_des, np.array(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=30)
    parser.add_argument("--jobs", type=int, default=8)
    args = parser.parse_args()
    jobs = [(m, g, args.seeds) for g in G_DES for m in METHODS]
    with ProcessPoolExecutor(args.jobs) as pool:
        results = {(m, g): r for m, g, r in pool.map(_cell, jobs)}
    print(f"{args.seeds} seeds per cell, tau_w = 0.5; mean (std) over seeds")
    print(f"{'g_des':>5} {'method':<20} " + " ".join(f"{c:>20}" for c in ("Satisfaction", "Engagement Acc",
                                                                         "Compliance", "Skill Success")))
    for g in G_DES:
        for m in METHODS:
            r = results[(m, g)]
            cells = " ".join(f"{mu:>12.3f} ({sd:.3f})" for mu, sd in zip(r.mean(axis=0), r.std(axis=0)))
            print(f"{g:>5} {m:<20} {cells}")
        print()


if __name__ == "__main__":
    main()
