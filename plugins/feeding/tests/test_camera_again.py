"""A tap on the camera's picture where the camera measured no depth is asked again on the
tablet, saying why to the person; a tap with depth near it reaches the arm."""

from __future__ import annotations

import dataclasses
import threading
import time

import numpy as np
import pytest

from empc_core.testing import EventRecorder
from empc_core.config import parse_run_config
from empc_core.perception import project
from empc_core.runner import build_session
from empc_feeding.acquisition import ideal_action

pytest.importorskip("cv2")
pytest.importorskip("starlette")

HOLE_PX = 6  # radius of the missing depth [px], twice the default depth_search_px
BELOW_PX = 14  # the hole's centre, this far below the item's ideal point on the frame [px]


def with_holes(camera, plate, acquisition):
    """The camera's frames with no depth in a disc below each item's ideal point (a patch a depth
    camera often misses: a shiny or dark spot)."""
    latest = camera.latest

    def holed():
        frame = latest()
        if frame is None:
            return None
        depth = np.array(frame.depth, dtype=float)
        rows, cols = np.mgrid[0:depth.shape[0], 0:depth.shape[1]]
        for item in plate.items:
            truth = plate.to_base(ideal_action(item, item.skill, acquisition).points)[0] + [0, 0, 0.02]
            (u, v), = project([truth], frame.pose, frame.info.k)[0]
            depth[(cols + 0.5 - u) ** 2 + (rows + 0.5 - v - BELOW_PX) ** 2 <= HOLE_PX ** 2] = np.nan
        return dataclasses.replace(frame, depth=depth)

    camera.latest = holed


@pytest.mark.slow
def test_a_tap_without_depth_is_asked_again_with_the_reason_and_the_next_tap_is_used():
    from empc_core.tablet import TabletOptions, TabletResponder

    tablet = TabletResponder(TabletOptions(port=0, lock_ms=0))
    tablet.start()
    cfg = parse_run_config({
        "domain": {"name": "feeding", "options": {"model": "embodied", "plate": "thanksgiving",
                                                  "acquisition": {"slip_probability": 0.0}}},
        "policy": {"name": "always_query"},
        "perception": {"camera": {"name": "fake"}, "skill_estimator": {"name": "example",
                                                                         "options": {"across": ["skewer", "twirl"]}}},
        # a tablet run plays the arm in real time: 50 times faster here (the checks are of the
        # questions, the answers and the points reaching the arm, not of how long a motion takes)
        "driver": {"name": "simulated", "options": {"speed": 50}},
        "task": {"steps": 2}, "seed": 3,
        "safety": {"require_stop_device": False}})  # (no page connects: the person answers through submit)
    session = build_session(cfg, extra_observers=[rec := EventRecorder(as_logged=True)], responder=tablet)
    domain = session.domain
    with_holes(domain.camera_view.camera, domain.plate, domain.options.acquisition)
    crops = {}
    made = domain.interaction_request

    def spy(query, attempt):
        request = made(query, attempt)
        crops[attempt.step.index, attempt.index] = attempt.observation.crop
        return request

    domain.interaction_request = spy
    said, accepted = [], []

    def person():
        end = time.monotonic() + 120
        while time.monotonic() < end and not session_done.is_set():
            q = tablet.current
            if q is None or q.outcome:
                time.sleep(0.02)
                continue
            request = q.request
            if request.query.form != "points":
                tablet.submit(1, q.number, request.options[0] if request.options else True)
                continue
            crop = crops[request.step.index, request.attempt]
            item = domain.plate.item(request.step.info["item"])
            ideal = domain.plate.to_base(ideal_action(item, item.skill, domain.options.acquisition).points)
            uv, _ = project(ideal + [0, 0, 0.02], crop.frame.pose, crop.frame.info.k)
            good = crop.to_crop(uv).tolist()
            hole = crop.to_crop(uv[:1] + [0.0, BELOW_PX]).tolist()[0]
            value = {"points": [hole] + good[1:]}
            angle = {"angle": float(request.truth["angle"])} if request.fields.get("angle") else {}
            result = tablet.submit(1, q.number, {**value, **angle})
            said.append((result, tablet.view()["question"]["again"]))
            accepted.append((item.name, tablet.submit(1, q.number, {"points": good, **angle}), good))

    session_done = threading.Event()
    helper = threading.Thread(target=person, daemon=True)
    helper.start()
    try:
        session.run()
    finally:
        session_done.set()
        helper.join(5)
        tablet.close()
    assert said, "no drawing question was asked"
    for (result, shown), (name, second, _) in zip(said, accepted):
        item = domain.plate.item(name)
        which = " first" if item.skill == "scoop" else ""
        reason = (f"The camera could not tell how far away the{which} spot you tapped is, so the robot cannot reach "
                  f"for it. Please tap again, on the {name.replace('_', ' ')} itself.")
        assert result == f"again: {reason}" and shown == reason and second == "accepted"
    answers = [e for e in rec.events if e["event"] == "answer" and isinstance(e.get("value"), dict)]
    assert len(answers) == len(said)
    assert all(len(a["details"]["asked_again"]) == 1 and a["details"]["asked_again"][0]["reason"].startswith(
        "The camera could not tell") for a in answers)
    drawn = [e for e in rec.events if e["event"] == "attempt" and e["info"]["source"] == "drawn"]
    assert len(drawn) == len(said) and all("answer_note" not in e["info"] for e in drawn)
    for e in drawn:  # the second tap, on the item, reached the arm
        item = domain.plate.item(e["info"]["item"])
        truth = domain.plate.to_base(ideal_action(item, item.skill, domain.options.acquisition).points)
        got = np.asarray(e["info"]["points_m"])
        assert np.max(np.hypot(*(got[:, :2] - truth[:, :2]).T)) < 0.003, item.name


def test_without_a_tablet_a_tap_without_depth_falls_back_to_the_estimate_and_says_why():
    cfg = parse_run_config({
        "domain": {"name": "feeding", "options": {"model": "embodied", "plate": "thanksgiving"}},
        "policy": {"name": "always_query"},
        "perception": {"camera": {"name": "fake"}, "skill_estimator": {"name": "example",
                                                                         "options": {"across": ["skewer", "twirl"]}}},
        "task": {"steps": 1}, "seed": 3})
    session = build_session(cfg)
    domain = session.domain
    with_holes(domain.camera_view.camera, domain.plate, domain.options.acquisition)
    step = domain.task_plan(np.random.default_rng(0)).steps[0]
    item = domain.plate.item(step.info["item"])
    attempt = domain.prepare_attempt(step, 0, np.random.default_rng(1))
    query = next(q for q in domain.queries if q.form == "points")
    request = domain.interaction_request(query, attempt)
    crop = attempt.observation.crop
    ideal = domain.plate.to_base(ideal_action(item, item.skill, domain.options.acquisition).points)
    uv, _ = project(ideal + [0, 0, 0.02], crop.frame.pose, crop.frame.info.k)
    good = crop.to_crop(uv).tolist()
    hole = crop.to_crop(uv[:1] + [0.0, BELOW_PX]).tolist()[0]
    assert request.check({"points": good}) is None
    assert request.check({"points": [hole] + good[1:]}).startswith("The camera could not tell how far away")
    assert request.check({"points": [[-500.0, -500.0]] + good[1:]}).startswith("The camera could not tell")
    # a responder that cannot ask again (not the tablet): the attempt goes on with the estimate, saying why
    from empc_core.domain import Answer

    answer = Answer(query.name, {"points": [hole] + good[1:], "angle": 0.0}, "simulated_user")
    result = domain.execute(attempt, answer, np.random.default_rng(2))
    assert result.info["source"] == "estimated" and not result.used_answer
    assert result.info["answer_note"].startswith("answer ignored: ") and "depth" in result.info["answer_note"]
    expected = domain.plate.to_base(attempt.observation.action.points)[:, :2]
    assert np.allclose(np.asarray(result.info["points_m"])[:, :2], expected)
