"""How much where the person looks changes the particle filter's estimate of g_t (docs/model.md,
"Where the person looks"): the simulated user shows, at every step's end, how many of its
camera frames were on a task target (Binomial, the observation model's p_on(g)); the filter
weighs by it (``observation.gaze``) or not. Printed per setting: the RMS error of the filter's
mean against the true g_t over every step of every run, with and without gaze, and the
difference.

configs/feeding_particle.yaml (E-MPC, a person whose true λ_g and K(q) differ from the
calibration) without its self-reports, so that the answers and the gaze are the only signals.

    .venv/bin/python benchmarks/gaze_signal_sweep.py [--seeds 10]
"""

from __future__ import annotations

import argparse
import copy
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def rms_error(data: dict, seeds: int) -> float:
    from empc_core.config import parse_run_config
    from empc_core.runner import build_session

    errors = []
    for seed in range(seeds):
        cfg = parse_run_config({**data, "seed": seed}, "gaze_signal_sweep")
        result = build_session(cfg, "gaze_signal_sweep").run(seed)
        est = np.array([e.mean for e in result.estimates])
        true = np.array([s.engagement for s in result.steps])
        errors.append((est - true) ** 2)
    return float(np.sqrt(np.mean(np.concatenate(errors))))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    args = ap.parse_args()
    from empc_core.config import read_yaml

    base = read_yaml(ROOT / "configs" / "feeding_particle.yaml")
    base["responder"]["options"]["signals"] = {"report_every": 0}
    settings = [("paper's rates (p_close 0.852, p_dev 0.818)", {}),
                ("paper's rates, 30 frames counted", {"gaze_frames_max": 30}),
                ("p_close 0.90, p_dev 0.70", {"gaze_on_close": 0.90, "gaze_on_deviated": 0.70}),
                ("p_close 0.95, p_dev 0.50", {"gaze_on_close": 0.95, "gaze_on_deviated": 0.50})]
    print(f"{args.seeds} runs each; RMS error of the filter's mean g_t against the true g_t over every step")
    print(f"{'setting':45s} {'without gaze':>13s} {'with gaze':>10s} {'change':>8s}")
    for label, extra in settings:
        gaze = {"gaze": True, **extra}
        data = copy.deepcopy(base)
        data["responder"]["options"]["signals"].update(gaze)  # the person shows it either way
        without = rms_error(data, args.seeds)
        data["estimator"] = {"name": "particle", "options": {"observation": {"report_every": 0, **gaze}}}
        with_gaze = rms_error(data, args.seeds)
        print(f"{label:45s} {without:13.4f} {with_gaze:10.4f} {with_gaze - without:+8.4f}")


if __name__ == "__main__":
    main()
