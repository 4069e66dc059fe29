"""The operator sees what the robot sees: the monitor's camera picture (the frame a decision
used, the item's mask, the estimator's passes, mean and spread, the person's drawn point), the
contact point in the 3D scene, and the planned arm beside the measured one."""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

from empc_core.testing import EventRecorder
from empc_core.perception import CameraInfo, Frame, Sight, estimate
from empc_core.perception.estimation import EstimateRequest
from ui_harness import monitor_on_simulated_driver, monitored_run
from empc_core.viz.sight import (BOX_COLOUR, DRAWN_COLOUR, ESTIMATE_COLOUR, MASK_ALPHA, MASK_COLOUR, sight_image,
                                 sight_markdown)

pytest.importorskip("viser")


def flat_frame(width=60, height=40, colour=(100, 50, 20)):
    image = np.zeros((height, width, 3), dtype=np.uint8)
    image[:] = colour
    return Frame(image, np.full((height, width), 0.4), CameraInfo.pinhole(width, height, 100.0, 100.0, 30.0, 20.0),
                 np.eye(4), 1000.0, "test camera")


def square_sight(**extra):
    mask = np.zeros((40, 60), dtype=bool)
    mask[10:20, 10:20] = True
    # four passes 4 px either way of (30, 20): each 32 px² from the mean, so the spread is √32
    passes = np.array([[[26.0, 16.0]], [[34.0, 16.0]], [[26.0, 24.0]], [[34.0, 24.0]]])
    return Sight(flat_frame(), mask, passes, origin=(5.0, 5.0), scale=0.5, crop_px=40, **extra)


def test_a_sight_maps_crop_pixels_and_gives_the_estimate_and_its_spread():
    sight = square_sight()
    assert np.allclose(sight.estimate_px, [[30.0, 20.0]])
    assert np.allclose(sight.spread_px, [math.sqrt(32.0)])
    assert sight.box == (5.0, 5.0, 25.0, 25.0)
    assert np.allclose(sight.to_frame([[10.0, 10.0], [0.0, 40.0]]), [[10.0, 10.0], [5.0, 25.0]])
    assert Sight(flat_frame()).box is None and Sight(flat_frame()).estimate_px is None


def test_the_spread_squared_averages_to_the_estimators_point_variance():
    rng = np.random.default_rng(4)
    passes = rng.normal(50.0, 3.0, size=(16, 2, 2))

    class Fixed:
        def predict_passes(self, request, k, rng):
            return passes, None

    est = estimate(Fixed(), EstimateRequest(np.zeros((8, 8, 3), np.uint8), None, "scoop", "scoop it", points=2,
                                            angle=False), 16, rng)
    sight = Sight(flat_frame(), passes_px=passes)
    assert np.isclose(np.mean(sight.spread_px ** 2), est.point_variance)
    assert np.allclose(sight.estimate_px, est.points)


def test_the_picture_shows_the_mask_the_crop_the_estimate_its_spread_and_the_drawn_point():
    sight = square_sight()
    image = sight_image(sight, drawn_px=[[50.2, 30.7]])
    assert image.shape == (40, 60, 3) and image.dtype == np.uint8
    # the mask blended by hand: round(0.55 c + 0.45 m) of (100, 50, 20) and (0, 190, 255)
    assert MASK_ALPHA == 0.45 and MASK_COLOUR == (0, 190, 255)
    assert tuple(image[12, 12]) == (55, 113, 126) and tuple(image[19, 19]) == (55, 113, 126)
    assert tuple(image[9, 12]) == (100, 50, 20) and tuple(image[12, 20]) == (100, 50, 20)
    # the crop's square (5, 5)-(25, 25) outlined
    assert tuple(image[5, 15]) == BOX_COLOUR and tuple(image[25, 15]) == BOX_COLOUR
    assert tuple(image[15, 5]) == BOX_COLOUR and tuple(image[6, 15]) == (100, 50, 20)
    # the estimate (30, 20): its disc (radius 4) and the ring at its spread √32 ≈ 5.66 (width 1.5)
    assert tuple(image[20, 33]) == ESTIMATE_COLOUR  # centre (33.5, 20.5): 3.5 px off
    assert tuple(image[20, 34]) == (100, 50, 20)  # 4.5 px off: between the disc and the ring
    assert tuple(image[20, 35]) == ESTIMATE_COLOUR  # 5.5 px off: on the ring
    assert tuple(image[20, 37]) == (100, 50, 20)  # 7.5 px off
    assert tuple(image[16, 26]) == ESTIMATE_COLOUR  # a pass's dot at (26, 16)
    # the drawn point, a disc of radius 5
    assert tuple(image[30, 50]) == DRAWN_COLOUR and tuple(image[30, 54]) == DRAWN_COLOUR
    assert tuple(image[30, 56]) == (100, 50, 20)
    # the frame itself is left as it was
    assert tuple(sight.frame.colour[12, 12]) == (100, 50, 20)
    text = sight_markdown(sight, 3, 1, [[50.2, 30.7]])
    assert "step 3, attempt 1" in text and "(30.0, 20.0) ± 5.7" in text and "(50.2, 30.7)" in text


def test_markers_off_the_frame_are_left_out():
    sight = Sight(flat_frame(), passes_px=np.array([[[-50.0, -50.0]], [[-52.0, -50.0]]]))
    image = sight_image(sight, drawn_px=[[500.0, 500.0], [float("nan"), 3.0]])
    assert np.all(image == flat_frame().colour)


# ---------------------------------------------------------------- the monitor in a camera run


def _camera_run_config():
    """Two steps of the embodied plate through the fake camera and the example estimator, every
    step asked, the drawn point 4 px off."""
    from empc_core.config import parse_run_config

    return parse_run_config({
        "domain": {"name": "feeding", "options": {"model": "embodied", "plate": "thanksgiving"}},
        "policy": {"name": "always_query"},
        "responder": {"name": "simulated_user", "options": {"point_noise_px": 4.0, "angle_noise_rad": 0.0,
                                                            "choice_error": 0.0}},
        "perception": {"camera": {"name": "fake"}, "skill_estimator": {"name": "example",
                                                                         "options": {"across": ["skewer", "twirl"]}}},
        "task": {"steps": 2}, "seed": 3})


@pytest.mark.slow
def test_the_monitor_shows_the_camera_frame_the_drawn_point_and_the_contact_point_of_a_run():
    pytest.importorskip("cv2")
    from empc_core.perception import pixel_to_base
    from empc_core.runner import build_session
    from empc_core.viz.monitor import CONTACT_RADIUS_M, MonitorObserver, MonitorOptions

    cfg = _camera_run_config()
    monitor = MonitorObserver(MonitorOptions(port=0))
    monitor.live = False  # (the simulated arm need not move in real time here)
    session = build_session(cfg, extra_observers=[monitor, rec := EventRecorder(as_logged=True)])
    domain = session.domain
    seen = {}
    prepare = domain.prepare_attempt

    def spy(step, index, rng):  # the attempts as the domain made them (under the monitor's own look)
        attempt = prepare(step, index, rng)
        seen[step.index, index] = attempt
        return attempt

    domain.prepare_attempt = spy
    monitor.bind(domain, driver=session.driver)
    monitor.start()
    try:
        session.run()
        assert monitor.flush(10.0)
        decision = [e for e in rec.events if e["event"] == "decision"][-1]
        key = (decision["t"], decision["attempt"])
        answer = next(e for e in rec.events if e["event"] == "answer" and (e["t"], e["attempt"]) == key)
        attempt_event = next(e for e in rec.events if e["event"] == "attempt" and (e["t"], e["attempt"]) == key)
        observation = seen[key].observation
        crop = observation.crop
        sight, t, r = monitor._sight
        assert (t, r) == key and sight.frame is crop.frame
        image = np.asarray(monitor._camera_image.image)
        frame = crop.frame.colour
        assert image.shape == frame.shape and monitor._camera_image.visible and monitor._camera_folder.visible
        # the drawn point: the answer's crop pixel on the frame
        drawn = crop.to_frame(answer["value"]["points"])
        assert np.allclose(monitor._drawn_px, drawn)
        u, v = np.floor(drawn[0]).astype(int)
        assert tuple(image[v, u]) == DRAWN_COLOUR
        # the estimate: the passes' mean on the frame
        assert np.allclose(sight.estimate_px, crop.to_frame(np.asarray(observation.point_passes).mean(axis=0)))
        # the mask: its pixels well clear of every marker are the frame's blended with the mask colour
        rows, cols = np.nonzero(crop.frame_mask)
        markers = np.vstack([drawn, sight.passes_px.reshape(-1, 2)])
        clear = np.min(np.hypot(cols[:, None] + 0.5 - markers[None, :, 0], rows[:, None] + 0.5 - markers[None, :, 1]),
                       axis=1) > 4 + max(float(sight.spread_px.max()), 3.0) + 2
        assert clear.sum() > 100
        expected = np.rint((1 - MASK_ALPHA) * frame[rows[clear], cols[clear]] + MASK_ALPHA * np.asarray(MASK_COLOUR))
        assert np.array_equal(image[rows[clear], cols[clear]], expected.astype(np.uint8))
        outside = ~np.asarray(crop.frame_mask)
        outside[int(sight.box[1]) - 1:int(sight.box[3]) + 2, int(sight.box[0]) - 1:int(sight.box[2]) + 2] = False
        assert np.array_equal(image[outside], frame[outside])  # nothing drawn away from the item and its crop
        # the contact point in the 3D scene: where the arm went, the drawn point back-projected
        contact = np.asarray(attempt_event["info"]["points_m"])
        assert attempt_event["info"]["source"] == "drawn"
        spheres = monitor._contact_handles
        assert len(spheres) == len(contact)
        assert np.allclose([s.position for s in spheres], contact) and spheres[0].radius == CONTACT_RADIUS_M
        back = pixel_to_base(crop.frame, drawn[0], crop.depth_search_px).point
        assert np.allclose(contact[0, :2], back[:2], atol=1e-9)
        # the camera in the 3D scene, at the frame's pose
        assert np.allclose(monitor._frustum.position, crop.frame.pose[:3, 3])
        text = monitor._camera_text.content
        assert f"step {key[0]}, attempt {key[1]}" in text and "drawn (magenta)" in text
    finally:
        monitor.close()


def test_without_a_camera_the_monitor_shows_no_camera_picture():
    from empc_core.config import parse_run_config

    cfg = parse_run_config({"domain": {"name": "feeding", "options": {"model": "embodied", "plate": "thanksgiving"}},
                            "policy": {"name": "always_query"}, "task": {"steps": 1}, "seed": 3})
    with monitored_run(cfg) as monitor:
        assert monitor._sight is None and not monitor._camera_folder.visible and monitor._frustum is None
        assert len(monitor._contact_handles) == 1  # (the contact point needs no camera)


def test_the_planned_arm_plays_beside_the_measured_one():
    from empc_core.drivers import Motion
    from empc_core.robots import plan_joint_motion
    from empc_core.robots.kinova_gen3 import HOME

    with monitor_on_simulated_driver() as (chain, monitor, driver):
        goal = np.array(HOME) + [0.4, 0, 0, 0, 0, 0, 0]
        # the plan names the joints in another order than the chain: the planned arm maps them
        order = list(reversed(range(chain.dof)))
        plan = plan_joint_motion(chain, HOME, goal, dt=0.02)
        from empc_core.robots.trajectory import JointTrajectory

        shuffled = JointTrajectory(plan.times, plan.positions[:, order], plan.velocities[:, order])
        contact = [[0.45, -0.05, 0.03]]
        motion = Motion("poke", tuple(chain.joint_names[i] for i in order), (("act", shuffled),),
                        {"points_m": contact})
        planned, measured = [], []
        done = threading.Event()

        def watch():
            while not done.is_set():
                if monitor._planned_arm is not None:
                    planned.append(float(monitor._planned_arm.q[0]))
                if monitor._arm is not None:
                    measured.append(float(monitor._arm.q[0]))
                time.sleep(0.02)

        threading.Thread(target=watch, daemon=True).start()
        outcome = driver.run(motion)
        time.sleep(0.4)
        done.set()
        assert outcome.done
        assert np.allclose(monitor._planned_arm.q, goal, atol=1e-6)  # the plan's end, in the chain's order
        assert np.allclose(monitor._arm.q, driver.positions(motion.joint_names)[::-1], atol=1e-6)
        assert [q for q in planned if HOME[0] + 0.01 < q < goal[0] - 0.01], "the plan was drawn as it played"
        assert [q for q in measured if HOME[0] + 0.01 < q < goal[0] - 0.01]
        assert monitor._planned_arm._frames[0].name.startswith("/planned/")
        assert np.allclose(monitor._contact_handles[0].position, contact[0])


def test_a_logged_attempt_replays_the_measured_arm_beside_the_planned_one():
    from empc_core.plugins import load_robot
    from empc_core.viz.monitor import MonitorObserver, MonitorOptions
    from empc_core.robots.kinova_gen3 import HOME

    chain = load_robot("kinova_gen3")
    monitor = MonitorObserver(MonitorOptions(port=0, robot="kinova_gen3", arm_hz=60.0))
    monitor.robot_loader = load_robot
    monitor.start()
    home = np.array(HOME)
    planned_end = home + [0.4, 0, 0, 0, 0, 0, 0]
    measured_end = home + [0.3, 0, 0, 0, 0, 0.05, 0]  # the real arm fell short of the plan
    names = list(reversed(chain.joint_names))  # the driver names the joints in its own order
    samples = [[1000.0 + 0.1 * k, list((home + (measured_end - home) * k / 4)[::-1])] for k in range(5)]
    try:
        monitor.on_event({"event": "session_start", "T": 1, "domain": "feeding", "policy": "p", "queries": []})
        monitor.on_event({"event": "arm_measured", "t": 1, "attempt": 0, "joint_names": names, "samples": samples})
        monitor.on_event({"event": "attempt", "t": 1, "attempt": 0, "success": True, "info": {
            "trajectory": {"times": [0.0, 0.2, 0.4], "positions": [list(home), list((home + planned_end) / 2),
                                                                  list(planned_end)]},
            "points_m": [[0.45, -0.05, 0.03]]}})
        assert monitor.flush(5.0)
        time.sleep(0.8)
        assert monitor.state.measured is not None and monitor.state.measured_names == tuple(names)
        assert np.allclose(monitor._arm.q, measured_end, atol=1e-9)
        assert np.allclose(monitor._planned_arm.q, planned_end, atol=1e-9) and monitor._planned_arm.visible
        assert np.allclose(monitor._contact_handles[0].position, [0.45, -0.05, 0.03])
        # an attempt the log measured nothing for: the arm plays its plan, and no planned arm is beside it
        monitor.on_event({"event": "attempt", "t": 2, "attempt": 0, "success": True, "info": {
            "trajectory": {"times": [0.0, 0.2], "positions": [list(planned_end), list(home)]}}})
        assert monitor.flush(5.0)
        time.sleep(0.6)
        assert monitor.state.measured is None
        assert np.allclose(monitor._arm.q, home, atol=1e-9) and not monitor._planned_arm.visible
    finally:
        monitor.close()


@pytest.mark.slow
def test_a_replayed_log_shows_the_frame_each_decision_used_with_its_mask_estimate_and_drawn_point(tmp_path):
    pytest.importorskip("cv2")
    from empc_core.export import PictureLog
    from empc_core.observers import JsonlLog, JsonlLogOptions
    from empc_core.runner import build_session
    from empc_core.viz.monitor import MonitorOptions
    from empc_core.viz.replay import ReplayMonitor, read_sessions
    from empc_core.viz.sight import logged_frame

    cfg = _camera_run_config()
    path = tmp_path / "run.jsonl"
    log = JsonlLog(JsonlLogOptions(path=path))
    session = build_session(cfg, extra_observers=[log])
    pictures = PictureLog(log)
    session.observers.append(pictures)
    seen = {}
    prepare = session.domain.prepare_attempt

    def spy(step, index, rng):
        attempt = prepare(step, index, rng)
        seen[step.index, index] = attempt.observation
        return attempt

    session.domain.prepare_attempt = spy
    session.run()
    log.close()
    (events,) = read_sessions(path)
    sights = [e for e in events if e["event"] == "sight"]
    decisions = [e for e in events if e["event"] == "decision"]
    assert [(e["t"], e["attempt"]) for e in sights] == [(e["t"], e["attempt"]) for e in decisions]
    last = sights[-1]
    live = seen[last["t"], last["attempt"]].sight
    # the logged sight is the live one: the same mask, the passes to 0.01 px, the crop's place
    frame_event = next(e for e in events if e["event"] == "camera_frame" and e["digest"] == last["digest"])
    assert np.allclose(np.reshape(frame_event["pose"], (4, 4)), live.frame.pose)
    assert np.allclose(np.reshape(frame_event["k"], (3, 3)), live.frame.info.k)
    monitor = ReplayMonitor(events, MonitorOptions(port=0))
    monitor.start()
    try:
        assert monitor.flush(10.0)
        time.sleep(0.3)
        assert monitor.flush(10.0)
        sight, t, r = monitor._sight
        assert (t, r) == (last["t"], last["attempt"])
        assert np.array_equal(sight.mask, live.mask)
        assert np.allclose(sight.passes_px, live.passes_px, atol=0.005)
        assert np.allclose(sight.origin, live.origin, atol=1e-4) and sight.crop_px == live.crop_px
        answer = next(e for e in events if e["event"] == "answer" and (e["t"], e["attempt"]) == (t, r))
        assert np.allclose(monitor._drawn_px, live.to_frame(answer["value"]["points"]), atol=1e-3)
        # the picture is drawn on the logged JPEG: the mask pixels clear of the markers are its blend
        image = np.asarray(monitor._camera_image.image)
        base = logged_frame(frame_event).colour
        rows, cols = np.nonzero(live.mask)
        markers = np.vstack([monitor._drawn_px, sight.passes_px.reshape(-1, 2)])
        clear = np.min(np.hypot(cols[:, None] + 0.5 - markers[None, :, 0], rows[:, None] + 0.5 - markers[None, :, 1]),
                       axis=1) > 4 + max(float(sight.spread_px.max()), 3.0) + 2
        expected = np.rint((1 - MASK_ALPHA) * base[rows[clear], cols[clear]] + MASK_ALPHA * np.asarray(MASK_COLOUR))
        assert clear.sum() > 100 and np.array_equal(image[rows[clear], cols[clear]], expected.astype(np.uint8))
        assert np.allclose(monitor._frustum.position, live.frame.pose[:3, 3])
    finally:
        monitor.close()

