"""Head pose speed on this machine: the live path (frames per second of MediaPipe's face mesh
plus solvePnP on 640 x 480 camera-sized frames; the study needs at least 10) and the analysis
time for one hour of video (estimation of every frame at the camera's rate, then the tables).

Frames are scikit-image's astronaut turned by known angles (empc_core.gaze.render), scaled to
640 x 480; the warps are made before the clock starts. The machine may be shared: the figures
are of one run, with its load.

    .venv/bin/python benchmarks/bench_gaze.py [--frames 300] [--fps 15]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=300, help="frames to time (default 300)")
    ap.add_argument("--fps", type=float, default=15.0, help="the camera's rate for the one-hour figure (default 15)")
    args = ap.parse_args()
    import cv2
    from skimage.data import astronaut

    from empc_core.gaze.analysis import chi2_test, head_pose_table, hit_table, label_frames, StepSpan
    from empc_core.gaze.frames import Frames
    from empc_core.gaze.landmarks import FaceLandmarker
    from empc_core.gaze.render import turn_face
    from empc_core.gaze.targets import calibrate

    img = astronaut()
    with FaceLandmarker(video=False) as lm:
        pts = lm.landmarks(img)
    centre = (float(pts[:, 0].mean()), float(pts[:, 1].mean()))
    turns = [turn_face(img, centre, (55.0, 85.0, 120.0), yaw=y, pitch=p) for y in (-20, 0, 20) for p in (-10, 0, 10)]
    frames = [cv2.resize(np.pad(f, ((0, 0), (64, 64), (0, 0)), mode="edge"), (640, 480)) for f in turns]
    n = args.frames
    with FaceLandmarker(video=True) as lm:
        lm.pose(frames[0])  # load the models before timing
        started = time.perf_counter()
        faces = 0
        for i in range(n):
            faces += lm.pose(frames[i % len(frames)]) is not None
        elapsed = time.perf_counter() - started
    fps = n / elapsed
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} (shared: other work runs beside)")
    print(f"live head pose, 640x480: {n} frames in {elapsed:.2f} s = {fps:.1f} frames/s "
          f"({1000 / fps:.1f} ms a frame; a face in {faces} of {n}); the study needs >= 10 frames/s: "
          + ("kept" if fps >= 10 else "NOT kept"))
    hour = int(3600 * args.fps)
    estimate_s = hour / fps
    rng = np.random.default_rng(0)
    t = np.sort(rng.uniform(0, 3600, hour))
    yaw, pitch = rng.normal(0, 30, hour), rng.normal(-20, 15, hour)
    rows = np.column_stack([t, np.ones(hour), pitch, yaw, rng.normal(0, 5, hour), np.zeros(hour)])
    spans = [StepSpan(k, 30.0 * k, 30.0 * (k + 1), float(rng.uniform()), 0.6, (), True) for k in range(120)]
    cal = calibrate({"robot": [(-40 + a, -30 + b) for a, b in rng.normal(0, 3, (60, 2))],
                     "plate": [(0 + a, -45 + b) for a, b in rng.normal(0, 3, (60, 2))],
                     "tablet": [(30 + a, -30 + b) for a, b in rng.normal(0, 3, (60, 2))]})
    started = time.perf_counter()
    f = Frames.from_rows(rows.tolist())
    labels = label_frames(f, spans, cal, 0.3)
    table = hit_table(labels["group"], labels["hit"])
    head_pose_table(labels["group"], f.pitch, f.yaw, f.roll)
    chi2_test(table)
    tables_s = time.perf_counter() - started
    print(f"one hour of video at {args.fps:g} frames/s ({hour} frames): head pose {estimate_s / 60:.1f} min at the "
          f"rate above ({estimate_s / 3600:.2f} x real time), then the tables {tables_s:.2f} s")


if __name__ == "__main__":
    main()
