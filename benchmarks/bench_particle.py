"""The particle filter's update time: the median over many updates, with N particles.

One update is what the session does per answered query: weigh every particle by the answer's
response time and correctness at the engagement it met, resample when the effective sample size
is low, and apply eq. 1's impulse (``ParticleEstimator.observe_answer``); a self-report's update
(``observe_report``) and the estimate the session logs at every step's end
(``estimate``: mean, sd and the 90 % interval) and the model E-MPC plans with at every decision
(``planning``: the weighted medians by default) are timed too.

Run from the repository root: ``.venv/bin/python benchmarks/bench_particle.py [--particles 1000]
[--updates 5000] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

_ROOT = Path(__file__).resolve().parents[1]
if str(_ROOT) not in sys.path:  # runnable from a checkout without installing
    sys.path.insert(0, str(_ROOT))

from empc_core.domain import QuerySet, InteractionType  # noqa: E402
from empc_core.estimators import AnswerSignal, EstimatorContext, ParticleEstimator, ParticleOptions  # noqa: E402
from empc_core.models import EngagementParams  # noqa: E402


def _median_us(fn, calls: int) -> float:
    times = np.empty(calls)
    for i in range(calls):
        t0 = time.perf_counter()
        fn(i)
        times[i] = time.perf_counter() - t0
    return float(np.median(times) * 1e6)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--particles", type=int, default=1000)
    parser.add_argument("--updates", type=int, default=5000)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    hard = InteractionType("draw_points", 2, 2, 1.0, frozenset({"skewer"}), "points")
    easy = InteractionType("shape_mcq", 1, 1, 0.5, frozenset(), "choice")
    ctx = EstimatorContext(EngagementParams(1 / 60, 30.0, 0.1), QuerySet([hard, easy]), seed=0)
    pf = ParticleEstimator(ParticleOptions(particles=args.particles), ctx)
    rng = np.random.default_rng(0)
    signals = [AnswerSignal(i + 1, hard if i % 2 else easy, True, float(rng.lognormal(1.5, 0.5)), bool(rng.random() < 0.8),
                            None if i % 2 else 4, not i % 2) for i in range(args.updates)]
    rows = {
        "particles": args.particles,
        "updates": args.updates,
        "observe_answer_median_us": _median_us(lambda i: pf.observe_answer(signals[i]), args.updates),
        "observe_report_median_us": _median_us(lambda i: pf.observe_report(pf.t_k + i % 3, 0.5), args.updates),
        "estimate_median_us": _median_us(lambda i: pf.estimate(pf.t_k + i % 3), args.updates),
        "planning_median_us": _median_us(lambda i: pf.planning(), args.updates),
        "python": sys.version.split()[0],
    }
    if args.json:
        print(json.dumps(rows))
    else:
        for key, value in rows.items():
            print(f"{key:<28} {value:.1f}" if isinstance(value, float) else f"{key:<28} {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
