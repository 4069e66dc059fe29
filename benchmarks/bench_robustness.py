"""How long ``empc robustness --rollouts N`` takes and how much memory it holds at its peak,
before and after a change, and whether it writes the same bytes.

Runs the command (default executor: one worker process; the packaged config's three seed sets)
for the working tree and, with ``--before COMMIT``, for that commit, alternating (``--repeat K``);
prints per run the wall and CPU time, the peak resident memory of the command and its worker,
and the load average, then the fastest of each code and the ratio; and compares every CSV of the
first run of each code byte for byte (``report.md`` and ``MANIFEST.json`` hold the run's
duration). See ``before_after.py``.

Run from the repository root::

    .venv/bin/python benchmarks/bench_robustness.py --rollouts 30 --before 85f8c29
"""

from __future__ import annotations

import argparse
import sys

from before_after import before_after



def runs_per_rollout() -> int:
    """Session runs per rollout seed of the packaged config: factors × personas × (estimators ×
    sessions + baselines) × seed sets (8 × 2 × (3 × 5 + 3) × 3 = 864 today)."""
    from empc_core.experiments.robustness import load_robustness_config

    cfg = load_robustness_config()
    return len(cfg.factors) * len(cfg.g_des) * (len(cfg.estimators) * cfg.sessions + len(cfg.baselines)) * len(cfg.seeds)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rollouts", type=int, default=30)
    parser.add_argument("--before", help="a commit to time first (default: the working tree alone)")
    parser.add_argument("--after", help="a commit to time instead of the working tree")
    parser.add_argument("--repeat", type=int, default=1, help="runs of each code, interleaved; the fastest is kept")
    parser.add_argument("--executor", default="process")
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args(argv)

    def command(out) -> list[str]:
        return ["robustness", "--out", str(out), "--rollouts", str(args.rollouts), "--no-progress",
                "--executor", args.executor, "--workers", str(args.workers)]

    return before_after(f"robustness --rollouts {args.rollouts} --executor {args.executor}", command, args.before,
                        args.repeat, per=(runs_per_rollout() * args.rollouts, "session run"), after=args.after)


if __name__ == "__main__":
    sys.exit(main())
