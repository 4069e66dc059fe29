"""Kinematics timings on the Kinova Gen3 model.

Measures, in one process:

* batched forward kinematics of ``--poses`` random configurations (median over ``--repeats``),
* the same poses through roboticstoolbox-python's vectorised ``ETS.eval`` when that package is
  importable (built from the same joint table, so both compute the same transforms), and the
  ratio of the two,
* inverse kinematics from the home pose to ``--ik-targets`` random reachable targets (from
  joint values inside 90 % of the limits): median time per solve and success rate at 1 mm /
  0.01 rad.

Run from the repository root: ``python benchmarks/bench_kinematics.py [--json]``.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

_ROOT = Path(__file__).resolve().parents[1]
for _path in (_ROOT, _ROOT / "plugins" / "feeding"):
    if str(_path) not in sys.path:  # runnable from a checkout without installing
        sys.path.insert(0, str(_path))

from empc_core.robots.chain import KinematicChain, rpy_to_matrix  # noqa: E402
from empc_core.robots.kinova_gen3 import HOME, kinova_gen3  # noqa: E402


def _median_ms(fn, repeats: int) -> float:
    fn()  # warm caches and lazy initialisation
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


def _rtb_ets(chain: KinematicChain):
    """The chain as a roboticstoolbox ETS (constant SE3 origins and Rz joints), or None if the
    package is not importable."""
    try:
        from roboticstoolbox import ET, ETS
    except ImportError:
        return None
    elements = []
    for joint in chain.joints:
        origin = np.eye(4)
        origin[:3, :3] = rpy_to_matrix(joint.origin_rpy)
        origin[:3, 3] = joint.origin_xyz
        elements.append(ET.SE3(origin))
        if joint.movable:
            if joint.axis != (0.0, 0.0, 1.0):
                raise ValueError(f"joint {joint.name!r}: only z axes are mapped to roboticstoolbox")
            elements.append(ET.Rz())
    return ETS(elements)


def run(poses: int, repeats: int, ik_targets: int, seed: int) -> dict:
    chain = kinova_gen3()
    rng = np.random.default_rng(seed)
    low = np.where(np.isfinite(chain.lower), chain.lower, -math.pi)
    high = np.where(np.isfinite(chain.upper), chain.upper, math.pi)
    q = rng.uniform(low, high, (poses, chain.dof))

    figures: dict = {"poses": poses, "repeats": repeats}
    figures["fk_batch_ms"] = _median_ms(lambda: chain.fk(q), repeats)
    ets = _rtb_ets(chain)
    if ets is None:
        figures["rtb"] = "skipped: roboticstoolbox not importable"
    else:
        import roboticstoolbox

        figures["rtb"] = f"roboticstoolbox-python {roboticstoolbox.__version__}"
        figures["rtb_eval_ms"] = _median_ms(lambda: ets.eval(q), repeats)
        figures["fk_over_rtb"] = figures["fk_batch_ms"] / figures["rtb_eval_ms"]
        figures["rtb_max_abs_diff"] = float(np.max(np.abs(ets.eval(q) - chain.fk(q))))

    targets = chain.fk(rng.uniform(0.9 * low, 0.9 * high, (ik_targets, chain.dof)))
    times, solved, iterations = [], 0, []
    for target in targets:
        start = time.perf_counter()
        result = chain.ik(target, q0=HOME)
        times.append(time.perf_counter() - start)
        solved += result.success
        iterations.append(result.iterations)
    figures["ik_targets"] = ik_targets
    figures["ik_median_ms"] = 1e3 * statistics.median(times)
    figures["ik_p90_ms"] = 1e3 * float(np.percentile(times, 90))
    figures["ik_max_ms"] = 1e3 * max(times)
    figures["ik_success_rate"] = solved / ik_targets
    figures["ik_median_iterations"] = statistics.median(iterations)
    return figures


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=10_000, help="batch size for forward kinematics")
    parser.add_argument("--repeats", type=int, default=15, help="timed repetitions (median reported)")
    parser.add_argument("--ik-targets", type=int, default=200, help="random IK targets")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true", help="also print the figures as one JSON line")
    args = parser.parse_args(argv)
    f = run(args.poses, args.repeats, args.ik_targets, args.seed)

    print(f"batched FK, {f['poses']} poses: {f['fk_batch_ms']:.2f} ms (median of {f['repeats']})")
    if "rtb_eval_ms" in f:
        print(f"{f['rtb']} ETS.eval, same poses: {f['rtb_eval_ms']:.2f} ms")
        print(f"  ratio ours/rtb: {f['fk_over_rtb']:.2f} (max |ΔT| {f['rtb_max_abs_diff']:.1e})")
    else:
        print(f"roboticstoolbox comparison {f['rtb']}")
    print(
        f"IK from home, {f['ik_targets']} targets: median {f['ik_median_ms']:.3f} ms, "
        f"p90 {f['ik_p90_ms']:.3f} ms, max {f['ik_max_ms']:.2f} ms, "
        f"success {100 * f['ik_success_rate']:.1f} %, median {f['ik_median_iterations']} iterations"
    )
    if args.json:
        print(json.dumps(f))


if __name__ == "__main__":
    main()
