"""E-MPC against the baselines on the assembly domain.

For each persona ``g_des`` (0.2, 0.5, 0.8; ``tau_w`` 0.5) and each method, runs ``configs/assembly.yaml``
(the domain, the simulated user) over the same seeds and prints the mean Satisfaction,
Engagement Accuracy, Workload Compliance and Skill Success.

    python plugins/assembly/benchmarks/compare.py [--seeds 30] [--config configs/assembly.yaml]
"""

from __future__ import annotations

import argparse
import copy
from pathlib import Path

import numpy as np

from empc_core.config import parse_run_config, read_yaml
from empc_core.runner import build_session

METHODS: dict[str, dict] = {
    "empc": {"name": "empc"},
    "always_query": {"name": "always_query"},
    "never_query": {"name": "never_query"},
    "task_confidence_aware": {"name": "task_confidence_aware"},
    "workload_aware(g=2)": {"name": "workload_aware", "options": {"gamma_scale": 2.0}},
    "random": {"name": "random"},
    "periodic": {"name": "periodic"},
    "no_fake_queries": {"name": "no_fake_queries"},
}
METRICS = ("satisfaction", "engagement_acc", "workload_compliance", "skill_success")
HEADERS = ("Satisfaction", "Engagement Acc", "Compliance", "Skill Success")


def evaluate(base: dict, method: dict, g_des: float, tau_w: float, seeds: int) -> np.ndarray:
    """(seeds, 4) metrics of ``method`` for one persona."""
    data = copy.deepcopy(base)
    data["policy"] = method
    data.setdefault("user", {}).update(g_des=g_des, tau_w=tau_w, g_des_schedule=[])
    session = build_session(parse_run_config(data, "compare"), "compare")
    out = []
    for seed in range(seeds):
        m = session.run(seed).metrics
        out.append([getattr(m, k) for k in METRICS])
    return np.array(out)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=str(Path(__file__).resolve().parents[3] / "configs" / "assembly.yaml"))
    parser.add_argument("--seeds", type=int, default=30)
    parser.add_argument("--tau-w", type=float, default=0.5)
    parser.add_argument("--g-des", type=float, nargs="+", default=[0.2, 0.5, 0.8])
    args = parser.parse_args(argv)
    base = read_yaml(args.config)
    base.pop("observers", None)
    for g_des in args.g_des:
        print(f"\npersona g_des={g_des}, tau_w={args.tau_w}, {args.seeds} seeds")
        print(f"{'method':24s}" + "".join(f"{h:>16s}" for h in HEADERS))
        for label, method in METHODS.items():
            mean = evaluate(base, method, g_des, args.tau_w, args.seeds).mean(axis=0)
            print(f"{label:24s}" + "".join(f"{v:16.3f}" for v in mean), flush=True)


if __name__ == "__main__":
    main()
