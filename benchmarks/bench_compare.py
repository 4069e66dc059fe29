"""How long ``empc compare CONFIG --rollouts N`` takes, before and after a change, and whether it
writes the same bytes.

Runs the command (default executor: one worker process, as a user runs it) for the working tree
and, with ``--before COMMIT``, for that commit, alternating (``--repeat K``: K runs of each); prints
per run the wall and CPU time, the peak memory and the load average, then the fastest of each
code, the cost per rollout (the comparison's 51 conditions × N rollouts) and the ratio; and
compares ``compare.csv`` of the first run of each code byte for byte (``compare.md`` and
``MANIFEST.json`` hold the run's duration, so they differ by nature). See ``before_after.py``.

Run from the repository root::

    .venv/bin/python benchmarks/bench_compare.py configs/assembly.yaml --rollouts 10 --before 85f8c29
"""

from __future__ import annotations

import argparse
import sys

from before_after import ROOT, before_after

#: Conditions of ``empc compare`` with the paper's study file: 17 method variants × 3 personas.
CONDITIONS = 51


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", help="run config, relative to the repository root")
    parser.add_argument("--rollouts", type=int, default=10)
    parser.add_argument("--before", help="a commit to time first (default: the working tree alone)")
    parser.add_argument("--after", help="a commit to time instead of the working tree")
    parser.add_argument("--repeat", type=int, default=1, help="runs of each code, interleaved; the fastest is kept")
    parser.add_argument("--executor", default="process")
    parser.add_argument("--transparent", action="store_true", help="time compare --transparent (no per-rollout figure)")
    args = parser.parse_args(argv)
    config = str((ROOT / args.config).resolve())

    def command(out) -> list[str]:
        return ["compare", config, *(["--transparent"] if args.transparent else []), "--out", str(out),
                "--rollouts", str(args.rollouts), "--no-progress", "--executor", args.executor]

    return before_after(f"compare {args.config}{' --transparent' if args.transparent else ''} --rollouts "
                        f"{args.rollouts} --executor {args.executor}", command, args.before, args.repeat,
                        per=None if args.transparent else (CONDITIONS * args.rollouts, "rollout"), after=args.after)


if __name__ == "__main__":
    sys.exit(main())
