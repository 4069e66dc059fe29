"""What perception costs per decision: a camera frame to the question's picture, and the skill
estimator's passes.

For each item of the plate, on the fake camera (640×480, the plate 0.35 m below, drawn in
process): the time from asking for a frame to the question's crop and candidate spots being
ready (frame, segmentation, the item's segment, its crop, the spots), and the time of the
estimate (``--passes`` passes of the example estimator, their mean and variance, the mean back
into 3-D). Prints the median and the maximum of each over ``--repeat`` rounds. The tablet's own
delivery (WebSocket, the browser drawing the picture) is not included: benchmarks/bench_ui.py
measures that part.

Run from the repository root (the machine's load changes the figures; compare within one run)::

    .venv/bin/python benchmarks/bench_perception.py --repeat 3 --passes 16
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--passes", type=int, default=16)
    parser.add_argument("--plate", default="thanksgiving")
    parser.add_argument("--iou", action="store_true", help="also the classical segmenter's IoU with the fake "
                                                           "camera's true masks, every plate preset, two views")
    args = parser.parse_args()
    if args.iou:
        iou()

    from empc_core.perception import ClassicalSegmenter, ExampleEstimator, ExampleEstimatorOptions, FakeCamera
    from empc_feeding.camera_scene import overhead_pose, plate_scene
    from empc_feeding.camera_view import CameraPerception, CameraViewOptions
    from empc_feeding.candidates import mask_candidates
    from empc_feeding.plugin import _feeding

    o = _feeding.Options.model_validate({"model": "embodied", "plate": args.plate})
    camera = FakeCamera(plate_scene(o.plate, o.food_types, o.render, o.geometry), lambda: overhead_pose(o.plate))
    view = CameraPerception(camera, ClassicalSegmenter(), ExampleEstimator(ExampleEstimatorOptions(
        across=("skewer", "twirl"))), o.plate, CameraViewOptions(passes=args.passes))
    rng = np.random.default_rng(0)
    to_question, estimating, rendering = [], [], []
    load = os.getloadavg()[0]
    for _ in range(args.repeat):
        for item in o.plate.items:
            start = time.perf_counter()
            frame = view.frame()
            drawn = time.perf_counter()
            crop = view.view(item, frame)
            mask_candidates(crop.mask, o.render.crop_px / 6, at_least=2 if item.skill == "scoop" else 1)
            ready = time.perf_counter()
            view.estimate(crop, item.skill, item.skill, rng)
            done = time.perf_counter()
            rendering.append(drawn - start)
            to_question.append(ready - start)
            estimating.append(done - ready)
    n = len(to_question)
    print(f"plate {args.plate}, {len(o.plate.items)} items x {args.repeat} rounds = {n} decisions, "
          f"load {load:.1f} -> {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    for label, values in (("frame -> question's crop and spots", to_question),
                          ("  of which the fake camera's drawing", rendering),
                          (f"{args.passes} example-estimator passes + 3-D", estimating)):
        print(f"{label:40s} median {statistics.median(values) * 1e3:8.1f} ms   max {max(values) * 1e3:8.1f} ms")


def iou() -> None:
    """The smallest IoU of the classical segmenter's best mask with each item's true mask."""
    from empc_core.perception import ClassicalSegmenter, FakeCamera, mask_iou
    from empc_feeding.camera_scene import overhead_pose, plate_scene
    from empc_feeding.plates import plates_file
    from empc_feeding.plugin import _feeding

    for plate in sorted(plates_file()["plates"]):
        o = _feeding.Options.model_validate({"model": "embodied", "plate": plate})
        for offset in ((0.0, 0.0), (-0.1, -0.05)):
            camera = FakeCamera(plate_scene(o.plate, o.food_types, o.render, o.geometry),
                                lambda: overhead_pose(o.plate, 0.35, offset))
            shot = camera.capture()
            segments = ClassicalSegmenter().segment(shot.frame)
            worst = min(max((mask_iou(s.mask, shot.mask(i.name)) for s in segments), default=0.0)
                        for i in o.plate.items)
            print(f"IoU {plate:14s} camera offset {offset}: {len(segments)} segments for {len(o.plate.items)} "
                  f"items, smallest best IoU {worst:.3f}")


if __name__ == "__main__":
    main()
