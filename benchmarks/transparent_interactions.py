"""The feeding domain's transparent interactions (docs/model.md, "Transparent interactions"):
the four metrics and what E-MPC asks, with and without ``which_next``, ``bite_size`` and
``explain_next``, over the paper's three personas, and a sweep of the assumed parameters.

Every run is the abstract feeding model of the paper's study (``configs/feeding_transparent.yaml``
with ``model: abstract``), the simulated user without noise, seeds 0..N-1 per condition (the
same world draws in every condition). Prints one line per condition: the mean of each metric
over the seeds and the personas, the share of the interactions asked that were engagement-only
questions (the paper's fake queries), the share that were transparent (plan, parameter,
explanation) and the mean number asked per run.

Run from the repository root::

    .venv/bin/python benchmarks/transparent_interactions.py --seeds 30
"""

from __future__ import annotations

import argparse
import itertools
import sys
from pathlib import Path

import numpy as np

from empc_core.config import load_run_config
from empc_core.runner import build_session

ROOT = Path(__file__).resolve().parents[1]
PERSONAS = (0.2, 0.5, 0.8)  # g_des of the paper's three personas
NEW = ("which_next", "bite_size", "explain_next")


def condition(overrides: dict | None, with_new: bool):
    cfg = load_run_config(ROOT / "configs" / "feeding_transparent.yaml")
    options = {**cfg.domain.options, "model": "abstract"}
    queries = dict(options["queries"])
    for name, values in (overrides or {}).items():
        queries[name] = {**queries[name], **values}
    options["queries"] = queries if with_new else {}
    return cfg.model_copy(update={"domain": cfg.domain.model_copy(update={"options": options}),
                                  "responder": cfg.responder.model_copy(update={"options": {}})})


def run(cfg, seeds: int) -> dict[str, float]:
    metrics, fake, transparent, asked = [], 0, 0, 0
    for g_des in PERSONAS:
        c = cfg.model_copy(update={"user": cfg.user.model_copy(update={"g_des": g_des, "g_des_schedule": {}})})
        session = build_session(c)
        kinds = {q.name: q for q in session.domain.queries}
        for seed in range(seeds):
            result = session.run(seed)
            metrics.append(result.metrics.as_dict())
            for step in result.steps:
                for name in step.queries:
                    asked += 1
                    fake += kinds[name].engagement_only
                    transparent += name in NEW
    out = {k: float(np.mean([m[k] for m in metrics])) for k in metrics[0]}
    runs = len(PERSONAS) * seeds
    out.update(fake_share=fake / max(asked, 1), transparent_share=transparent / max(asked, 1), asked=asked / runs)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--sweep", action="store_true", help="also sweep K and q_d of which_next and K of explain_next")
    args = ap.parse_args(argv)
    rows = [("paper query set (shape_mcq, draw_points)", condition(None, False)),
            ("+ which_next, bite_size, explain_next (configs/feeding_transparent.yaml)", condition(None, True))]
    if args.sweep:
        for k, qd in itertools.product((0.3, 0.45, 0.75, 0.9), (0.5, 1.0, 2.0)):
            rows.append((f"which_next K={k} q_d=q_rd={qd}", condition({"which_next": {"impact": k, "q_d": qd, "q_rd": qd}}, True)))
        for k in (0.05, 0.4, 0.6):
            rows.append((f"explain_next K={k}", condition({"explain_next": {"impact": k}}, True)))
        for k in (0.2, 0.6):
            rows.append((f"bite_size K={k}", condition({"bite_size": {"impact": k}}, True)))
    head = None
    for label, cfg in rows:
        r = run(cfg, args.seeds)
        if head is None:
            head = [k for k in r if k not in ("fake_share", "transparent_share", "asked")]
            print(" | ".join(["condition", *head, "fake share", "transparent share", "asked/run"]))
        print(" | ".join([label, *(f"{r[k]:.3f}" for k in head), f"{r['fake_share']:.2f}",
                          f"{r['transparent_share']:.2f}", f"{r['asked']:.2f}"]), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
