"""The tablet in chromium during a feeding run that looks through the fake camera: the drawing
question shows the camera's crop, and the point tapped on it reaches the arm as the right 3-D
contact point; the log names the frame each attempt used. A tap where the camera has no depth
is asked again on the page, saying why, and the next tap is the one used."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))  # ui_harness, beside this file

from ui_harness import SessionRun, chromium_available, read_log, tablet_page, wait_for  # noqa: E402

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
        "responder": {"name": "tablet", "options": {"port": 0, "on_timeout": "proceed", "timeout_s": 300}},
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
            page.wait_for_timeout(1100)  # the input lock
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


def test_a_tap_where_the_camera_has_no_depth_is_asked_again_on_the_page_saying_why(chromium, tmp_path):
    import dataclasses

    from empc_core.perception import project
    from empc_feeding.acquisition import ideal_action

    run = SessionRun(camera_session(tmp_path / "run.jsonl"), tmp_path / "run.jsonl")
    domain = run.session.domain
    camera, plate, acquisition = domain.camera_view.camera, domain.plate, domain.options.acquisition
    latest = camera.latest

    def ideal_top(item):  # the ideal point on the item's top, base frame [m]
        return plate.to_base(ideal_action(item, item.skill, acquisition).points) + [0, 0, 0.02]

    def holed():  # no depth in a 6 px disc 14 px below each item's ideal point (a shiny spot)
        frame = latest()
        if frame is None:
            return None
        depth = np.array(frame.depth, dtype=float)
        rows, cols = np.mgrid[0:depth.shape[0], 0:depth.shape[1]]
        for item in plate.items:
            (u, v), = project(ideal_top(item)[:1], frame.pose, frame.info.k)[0]
            depth[(cols + 0.5 - u) ** 2 + (rows + 0.5 - v - 14) ** 2 <= 36] = np.nan
        return dataclasses.replace(frame, depth=depth)

    camera.latest = holed
    crops = {}
    made = domain.interaction_request

    def spy(query, attempt):
        crops[attempt.step.index, attempt.index] = attempt.observation.crop
        return made(query, attempt)

    domain.interaction_request = spy
    said = []
    try:
        page = tablet_page(chromium, run.url, "tablet", shows="Waiting for the robot to start")
        run.start()
        while not run.events("session_end"):
            wait_for(lambda: run.tablet.current is not None or run.events("session_end"), timeout=60,
                     what="a question")
            question = run.tablet.current
            if question is None:
                break
            request = question.request
            page.locator("#q-picture").wait_for()
            page.wait_for_timeout(1100)  # the input lock
            if not request.fields.get("points"):
                page.get_by_role("button", name=request.options[0]).first.tap()
                wait_for(lambda: run.tablet.current is not question, timeout=60, what="the answer to be taken")
                continue
            box = page.locator("#q-picture").bounding_box()
            scale = box["width"] / request.image.shape[1]  # screen px per crop px
            item = plate.item(request.step.info["item"])
            crop = crops[request.step.index, request.attempt]
            uv, _ = project(ideal_top(item), crop.frame.pose, crop.frame.info.k)
            good = crop.to_crop(uv).tolist()
            hole = crop.to_crop(uv[:1] + [0.0, 14.0]).tolist()[0]

            def draw(points):
                for u, v in points:
                    page.touchscreen.tap(box["x"] + scale * u, box["y"] + scale * v)
                    page.wait_for_timeout(150)
                if request.fields.get("angle"):
                    page.get_by_role("button", name="Up and down").first.tap()
                page.get_by_role("button", name="Send my drawing").tap()

            if said:  # (asked again once already: the later questions are answered on the item)
                draw(good)
                wait_for(lambda: run.tablet.current is not question, timeout=60, what="the answer to be taken")
                continue
            draw([hole] + good[1:])
            reason = page.locator("#q-again")
            reason.wait_for(state="visible")
            said.append(reason.inner_text())
            assert question.outcome == "" and run.tablet.current is question  # still open, asking again
            page.get_by_text("Tap the picture to place the point").first.wait_for()  # the drawing was cleared
            draw(good)
            wait_for(lambda: run.tablet.current is not question, timeout=60, what="the second answer to be taken")
            name = item.name.replace("_", " ")
            which = " first" if item.skill == "scoop" else ""
            assert said[0] == (f"The camera could not tell how far away the{which} spot you tapped is, so the robot "
                               f"cannot reach for it. Please tap again, on the {name} itself.")
        wait_for(lambda: run.events("session_end"), timeout=120, what="the run to end")
    finally:
        run.close()
    assert said, "no drawing question was asked"
    events = read_log(tmp_path / "run.jsonl")
    answers = [e for e in events if e["event"] == "answer" and isinstance(e.get("value"), dict)]
    assert answers and answers[0]["details"]["asked_again"][0]["reason"] == said[0]
    drawn = [e for e in events if e["event"] == "attempt" and e["info"]["source"] == "drawn"]
    assert drawn and "answer_note" not in drawn[0]["info"]
