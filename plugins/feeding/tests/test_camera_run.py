"""A whole embodied feeding run looking through the fake camera: each question's picture is the
camera's crop, the drawn point reaches the arm as the right 3-D contact point, and the log
carries the frame each decision used."""

from __future__ import annotations

import math

import numpy as np
import pytest

from empc_core.testing import EventRecorder
from empc_core.config import parse_run_config
from empc_core.errors import ConfigError
from empc_core.runner import build_session
from empc_feeding.acquisition import ideal_action
from empc_feeding.camera_view import CameraCrop

pytest.importorskip("cv2")


def config(policy="always_query", steps=4, **perception):
    return parse_run_config({
        "domain": {"name": "feeding", "options": {"model": "embodied", "plate": "thanksgiving"}},
        "policy": {"name": policy},
        "responder": {"name": "simulated_user", "options": {"point_noise_px": 0.0, "angle_noise_rad": 0.0,
                                                            "choice_error": 0.0}},
        "perception": {"camera": {"name": "fake"}, "skill_estimator": {"name": "example",
                                                                         "options": {"across": ["skewer", "twirl"]}},
                       **perception},
        "task": {"steps": steps}, "seed": 3,
    })


@pytest.mark.slow
def test_a_run_through_the_fake_camera_asks_about_its_crop_and_moves_to_the_drawn_point(watch):
    session = build_session(config(), extra_observers=[rec := EventRecorder(as_logged=True)])
    domain = session.domain
    asked, motions = watch(session, lambda request, attempt: (request, attempt.observation.crop))
    session.run()
    plate = domain.plate
    assert asked and all(isinstance(crop, CameraCrop) and request.image is crop.image for request, crop in asked)
    attempts = [e for e in rec.events if e["event"] == "attempt"]
    assert attempts and all(set(e["info"]["frame"]) == {"stamp", "width", "height", "digest", "source"}
                            for e in attempts)
    assert all(e["info"]["frame"]["width"] == 640 and len(e["info"]["frame"]["digest"]) == 64 for e in attempts)
    drawn = [e for e in attempts if e["info"]["source"] == "drawn"]
    assert drawn
    sent = {m.parameters["item"]: m.parameters["points_m"] for m in motions if "points_m" in m.parameters}
    for e in drawn:
        item = plate.item(e["info"]["item"])
        ideal = ideal_action(item, item.skill, domain.options.acquisition)
        truth = plate.to_base(ideal.points)
        # the truth's pixels on the camera's crop, drawn, back through depth: within 3 mm of it
        got = np.asarray(e["info"]["points_m"])
        assert np.max(np.hypot(*(got[:, :2] - truth[:, :2]).T)) < 0.003, item.name
        assert sent[item.name] == e["info"]["points_m"]  # what the arm was sent
        if item.skill != "scoop":
            err = (e["info"]["angle_rad"] - ideal.angle + math.pi / 2) % math.pi - math.pi / 2
            assert abs(err) < 0.02, item.name


def test_a_simulated_estimator_with_a_camera_is_refused():
    with pytest.raises(ConfigError, match=r"perception.skill_estimator.name: 'simulated' reads the simulation's ideal "
                                          r"action, which a camera's picture does not give; use one of: example"):
        build_session(parse_run_config({
            "domain": {"name": "feeding", "options": {"model": "embodied"}},
            "perception": {"camera": {"name": "fake"}, "skill_estimator": {"name": "simulated"}}, "seed": 1}), "x.yaml")


def test_a_domain_without_a_camera_path_is_refused():
    with pytest.raises(ConfigError, match=r"^x.yaml: perception: domain 'feeding' \(plugin 'feeding'\) does not take a "
                                          r"camera"):
        build_session(parse_run_config({
            "domain": {"name": "feeding", "options": {"model": "abstract"}},
            "perception": {"camera": {"name": "fake"}, "skill_estimator": {"name": "example"}}, "seed": 1}), "x.yaml")


def test_without_perception_the_run_is_the_simulated_one():
    cfg = parse_run_config({"domain": {"name": "feeding", "options": {"model": "embodied"}}, "seed": 1})
    assert cfg.perception is None and build_session(cfg).domain.camera_view is None


@pytest.mark.slow
@pytest.mark.realtime
def test_a_camera_that_stops_holds_the_run_with_the_reason_and_no_old_picture_is_used():
    import threading
    import time

    session = build_session(config(steps=3, wait_s=0.3), extra_observers=[rec := EventRecorder(as_logged=True)])
    camera = session.domain.camera_view.camera
    run = session.driver.run
    held = {}

    def record(motion):
        outcome = run(motion)
        camera.stop()  # the camera stops publishing after the first motion
        return outcome

    session.driver.run = record

    def operator():
        control = session.control
        end = time.monotonic() + 60
        while time.monotonic() < end and control.stopped_by != "camera":
            time.sleep(0.02)
        held["by"], held["reason"] = control.stopped_by, control.reason
        camera.stop(False)  # the camera is back; the operator presses Continue
        session.driver.run = run
        control.resume("operator")

    helper = threading.Thread(target=operator, daemon=True)
    helper.start()
    session.run()
    helper.join(5)
    # the newest picture predates the motion; on a loaded machine it may be past the age limit first
    assert held["by"] == "camera"
    assert held["reason"] == "the newest picture from the fake camera was taken before the arm's last motion ended" \
        or (held["reason"].startswith("the newest picture from the fake camera is ")
            and held["reason"].endswith(" s old (the limit is 1 s): is it running?"))
    stops = [e for e in rec.events if e["event"] == "stop"]
    assert stops and stops[0]["source"] == "camera" and stops[0]["reason"] == held["reason"]
    attempts = [e for e in rec.events if e["event"] == "attempt"]
    # every attempt after the hold used a frame taken after the arm's last motion: never the old one
    stamps = [e["info"]["frame"]["stamp"] for e in attempts]
    assert len(set(stamps)) == len(stamps)
