"""Camera frame → question visible on the participant's tablet, in headless Chromium.

A feeding run through the fake camera (``configs/feeding_camera.yaml``'s perception, the
``always_query`` policy, ``--steps`` steps) answered on the tablet at tablet size: for every
question, the time from the frame's stamp (when the fake camera drew it) to the question's
title being on the page (Playwright waits for it; the clock is this process's ``time.time()``).
It includes the segmentation, the crop, the 16 estimator passes and the decision. Prints the
median and the maximum, and the machine's load.

Run from the repository root: ``.venv/bin/python benchmarks/bench_camera_tablet.py --steps 6``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[1]
for _path in (_ROOT, _ROOT / "tests" / "viz"):
    if str(_path) not in sys.path:
        sys.path.insert(0, str(_path))

from ui_harness import SessionRun, browser, tablet_page, wait_for  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=6)
    args = parser.parse_args()

    from empc_core.config import parse_run_config
    from empc_core.observers import JsonlLog, JsonlLogOptions
    from empc_core.runner import build_session

    folder = Path(tempfile.mkdtemp(prefix="bench_camera_tablet_"))
    log = folder / "run.jsonl"
    cfg = parse_run_config({
        "domain": {"name": "feeding", "options": {"model": "embodied", "plate": "thanksgiving"}},
        "policy": {"name": "always_query"},
        "responder": {"name": "tablet", "options": {"port": 0, "on_timeout": "proceed", "timeout_s": 300}},
        "perception": {"camera": {"name": "fake"},
                       "skill_estimator": {"name": "example", "options": {"across": ["skewer", "twirl"]}}},
        "task": {"steps": args.steps, "max_retries": 0}, "user": {"g_des": 0.9}, "seed": 3,
        "safety": {"require_stop_device": False},
    })
    session = build_session(cfg, extra_observers=[JsonlLog(JsonlLogOptions(path=log))])
    stamps = []
    original = session.domain.query_request

    def spy(query, attempt):
        stamps.append(attempt.observation.crop.frame.stamp)
        return original(query, attempt)

    session.domain.query_request = spy
    run = SessionRun(session, log)
    load = os.getloadavg()[0]
    latencies = []
    with browser() as chromium:
        try:
            page = tablet_page(chromium, run.url, "tablet", shows="Waiting for the robot to start")
            run.start()
            for n in range(1, args.steps + 1):
                page.get_by_text(f"Question {n} ·").first.wait_for(timeout=120_000)
                seen = time.time()
                latencies.append(seen - stamps[n - 1])
                question = run.tablet.current
                page.wait_for_timeout(1100)  # the input lock
                request = question.request
                if request.fields.get("points"):
                    box = page.locator("#q-picture").bounding_box()
                    for u, v in request.truth["points"]:
                        page.touchscreen.tap(box["x"] + box["width"] * u / 160, box["y"] + box["height"] * v / 160)
                    if request.fields.get("angle"):
                        page.get_by_role("button", name="Up and down").first.tap()
                    page.get_by_role("button", name="Send my drawing").tap()
                else:
                    page.get_by_role("button", name=request.options[0]).first.tap()
                wait_for(lambda: run.tablet.current is not question, timeout=60, what="the answer")
            wait_for(lambda: run.events("session_end"), timeout=120, what="the run's end")
        finally:
            run.close()
    print(f"{len(latencies)} questions, load {load:.1f} -> {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"camera frame -> question visible on the tablet: median {statistics.median(latencies) * 1e3:.0f} ms, "
          f"max {max(latencies) * 1e3:.0f} ms")


if __name__ == "__main__":
    main()
