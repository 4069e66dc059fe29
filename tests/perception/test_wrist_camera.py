"""The fake robot's wrist camera: the plate drawn from the arm's camera frame at the fake
robot's joint positions, following the arm as it moves, with the items' true masks and surface
points kept; and, over loopback, the ros2 camera's pose of each frame is the arm's."""

from __future__ import annotations

import time

import numpy as np
import pytest

from empc_core.perception import pixel_to_base
from empc_core.perception.fake_camera_node import FakeCameraPublisher, arm_camera_pose

pytest.importorskip("cv2")


def _plate_and_arm(port=0):
    from empc_core.rehearse.fake_robot import FakeRobot, FakeRobotOptions
    from empc_feeding.camera_scene import overhead_pose, plate_scene
    from empc_feeding.plugin import _feeding
    from empc_core.robots.kinova_gen3 import HOME, kinova_gen3

    o = _feeding.Options.model_validate({"model": "embodied", "plate": "thanksgiving"})
    chain = kinova_gen3()
    robot = FakeRobot(chain, HOME, FakeRobotOptions(port=port, watchdog_s=0))
    # joint positions that hold the wrist camera 0.35 m above the plate, looking down at it
    look = chain.ik(overhead_pose(o.plate, 0.35), q0=np.array(HOME), frame="camera_color_frame")
    assert look.success
    return o, chain, robot, plate_scene(o.plate, o.food_types, o.render, o.geometry), look.q


def _lands_on_the_surface(shot, rng, n=100):
    rows, cols = np.nonzero(shot.item >= 0)
    pick = rng.choice(len(rows), size=n, replace=False)
    errors = [np.linalg.norm(pixel_to_base(shot.frame, (cols[k] + 0.5, rows[k] + 0.5)).point
                             - shot.surface[rows[k], cols[k]]) for k in pick]
    return max(errors)


def test_the_wrist_camera_draws_the_plate_from_where_the_arm_holds_it_and_follows_the_arm():
    o, chain, robot, scene, q_look = _plate_and_arm()
    robot.positions = q_look.copy()
    publisher = FakeCameraPublisher.on_arm(robot, scene)
    assert (publisher.colour_topic, publisher.camera_frame) == ("/camera/color/image_raw/compressed",
                                                                "camera_color_frame")
    publisher.publish_once()  # (not serving: drawn, published to nobody)
    first = publisher.last
    assert np.allclose(first.frame.pose, chain.fk(q_look, "camera_color_frame"), atol=1e-12)
    assert np.allclose(first.frame.pose[:3, 3], np.asarray(o.plate.centre) + [0, 0, 0.35], atol=1e-3)
    assert first.frame.info.frame_id == "camera_color_frame"
    # every item is in view, and 100 random pixels on them land within 3 mm of the true surface
    for item in o.plate.items:
        assert first.mask(item.name).sum() > 50, item.name
    assert _lands_on_the_surface(first, np.random.default_rng(0)) < 0.003
    # the arm turns its last joint by 0.5 rad: the camera turns about its own axis with it
    q_turned = q_look + [0, 0, 0, 0, 0, 0, 0.5]
    robot.positions = q_turned.copy()
    publisher.publish_once()
    second = publisher.last
    assert np.allclose(second.frame.pose, chain.fk(q_turned, "camera_color_frame"), atol=1e-12)
    axis_first, axis_second = first.frame.pose[:3, 2], second.frame.pose[:3, 2]
    assert np.allclose(axis_first, axis_second, atol=1e-9)  # (joint 7 turns about the camera's z)
    x1, x2 = first.frame.pose[:3, 0], second.frame.pose[:3, 0]
    assert np.arccos(np.clip(x1 @ x2, -1, 1)) == pytest.approx(0.5, abs=1e-6)
    item = o.plate.items[0].name
    centre = [np.argwhere(s.mask(item)).mean(axis=0) for s in (first, second)]
    assert np.hypot(*(centre[1] - centre[0])) > 20  # the item moved on the picture
    assert _lands_on_the_surface(second, np.random.default_rng(1)) < 0.003
    # where the item truly is does not depend on where the camera is
    both = [s.surface[s.mask(item)].mean(axis=0) for s in (first, second)]
    assert np.allclose(both[0][:2], both[1][:2], atol=0.003)


def test_a_camera_frame_the_chain_does_not_have_is_refused_at_once():
    from empc_core.robots.kinova_gen3 import kinova_gen3

    with pytest.raises((KeyError, ValueError), match="camera_rgb"):
        arm_camera_pose(kinova_gen3(), lambda: np.zeros(7), "camera_rgb")


@pytest.mark.realtime
def test_over_loopback_each_frames_pose_is_where_the_fake_robot_held_its_camera():
    from empc_core.perception.ros2_camera import Ros2Camera, Ros2CameraOptions

    o, chain, robot, scene, q_look = _plate_and_arm()
    robot.positions = q_look.copy()
    url = robot.start()
    publisher = FakeCameraPublisher.on_arm(robot, scene, rate_hz=4.0)
    ros = Ros2Camera(Ros2CameraOptions(url=url, preset="gen3_vision", throttle_ms=0))
    try:
        ros.begin_run()
        publisher.start()
        end = time.monotonic() + 15
        frame = None
        while time.monotonic() < end and frame is None:
            frame = ros.latest()
            time.sleep(0.05)
        assert frame is not None, ros.problem
        assert np.allclose(frame.pose, chain.fk(q_look, "camera_color_frame"), atol=1e-6)
        # the arm moves: a later frame is taken from where it went
        q_moved = q_look + [0.1, 0, 0, 0, 0, 0, 0]
        robot.positions = q_moved.copy()
        target = chain.fk(q_moved, "camera_color_frame")
        end = time.monotonic() + 15
        while time.monotonic() < end:
            frame = ros.latest()
            if frame is not None and np.allclose(frame.pose, target, atol=1e-6):
                break
            time.sleep(0.05)
        assert np.allclose(frame.pose, target, atol=1e-6)
        rows, cols = np.nonzero(frame.depth > 0)
        assert len(rows)  # (the moved view still sees the table)
    finally:
        publisher.close()
        ros.close()
        robot.stop()


def test_fake_robot_camera_looks_at_the_configs_plate_or_says_why_not():
    from empc_core.rehearse.rehearsal import fake_robot_from, wrist_camera_from
    from empc_core.errors import ConfigError
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    config = root / "configs" / "feeding_ros2.yaml"
    fake, _ = fake_robot_from(config, port=0)
    publisher = wrist_camera_from(config, fake, rate_hz=2.0)
    assert publisher.rate_hz == 2.0 and publisher.camera_frame == "camera_color_frame"
    assert [i.name for i in publisher.camera.scene.items] == [i.name for i in fake_plate_items(config)]
    assert np.allclose(publisher.camera.pose(), fake.chain.fk(fake.positions, "camera_color_frame"))
    with pytest.raises(ConfigError, match="needs a run config whose domain it can look at"):
        wrist_camera_from(None, fake)
    with pytest.raises(ConfigError, match="domain 'hair_grooming' gives no camera_scene"):
        wrist_camera_from(root / "configs" / "hair_grooming.yaml", fake)
    with pytest.raises(ConfigError, match="the arm has no frame 'camera_rgb'"):
        wrist_camera_from(config, fake, frame="camera_rgb")


def fake_plate_items(config):
    from empc_core.config import load_run_config
    from empc_feeding.plugin import _feeding

    cfg = load_run_config(config)
    return _feeding.Options.model_validate(cfg.domain.options).plate.items


@pytest.mark.subprocess
@pytest.mark.realtime
def test_the_fake_robot_command_with_camera_publishes_the_wrist_camera():
    import re
    import subprocess
    import sys
    from pathlib import Path

    from empc_core.perception.ros2_camera import Ros2Camera, Ros2CameraOptions
    from empc_core.robots.kinova_gen3 import HOME, kinova_gen3

    root = Path(__file__).resolve().parents[2]
    fake = subprocess.Popen([sys.executable, "-m", "empc_core.cli", "fake-robot", str(root / "configs" / "feeding_ros2.yaml"),
                             "--port", "0", "--camera", "--camera-hz", "4"], cwd=root, stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    ros = None
    try:
        first = fake.stdout.readline() + fake.stdout.readline()
        assert "with a wrist camera at 4 Hz on /camera/color/image_raw/compressed" in first, first
        url = re.search(r"(ws://127\.0\.0\.1:\d+)", first).group(1)
        ros = Ros2Camera(Ros2CameraOptions(url=url, preset="gen3_vision", throttle_ms=0))
        ros.begin_run()
        end, frame = time.monotonic() + 20, None
        while time.monotonic() < end and frame is None:
            frame = ros.latest()
            time.sleep(0.05)
        assert frame is not None, ros.problem
        assert frame.size == (640, 480)
        assert np.allclose(frame.pose, kinova_gen3().fk(np.array(HOME), "camera_color_frame"), atol=1e-6)
        fake.stdin.write("quit\n")
        fake.stdin.flush()
        fake.communicate(timeout=20)
    finally:
        if ros is not None:
            ros.close()
        if fake.poll() is None:
            fake.kill()
