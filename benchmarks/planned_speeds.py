"""How close the planned arm motions come to the joints' velocity limits: the largest speed
between two consecutive trajectory samples over the limit (|Δq| / Δt / v_max), over every
motion of ``empc run CONFIG`` for seeds 0 .. N − 1 on the simulated arm (the Gen3's limits,
``empc_core/robots/kinova_gen3.py``, the arm of every bundled embodied domain). The ``ros2`` driver
refuses a goal above ``max_speed_factor`` (1.1) times a limit; this says how far from it the
planner stays.

Run from the repository root::

    .venv/bin/python benchmarks/planned_speeds.py configs/feeding.yaml configs/assembly.yaml configs/hair_grooming.yaml [--seeds 5]
"""

from __future__ import annotations

import argparse

import numpy as np

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    from empc_core.config import load_run_config
    from empc_core.drivers import simulated
    from empc_core.plugins import load_robot
    from empc_core.runner import build_session

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("configs", nargs="+", help="run configs (the simulated arm)")
    parser.add_argument("--seeds", type=int, default=5, help="seeds 0 .. N - 1 of each config")
    args = parser.parse_args(argv)
    worst: dict[str, tuple[float, str]] = {}
    execute = simulated.SimulatedDriver.execute
    limits = np.asarray(load_robot("kinova_gen3").velocity_limits)

    def measured(self, motion):
        for phase, trajectory in motion.segments:
            if trajectory.times.size < 2 or limits.size != trajectory.positions.shape[1]:
                continue
            ratio = float(np.max(np.abs(np.diff(trajectory.positions, axis=0))
                                 / np.diff(trajectory.times)[:, None] / limits))
            if ratio > worst.get(current, (0.0, ""))[0]:
                worst[current] = (ratio, f"{motion.skill} {phase}")
        return execute(self, motion)

    simulated.SimulatedDriver.execute = measured
    try:
        for current in args.configs:
            cfg = load_run_config(current)
            for seed in range(args.seeds):
                build_session(cfg, current).run(seed=seed)
            ratio, where = worst.get(current, (0.0, "no arm motion"))
            print(f"{current}: the fastest planned step is {ratio:.4f} of a joint's velocity limit ({where})")
    finally:
        simulated.SimulatedDriver.execute = execute
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
