"""The tablet in chromium during a feeding run that looks through the fake camera: the drawing
question shows the camera's crop, and the point tapped on it reaches the arm as the right 3-D
contact point; the log names the frame each attempt used."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))  # ui_harness, beside this file

from ui_harness import SessionRun, chromium_available, read_log, tablet_page, unlocked, wait_for  # noqa: E402

pytest.importorskip("starlette")
pytest.importorskip("playwright")
pytest.importorskip("cv2")
pytestmark = [pytest.mark.browser, pytest.mark.skipif(
    not chromium_available(), reason="needs Debian's chromium at /usr/bin/chromium (apt-get install -y chromium)")]


def camera_session(log: Path):
    from empc_core.config import parse_run_config
    from empc_core.observers import JsonlLog, JsonlLogOptions
    from empc_core.runner import build_session

    cfg = parse_run_config({
        "domain": {"name": "feeding", "options": {"model": "embodied", "plate": "thanksgiving"}},
        "policy": {"name": "always_query"},
        # the arm plays 50 times faster than real time and the inputs do not lock (lock_ms 0): this
        # test is about what the question shows and where the tap goes, not the pace or the lock
        "driver": {"name": "simulated", "options": {"speed": 50}},
        "responder": {"name": "tablet", "options": {"port": 0, "on_timeout": "proceed", "timeout_s": 300,
                                                    "lock_ms": 0}},
        "perception": {"camera": {"name": "fake"},
                       "skill_estimator": {"name": "example", "options": {"across": ["skewer", "twirl"]}}},
        "task": {"steps": 2, "max_retries": 0}, "user": {"g_des": 0.9}, "seed": 3,
        "safety": {"require_stop_device": False},
    })
    return build_session(cfg, extra_observers=[JsonlLog(JsonlLogOptions(path=log))])


def test_the_drawing_question_shows_the_cameras_crop_and_the_tap_reaches_the_arm(chromium, tmp_path):
    run = SessionRun(camera_session(tmp_path / "run.jsonl"), tmp_path / "run.jsonl")
    domain = run.session.domain
    tapped = []
    try:
        page = tablet_page(chromium, run.url, "tablet", shows="Waiting for the robot to start")
        run.start()
        for _ in range(2):  # the two steps' questions
            wait_for(lambda: run.tablet.current is not None, timeout=60, what="a question")
            question = run.tablet.current
            request = question.request
            page.locator("#q-picture").wait_for()
            unlocked(page)  # the page's own sign that the question takes taps
            if request.fields.get("points"):
                assert request.image.shape == (160, 160, 3)
                page.screenshot(path=str(tmp_path / f"camera_question_{len(tapped)}.png"))
                box = page.locator("#q-picture").bounding_box()
                u, v = request.truth["points"][0]
                page.touchscreen.tap(box["x"] + box["width"] * u / 160, box["y"] + box["height"] * v / 160)
                page.get_by_text("Point placed").first.wait_for()
                if request.fields.get("points") == 2:
                    u2, v2 = request.truth["points"][1]
                    page.touchscreen.tap(box["x"] + box["width"] * u2 / 160, box["y"] + box["height"] * v2 / 160)
                if request.fields.get("angle"):
                    page.get_by_role("button", name="Up and down").first.tap()
                tapped.append(request.step.info["item"])
                page.get_by_role("button", name="Send my drawing").tap()
            else:
                page.get_by_role("button", name=request.options[0]).first.tap()
            wait_for(lambda: run.tablet.current is not question, timeout=60, what="the answer to be taken")
        wait_for(lambda: run.events("session_end"), timeout=60, what="the run to end")
    finally:
        run.close()
    events = read_log(tmp_path / "run.jsonl")
    attempts = [e for e in events if e["event"] == "attempt"]
    assert attempts and all(len(e["info"]["frame"]["digest"]) == 64 for e in attempts)
    assert tapped, "no drawing question was asked"
    plate = domain.plate
    from empc_feeding.acquisition import ideal_action

    for e in attempts:
        if e["info"]["source"] != "drawn":
            continue
        item = plate.item(e["info"]["item"])
        truth = plate.to_base(ideal_action(item, item.skill, domain.options.acquisition).points)
        got = np.asarray(e["info"]["points_m"])
        # a tap lands within a screen pixel of the crop pixel: a fraction of a millimetre at the plate
        assert np.max(np.hypot(*(got[:, :2] - truth[:, :2]).T)) < 0.003, item.name
