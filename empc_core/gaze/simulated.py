"""Synthetic head poses of a simulated participant (``empc study run --simulated N`` with
``gaze:`` in the study file): a test harness for the gaze analysis and its χ² test, not a claim
about people.

Assumption (stated in docs/study.md): the simulated person's gaze at a frame depends only on
whether their *true* engagement (eq. 1 replayed with their true ``K(q)``,
:func:`empc_core.study.simulated.experience_from_events`) is within the threshold of their
true ``g_des`` at that step: then each frame's target is drawn from ``close`` (default: the
paper's close-to-g_des rates), else from ``deviated``. A target frame's yaw and pitch are the
target's direction plus N(0, ``spread_deg``); a "no hit" frame's are drawn uniformly over
yaw ∈ [−90, 90], pitch ∈ [−60, 30] outside every target's calibrated radius; roll is
N(0, ``spread_deg``). ``frames_per_step`` frames are spread evenly over each step's time span
on the log's clock (none on a step logged within one millisecond); ``no_face`` of them have
no face.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from .analysis import step_spans
from .targets import Calibration, angle_between, calibrate, direction

__all__ = ["simulated_calibration_samples", "simulated_calibration", "simulated_frames"]


def simulated_calibration_samples(settings: Any, rng: np.random.Generator, fps: float | None = None
                                  ) -> dict[str, list[tuple[float, float]]]:
    """(yaw, pitch) frames of looking at each target for ``calibration_seconds``."""
    sim = settings.simulated
    n = max(5, int(round(settings.calibration_seconds * (fps or settings.fps))))
    out = {}
    for name in settings.targets:
        yaw, pitch = sim.directions[name]
        out[name] = [(float(yaw + rng.normal(0, sim.spread_deg)), float(pitch + rng.normal(0, sim.spread_deg)))
                     for _ in range(n)]
    return out


def simulated_calibration(settings: Any, rng: np.random.Generator) -> tuple[Calibration, dict]:
    samples = simulated_calibration_samples(settings, rng)
    return calibrate(samples, meta={"source": "simulated"}), samples


def _outside(calibration: Calibration, rng: np.random.Generator) -> tuple[float, float]:
    centres = np.stack([direction(t.yaw, t.pitch) for t in calibration.targets])
    radii = np.array([t.radius_deg for t in calibration.targets])
    for _ in range(1000):
        yaw, pitch = float(rng.uniform(-90, 90)), float(rng.uniform(-60, 30))
        if np.all(angle_between(direction(yaw, pitch)[None, :], centres) > radii):
            return yaw, pitch
    raise ValueError("the calibrated targets cover every direction; no 'no hit' direction is left")


def simulated_frames(events: Sequence[dict[str, Any]], true_deviation: np.ndarray, settings: Any,
                     calibration: Calibration, rng: np.random.Generator) -> list[list[Any]]:
    """Per-frame rows (:data:`.frames.FRAME_FIELDS`) for one run's log ``events``;
    ``true_deviation`` (shape (T,)): the person's true ``|g_t − g_des|`` per step, in order."""
    sim = settings.simulated
    rows: list[list[Any]] = []
    spans = step_spans(events)
    names = list(sim.close)
    for i, span in enumerate(spans):
        if span.end - span.start < 1e-3:  # a step logged within one millisecond has no time for frames
            continue
        deviated = bool(true_deviation[min(i, len(true_deviation) - 1)] > settings.threshold + 1e-12)
        shares = sim.deviated if deviated else sim.close
        p = np.array([shares[n] for n in names])
        n = sim.frames_per_step
        times = span.start + (np.arange(n) + 0.5) * (span.end - span.start) / n
        for t in times:
            if rng.random() < sim.no_face:
                rows.append([float(t), 0, np.nan, np.nan, np.nan, np.nan])
                continue
            target = names[int(rng.choice(len(names), p=p))]
            if target == "no_hit":
                yaw, pitch = _outside(calibration, rng)
            else:
                y0, p0 = sim.directions[target]
                yaw, pitch = y0 + rng.normal(0, sim.spread_deg), p0 + rng.normal(0, sim.spread_deg)
            rows.append([float(t), 1, float(pitch), float(yaw), float(rng.normal(0, sim.spread_deg)), 0.0])
    return rows
