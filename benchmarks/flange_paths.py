"""The flange path [m] of every goal segment of a simulated embodied feeding run, longest first:
what the ``ros2`` driver's ``max_flange_path_m`` (default 1.0 m) must allow.

Run from the repository root: ``python benchmarks/flange_paths.py [--steps N] [--config RUN.yaml]``
(``--config``: that run config's domain options, e.g. its ``execution`` home pose; its driver and
perception are not used, the estimate is the simulated one).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[1]
if str(_ROOT) not in sys.path:  # runnable from a checkout without installing
    sys.path.insert(0, str(_ROOT))

from empc_core.config import parse_run_config  # noqa: E402
from empc_core.drivers import SimulatedDriver  # noqa: E402
from empc_core.drivers.joints import flange_path_length  # noqa: E402
from empc_core.plugins import load_robot  # noqa: E402
from empc_core.runner import build_session  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=12)
    parser.add_argument("--config", type=Path, default=None, help="take the domain's options from this run config")
    args = parser.parse_args()
    chain = load_robot("kinova_gen3")
    lengths: list[tuple[float, str, str]] = []

    class Recording(SimulatedDriver):
        def execute(self, motion):
            for phase, trajectory in motion.segments:
                lengths.append((flange_path_length(chain, trajectory.positions), motion.skill, phase))
            return super().execute(motion)

    domain = {"name": "feeding", "options": {"model": "embodied", "plate": "thanksgiving"}}
    if args.config is not None:
        import yaml

        domain = yaml.safe_load(args.config.read_text())["domain"]
    cfg = parse_run_config({"domain": domain,
                            "user": {"g_des": 0.5, "tau_w": 0.5, "impacts": {"draw_points": 1.0, "shape_mcq": 0.5}},
                            "task": {"steps": args.steps}, "seed": 1})
    session = build_session(cfg, "<flange_paths>")
    session.driver = Recording()
    session.run()
    lengths.sort(reverse=True)
    print(f"{len(lengths)} segments in a {args.steps}-step feeding run; the longest flange paths:")
    for length, skill, phase in lengths[:5]:
        print(f"  {length:.3f} m  {skill} {phase}")


if __name__ == "__main__":
    main()
