"""How many arm motions an ``empc`` command plans, and how often the planned-motion memory
(:mod:`empc_core.robots.memo`) is emptied because it is full.

Wraps :func:`empc_core.robots.memo.remembered` (as the kinematic chain and the trajectory planner
call it) to count, per call with an exact key, whether the memory held it (a hit) or the motion
was planned (a miss), and each miss that found the memory full (an emptying); then runs the
command in this process. ``--size N`` sets the memory's size first (default: the module's).

Run from the repository root, with ``--executor serial`` so the work happens in this process::

    .venv/bin/python benchmarks/count_motion_plans.py compare configs/assembly.yaml --rollouts 30 --executor serial --no-progress --out out/count
"""

from __future__ import annotations

import collections
import sys
import time


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    import empc_core.robots.chain as chain
    import empc_core.robots.memo as memo
    import empc_core.robots.trajectory as trajectory
    from empc_core.cli import main as empc

    if argv[:1] == ["--size"]:
        memo.SIZE, argv = int(argv[1]), argv[2:]
    counts: collections.Counter = collections.Counter()
    real = memo.remembered

    def counting(owner, kind, key, compute):
        if key is None:
            counts["unkeyed"] += 1
        elif (kind, key) in memo._memory(owner):
            counts["hits"] += 1
        else:
            counts["plans"] += 1
            counts["emptyings"] += len(memo._memory(owner)) >= memo.SIZE
        return real(owner, kind, key, compute)

    chain.remembered = trajectory.remembered = counting
    started = time.perf_counter()
    code = empc(argv)
    print(f"motion plans: {counts['plans']}, memory hits: {counts['hits']}, emptyings: {counts['emptyings']} "
          f"(memory of {memo.SIZE}), not keyed: {counts['unkeyed']}; {time.perf_counter() - started:.1f} s",
          file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
