"""Head-pose error on frames of a real face turned by known angles (docs/study.md, Gaze).

scikit-image's astronaut photograph, its face mapped onto an ellipsoid and turned
(empc_core.gaze.render), run through MediaPipe's face mesh and solvePnP; the frontal
photograph's own estimate is the zero. Prints, per known turn, the estimated angle and the other
angle's drift, and the mean and largest errors.

    .venv/bin/python benchmarks/gaze_accuracy.py
"""

from __future__ import annotations

import argparse

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--axes", type=float, nargs=3, default=(55.0, 85.0, 120.0),
                    help="the ellipsoid's semi-axes in pixels: across, down, deep (default 55 85 120)")
    args = ap.parse_args()
    from skimage.data import astronaut

    from empc_core.gaze.landmarks import FaceLandmarker
    from empc_core.gaze.render import turn_face

    img = astronaut()
    with FaceLandmarker(video=False) as lm:
        points = lm.landmarks(img)
        centre = (float(points[:, 0].mean()), float(points[:, 1].mean()))
        base = lm.pose(img)
        print(f"frontal photograph: pitch {base.pitch:.1f}, yaw {base.yaw:.1f}, roll {base.roll:.1f} deg (the zero)")
        errors: dict[str, list[float]] = {"yaw": [], "pitch": []}
        drift: dict[str, list[float]] = {"yaw": [], "pitch": []}
        print("turn        estimate  error  other angle's drift")
        for kind, values in (("yaw", (-30, -20, -10, 10, 20, 30)), ("pitch", (-20, -10, 10, 20))):
            for v in values:
                pose = lm.pose(turn_face(img, centre, tuple(args.axes), **{kind: v}))
                if pose is None:
                    print(f"{kind} {v:+4d}: no face found")
                    continue
                est = (pose.yaw - base.yaw) if kind == "yaw" else (pose.pitch - base.pitch)
                other = (pose.pitch - base.pitch) if kind == "yaw" else (pose.yaw - base.yaw)
                errors[kind].append(abs(est - v))
                drift[kind].append(abs(other))
                print(f"{kind:5s} {v:+4d}   {est:+7.1f}  {est - v:+5.1f}  {other:+5.1f}")
    for kind in ("yaw", "pitch"):
        e, d = np.array(errors[kind]), np.array(drift[kind])
        print(f"{kind}: mean |error| {e.mean():.1f} deg, largest {e.max():.1f} deg; other angle drifts at most {d.max():.1f} deg")


if __name__ == "__main__":
    main()
