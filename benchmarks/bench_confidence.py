"""How well the embodied feeding model's confidence predicts an attempt's outcome.

Runs ``--attempts`` seeded autonomous attempts (no user help), split evenly over the plates
(``--plates``, default both presets), each step of a plate's plan a fresh first attempt, and
reports:

* the observed TPR = P(C = 1 | the attempt succeeded) and FPR = P(C = 1 | the attempt failed),
  overall and per skill (the abstract model assumes TPR 0.9, FPR 0.1);
* the autonomous success rate per skill, per plate and per food;
* for comparison, the success rate of the same attempts when a simulated user draws the action
  (``--point-noise-px``, ``--angle-noise-rad``: the defaults are those of configs/feeding.yaml).

Run from the repository root: ``python benchmarks/bench_confidence.py [--json]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

_ROOT = Path(__file__).resolve().parents[1]
for _path in (_ROOT, _ROOT / "plugins" / "feeding"):
    if str(_path) not in sys.path:  # runnable from a checkout without installing
        sys.path.insert(0, str(_path))

from empc_core.domain import DomainContext  # noqa: E402
from empc_core.responders import SimulatedUser, SimulatedUserOptions  # noqa: E402
from empc_feeding.domain import FeedingOptions  # noqa: E402
from empc_feeding.embodied import EmbodiedFeedingDomain  # noqa: E402

PLATES = ("thanksgiving", "fruit_salad")


def _rates(records: list[dict]) -> dict:
    """TPR, FPR, P(C = 1) and success rate of ``records`` (NaN where undefined)."""
    conf = np.array([r["confidence"] for r in records], dtype=bool)
    ok = np.array([r["success"] for r in records], dtype=bool)
    assisted = np.array([r["assisted_success"] for r in records], dtype=bool)
    return {
        "attempts": int(len(records)),
        "success": float(ok.mean()) if len(ok) else float("nan"),
        "assisted_success": float(assisted.mean()) if len(ok) else float("nan"),
        "confident": float(conf.mean()) if len(ok) else float("nan"),
        "tpr": float(conf[ok].mean()) if ok.any() else float("nan"),
        "fpr": float(conf[~ok].mean()) if (~ok).any() else float("nan"),
    }


def run(attempts: int, seed: int, plates: tuple[str, ...], point_noise_px: float, angle_noise_rad: float) -> dict:
    user = SimulatedUser(SimulatedUserOptions(point_noise_px=point_noise_px, angle_noise_rad=angle_noise_rad, seed=seed))
    records: list[dict] = []
    start = time.perf_counter()
    for p, plate in enumerate(plates):
        steps = attempts // len(plates) + (p < attempts % len(plates))
        domain = EmbodiedFeedingDomain(FeedingOptions.model_validate({"model": "embodied", "plate": plate}),
                                       DomainContext(steps=steps))
        draw = domain.queries.get("draw_points")
        for step in domain.task_plan(np.random.default_rng([seed, p])):
            rng = np.random.default_rng([seed, p, step.index])
            attempt = domain.prepare_attempt(step, 0, rng)
            confidence = domain.confidence_model.confidence(attempt, rng)
            result = domain.execute(attempt, None, rng)
            answer = user.ask(domain.query_request(draw, attempt))
            assisted = domain.execute(attempt, answer, rng)
            records.append({"plate": plate, "skill": step.skill, "food": step.info["food"],
                            "confidence": confidence == 1.0, "success": result.success,
                            "assisted_success": assisted.success})
    elapsed = time.perf_counter() - start
    groups: dict[str, dict[str, list]] = {"skill": defaultdict(list), "plate": defaultdict(list), "food": defaultdict(list)}
    for r in records:
        for key, by in groups.items():
            by[r[key]].append(r)
    return {
        "seed": seed, "plates": list(plates), "point_noise_px": point_noise_px, "angle_noise_rad": angle_noise_rad,
        "ms_per_attempt": 1e3 * elapsed / max(1, 2 * len(records)),
        "overall": _rates(records),
        **{key: {name: _rates(rs) for name, rs in sorted(by.items())} for key, by in groups.items()},
    }


def _print(figures: dict) -> None:
    o = figures["overall"]
    print(f"{o['attempts']} autonomous attempts on {', '.join(figures['plates'])} (seed {figures['seed']}), "
          f"{figures['ms_per_attempt']:.1f} ms per executed attempt")
    print(f"overall: TPR = P(C=1 | success) = {o['tpr']:.3f}, FPR = P(C=1 | failure) = {o['fpr']:.3f}, "
          f"P(C=1) = {o['confident']:.3f}, success = {o['success']:.3f}")
    print(f"drawn by a simulated user ({figures['point_noise_px']} px, {figures['angle_noise_rad']} rad noise): "
          f"success = {o['assisted_success']:.3f}")
    for key in ("skill", "plate", "food"):
        print(f"\n{'by ' + key:<16} {'n':>5} {'success':>8} {'drawn':>7} {'P(C=1)':>7} {'TPR':>6} {'FPR':>6}")
        for name, r in figures[key].items():
            print(f"{name:<16} {r['attempts']:>5} {r['success']:>8.3f} {r['assisted_success']:>7.3f} "
                  f"{r['confident']:>7.3f} {r['tpr']:>6.3f} {r['fpr']:>6.3f}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--attempts", type=int, default=2000, help="autonomous attempts over all plates")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--plates", nargs="+", default=list(PLATES), help="plate presets")
    parser.add_argument("--point-noise-px", type=float, default=4.0, help="simulated user's point noise [px]")
    parser.add_argument("--angle-noise-rad", type=float, default=0.1, help="simulated user's angle noise [rad]")
    parser.add_argument("--json", action="store_true", help="also print the figures as one JSON line")
    args = parser.parse_args(argv)
    figures = run(args.attempts, args.seed, tuple(args.plates), args.point_noise_px, args.angle_noise_rad)
    _print(figures)
    if args.json:
        print(json.dumps(figures))
    return 0


if __name__ == "__main__":
    sys.exit(main())
