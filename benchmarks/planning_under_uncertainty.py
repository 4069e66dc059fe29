"""How E-MPC should plan with the particle filter's posterior when the calibration is right.

At ``f = 1`` of ``empc robustness`` (the person's true ``λ_g`` and ``K(q)`` are the calibrated
ones, ``docs/model.md``) the open-loop plan is already as good as the plan with the true state,
so every decision the filter changes costs Satisfaction. This script compares, on the same seeds
and paired by seed, E-MPC with ``open_loop`` against E-MPC with the particle filter planning

* ``median``: with the posterior's weighted medians (the filter's default),
* ``mean``: with the posterior's weighted means,
* ``expected-cost``: with the posterior's *expected cost*: every feasible action sequence of the
  decision's problem (the problem's own enumeration) is scored by the mean over ``--subsample``
  particles (drawn systematically by weight) of its engagement cost under each particle's
  ``g_{t_k}``, ``λ_g`` and ``K(q)``, plus the workload cost (the same for every particle); the
  sequence of least expected cost is asked (the solver's tie rule).

and, with ``--prior old``, the same with the filter's former prior (every particle's parameters
spread around the calibration, ``calibration_prior: 0``, ``alternative: normal``).

Run from the repository root (about a minute per seed set and variant on one core)::

    .venv/bin/python benchmarks/planning_under_uncertainty.py --seeds 100 200 300 --rollouts 30
"""

from __future__ import annotations

import argparse
import copy
import sys
from pathlib import Path

import numpy as np

_ROOT = Path(__file__).resolve().parents[1]
if str(_ROOT) not in sys.path:  # runnable from a checkout without installing
    sys.path.insert(0, str(_ROOT))

from empc_core.config import parse_run_config  # noqa: E402
from empc_core.control.empc import EMPC, EMPCOptions  # noqa: E402
from empc_core.control.enumeration import all_sequences  # noqa: E402
from empc_core.control.policy import Decision, DecisionState  # noqa: E402
from empc_core.control.problem import evaluate  # noqa: E402
from empc_core.control.solver import select_best  # noqa: E402
from empc_core.defaults import deep_merge, load_defaults  # noqa: E402
from empc_core.experiments.paired import paired_difference  # noqa: E402
from empc_core.experiments.robustness import load_robustness_config  # noqa: E402
from empc_core.runner import build_session  # noqa: E402

OLD_PRIOR = {"calibration_prior": 0.0, "alternative": "normal"}


class ExpectedCostEMPC(EMPC):
    """E-MPC choosing the sequence of least expected cost over the attached filter's particles."""

    def __init__(self, options: EMPCOptions, subsample: int):
        super().__init__(options)
        self.subsample = subsample
        self.filter = None

    def decide(self, state: DecisionState) -> Decision:
        pf = self.filter
        problem, actions = self.problem(state)
        seqs = all_sequences(problem)
        seqs = seqs[problem.allowed[np.arange(problem.horizon), seqs].all(axis=1)]
        w = pf.weights
        idx = np.minimum(np.searchsorted(np.cumsum(w), (0.5 + np.arange(self.subsample)) / self.subsample), w.size - 1)
        g_tk = pf.g_tk[idx]
        decay = np.exp(-np.exp(pf.log_lambda[idx]) * pf.params.seconds_per_step)
        column = {name: j for j, name in enumerate(pf.names)}
        k = np.zeros((idx.size, len(actions)))
        for a, q in enumerate(actions):
            if q is not None:
                k[:, a] = pf.impacts[idx, column[q.name]]
        n = seqs.shape[0]
        g_last = np.broadcast_to(g_tk, (n, idx.size)).copy()
        age = np.full(n, problem.age)
        engagement = np.zeros(n)
        for step in range(problem.horizon):
            a = seqs[:, step]
            asked = a != 0
            power = decay[None, :] ** age[:, None]
            g = power * g_last + np.where(asked[:, None], (1.0 - power) * k[:, a].T, 0.0)
            g_last = np.where(asked[:, None], g, g_last)
            age = np.where(asked, 1, age + 1)
            engagement += problem.w_engagement * ((problem.g_des - g) ** 2).mean(axis=1)
        cost = engagement + evaluate(problem, seqs).workload_cost.sum(axis=1)
        best = seqs[select_best(problem, seqs, cost)]
        return Decision(actions[best[0]], forced=state.forced)


def satisfaction(cfg, factor: float, g_des: float, seeds: range, estimator: dict, variant: str,
                 subsample: int, asked: dict | None = None) -> np.ndarray:
    """Satisfaction of each seed's run, shape (len(seeds),); the queries answered are counted
    into ``asked`` (name -> count) when given."""
    run = deep_merge(copy.deepcopy(cfg.base), {
        "policy": {"name": "empc"}, "user": {"g_des": g_des},
        "responder": {"options": {"true_user": {"lambda_g_factor": factor, "impact_factor": factor}}}})
    run["estimator"] = estimator
    session = build_session(parse_run_config(run, "benchmark"), "benchmark")
    if variant == "expected-cost":
        policy = ExpectedCostEMPC(EMPCOptions(**load_defaults("policies.yaml")["empc"]), subsample)
        policy.name = "EMPC"
        make = session._estimator  # the run's estimator factory: keep a hand on what it builds

        def attach(context):
            policy.filter = make(context)
            return policy.filter

        session.policy, session._estimator = policy, attach
    out = []
    for s in seeds:
        result = session.run(seed=s)
        out.append(result.metrics.satisfaction)
        for step in result.steps:
            for name in step.queries:
                if asked is not None:
                    asked[name] = asked.get(name, 0) + 1
    return np.array(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[100, 200, 300], help="first seed of each seed set")
    ap.add_argument("--rollouts", type=int, default=30)
    ap.add_argument("--factor", type=float, default=1.0, help="the calibration factor f")
    ap.add_argument("--g-des", type=float, nargs="+", default=[0.5, 0.8])
    ap.add_argument("--variants", nargs="+", default=["median", "mean", "expected-cost"],
                    choices=["median", "mean", "expected-cost"])
    ap.add_argument("--prior", choices=["new", "old"], default="new", help="old: the former prior (no calibration hypothesis)")
    ap.add_argument("--subsample", type=int, default=200, help="particles the expected cost averages over")
    args = ap.parse_args()
    cfg = load_robustness_config()
    prior = OLD_PRIOR if args.prior == "old" else {}
    print(f"f = {args.factor:g}, {args.prior} prior, seed sets {args.seeds} x {args.rollouts} rollouts; "
          "particle − open_loop, mean difference [95 % interval] (relative) and paired Wilcoxon p")
    for g in args.g_des:
        sets = [range(s, s + args.rollouts) for s in args.seeds]
        runs = len(sets) * args.rollouts
        asked: dict = {}
        ol = [satisfaction(cfg, args.factor, g, seeds, {"name": "open_loop"}, "", 0, asked) for seeds in sets]
        print(f"g_des = {g:g}, open_loop queries answered per run: "
              + ", ".join(f"{k} {v / runs:.2f}" for k, v in sorted(asked.items())))
        for variant in args.variants:
            options = {**prior, "plan_with": "mean" if variant == "mean" else "median"}
            asked = {}
            pf = [satisfaction(cfg, args.factor, g, seeds, {"name": "particle", "options": options}, variant,
                               args.subsample, asked) for seeds in sets]
            cells = []
            for a, b in [*zip(pf, ol), (np.concatenate(pf), np.concatenate(ol))]:
                d = paired_difference(a, b)
                cells.append(f"{d.mean:+.4f} [{d.lo:+.4f}, {d.hi:+.4f}] ({d.relative:+.2%}) p={d.p:.2g}")
            print(f"g_des = {g:g}, {variant:13s}: " + " | ".join(cells[:-1]) + f" || pooled {cells[-1]}; queries per run: "
                  + ", ".join(f"{k} {v / runs:.2f}" for k, v in sorted(asked.items())), flush=True)


if __name__ == "__main__":
    main()
