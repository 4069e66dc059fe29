"""The particle filter's design question, asked on design seeds and answered on evaluation seeds.

The filter's prior and plan (``docs/model.md``, *Why the filter lost to open loop at f = 1*) were
chosen among eight variants on seeds 100–329, the seeds its claims were then checked on. This
script asks the question again with the split: every variant runs ``empc robustness``'s cells at
the given factors (default ``f = 1``: where a filter can only lose), one session, E-MPC with
``open_loop`` and with the variant, paired by seed, on the design seed sets and then on the
evaluation seed sets, with the packaged config's simulated person (its ``person_spread``).

The pick is stated before the data: the variant whose worst pooled lower bound over the personas
of ``(particle − open_loop) / open_loop`` (the 95 % BCa interval) is the highest **on the design
seeds**; the evaluation seeds then say whether that pick meets the no-harm rule (lower bound above
``−no_harm``) and where it ranks there. Prints one line per variant and split and the verdict.

Run from the repository root::

    .venv/bin/python benchmarks/filter_design_split.py --workers 2 --out /tmp/filter_split
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
from pathlib import Path

import yaml

VARIANTS = {
    "former: all spread (normal), mean": {"calibration_prior": 0.0, "alternative": "normal", "plan_with": "mean"},
    "former without the spread of lambda_g": {"calibration_prior": 0.0, "alternative": "normal", "plan_with": "mean",
                                              "lambda_log_sd": 0.0},
    "former without the spread of K": {"calibration_prior": 0.0, "alternative": "normal", "plan_with": "mean",
                                       "impact_sd": 0.0},
    "neither spread (g_0 alone)": {"calibration_prior": 0.0, "alternative": "normal", "plan_with": "mean",
                                   "lambda_log_sd": 0.0, "impact_sd": 0.0},
    "H0 + normal, mean": {"alternative": "normal", "plan_with": "mean"},
    "H0 + normal, median": {"alternative": "normal", "plan_with": "median"},
    "H0 + non-local, mean": {"alternative": "nonlocal", "plan_with": "mean"},
    "H0 + non-local, median (default)": {},
}


def _config(base: dict, options: dict, factors: list[float]) -> dict:
    cfg = copy.deepcopy(base)
    cfg.update(factors=factors, sessions=1, baselines={}, estimators=["open_loop", "particle"],
               estimator_options={"particle": options})
    cfg["targets"]["no_harm_factors"] = factors
    return cfg


def main(argv: list[str] | None = None) -> int:
    from empc_core.experiments.robustness import ROBUSTNESS
    from empc_core.experiments.robustness_report import run_robustness
    from empc_core.shards import ExecutionSettings

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--design", type=int, nargs="+", default=[100, 200, 300])
    ap.add_argument("--evaluation", type=int, nargs="+", default=None, help="default: the packaged config's seeds")
    ap.add_argument("--factors", type=float, nargs="+", default=[1.0])
    ap.add_argument("--rollouts", type=int, default=30)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--variants", type=int, nargs="+", default=None, metavar="I",
                    help="only these variants, by their index in VARIANTS (0 .. 7; default every one)")
    args = ap.parse_args(argv)
    variants = {name: o for i, (name, o) in enumerate(VARIANTS.items()) if args.variants is None or i in args.variants}

    base = yaml.safe_load(ROBUSTNESS.read_text())
    evaluation = args.evaluation or base["seeds"]
    no_harm = base["targets"]["no_harm"]
    settings = ExecutionSettings("process", args.workers)
    found: dict[tuple[str, str], list[dict]] = {}
    for split, seeds in (("design", args.design), ("evaluation", evaluation)):
        for i, (name, options) in enumerate(VARIANTS.items()):
            if name not in variants:
                continue
            folder = args.out / f"{split}-{i}"
            path = args.out / f"{split}-{i}.yaml"
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(yaml.safe_dump(_config(base, options, args.factors)))
            checks = run_robustness(folder, rollouts=args.rollouts, config=path, settings=settings, progress=False,
                                    seeds=seeds)
            pooled = [t for t in checks["targets"] if t["target"] == ("no_harm_pooled" if len(seeds) > 1 else "no_harm")]
            found[(split, name)] = pooled
            cells = "; ".join(f"f {t['factor']:g} g_des {t['g_des']:g}: {t['diff']:+.4f} [{t['lo']:+.4f}, "
                              f"{t['hi']:+.4f}] ({t['lo'] / (t['bound'] / -no_harm):+.2%} lower), p {t['p_wilcoxon']:.2g}"
                              for t in pooled)
            print(f"{split} {' '.join(map(str, seeds))} | {name} | {cells}", flush=True)

    def worst(split: str, name: str) -> float:
        # the lower bound as a share of open loop's mean: bound = −no_harm · reference
        return min(t["lo"] / (t["bound"] / -no_harm) for t in found[(split, name)])

    pick = max(variants, key=lambda n: worst("design", n))
    ranks = sorted(variants, key=lambda n: -worst("evaluation", n))
    held = all(t["met"] for t in found[("evaluation", pick)])
    summary = {"pick_on_design": pick, "design_worst_lower": worst("design", pick),
               "evaluation_worst_lower": worst("evaluation", pick), "evaluation_rank": ranks.index(pick) + 1,
               "evaluation_best": ranks[0], "no_harm_met_on_evaluation": held}
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
