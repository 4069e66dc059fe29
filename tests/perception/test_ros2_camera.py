"""The ros2 camera: decoding the images rosbridge sends, /tf, and the fake robot's camera over
loopback (colour, aligned depth, K and pose arrive as rendered; a camera that stops goes stale;
an encoding it cannot read is said)."""

from __future__ import annotations

import base64
import math
import struct
import time

import numpy as np
import pytest

from empc_core.perception import FakeCamera, frame_problem, pixel_to_base
from empc_core.perception.fake_camera_node import FakeCameraPublisher, transform_msg
from empc_core.perception.ros2_camera import Ros2Camera, Ros2CameraOptions, TfBuffer, decode_colour, decode_depth

cv2 = pytest.importorskip("cv2")


def b64(data: bytes) -> str:
    return base64.b64encode(data).decode("ascii")


def test_16uc1_depth_is_millimetres_and_32fc1_metres():
    mm = np.array([[0, 500], [1234, 65535]], dtype="<u2")
    got = decode_depth({"height": 2, "width": 2, "encoding": "16UC1", "data": b64(mm.tobytes())}, "sensor_msgs/msg/Image")
    assert np.allclose(got, [[0.0, 0.5], [1.234, 65.535]])
    m = np.array([[0.25, np.nan], [1.5, 2.0]], dtype="<f4")
    got = decode_depth({"height": 2, "width": 2, "encoding": "32FC1", "data": b64(m.tobytes())}, "sensor_msgs/msg/Image")
    assert got.tolist() == [[0.25, 0.0], [1.5, 2.0]]  # NaN: no depth


def test_compressed_depth_16uc1():
    mm = np.array([[0, 700], [800, 900]], dtype=np.uint16)
    ok, png = cv2.imencode(".png", mm)
    data = struct.pack("<iff", 0, 0.0, 0.0) + png.tobytes()
    got = decode_depth({"format": "16UC1; compressedDepth png", "data": b64(data)}, "sensor_msgs/msg/CompressedImage")
    assert np.allclose(got, [[0.0, 0.7], [0.8, 0.9]])


@pytest.mark.parametrize("msg, kind, reason", [
    ({"height": 1, "width": 1, "encoding": "mono8", "data": b64(b"\x01")}, "sensor_msgs/msg/Image",
     "the depth image's encoding is 'mono8'; 16UC1 [mm] or 32FC1 [m] is needed"),
    ({"format": "png", "data": b64(b"x")}, "sensor_msgs/msg/CompressedImage",
     "the depth image's format is 'png'; a compressedDepth image is needed"),
    ({"height": 2, "width": 2, "encoding": "16UC1", "data": b64(b"\x00\x00")}, "sensor_msgs/msg/Image",
     "the depth image has 1 values, 4 are needed for 2x2"),
])
def test_a_depth_image_the_run_cannot_read_says_why(msg, kind, reason):
    with pytest.raises(ValueError) as err:
        decode_depth(msg, kind)
    assert str(err.value) == reason


def test_colour_png_and_raw_bgr8():
    rgb = np.zeros((2, 3, 3), np.uint8)
    rgb[0, 0] = (255, 0, 0)
    ok, png = cv2.imencode(".png", rgb[:, :, ::-1])
    assert np.array_equal(decode_colour({"format": "png", "data": b64(png.tobytes())}, "sensor_msgs/msg/CompressedImage"), rgb)
    bgr = {"height": 2, "width": 3, "encoding": "bgr8", "step": 9, "data": b64(rgb[:, :, ::-1].tobytes())}
    assert np.array_equal(decode_colour(bgr, "sensor_msgs/msg/Image"), rgb)
    with pytest.raises(ValueError, match="the colour image's encoding is 'yuv422'; rgb8 or bgr8 is needed"):
        decode_colour({**bgr, "encoding": "yuv422"}, "sensor_msgs/msg/Image")


def test_tf_chains_static_and_moving_links_at_the_images_time():
    tf = TfBuffer()
    lift = np.eye(4)
    lift[2, 3] = 0.5
    turn = np.eye(4)
    turn[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]  # 90° about z
    tf.add(transform_msg(lift, "base_link", "tool", 10.0), static=False)
    later = lift.copy()
    later[0, 3] = 0.1
    tf.add(transform_msg(later, "base_link", "tool", 11.0), static=False)
    tf.add(transform_msg(turn, "tool", "camera_color_optical_frame", 0.0), static=True)
    pose, why = tf.lookup("base_link", "camera_color_optical_frame", 10.02, 0.1)
    assert why == "" and np.allclose(pose, lift @ turn)
    pose, _ = tf.lookup("base_link", "camera_color_optical_frame", 10.97, 0.1)
    assert np.allclose(pose, later @ turn)
    assert tf.lookup("base_link", "camera_color_optical_frame", 12.0, 0.1)[1] == (
        "no pose of tool within 0.1 s of the picture's time on /tf (nearest 1.00 s away)")
    assert tf.lookup("base_link", "elsewhere", 10.0, 0.1)[1] == (
        "/tf does not connect elsewhere to base_link (nothing gives the parent of elsewhere)")


def test_presets_fill_the_names_and_an_unknown_preset_is_refused():
    o = Ros2CameraOptions(preset="gen3_vision")
    assert (o.colour_topic, o.depth_topic, o.info_topic, o.camera_frame) == (
        "/camera/color/image_raw/compressed", "/camera/depth_registered/image_rect", "/camera/color/camera_info",
        "camera_color_frame")
    assert Ros2CameraOptions(preset="realsense", depth_topic="/d").depth_topic == "/d"
    with pytest.raises(ValueError, match=r"preset 'zed' is not one of \['gen3_vision', 'realsense'\]"):
        Ros2CameraOptions(preset="zed")
    with pytest.raises(ValueError, match="without a preset give colour_topic, colour_type, depth_topic"):
        Ros2CameraOptions(preset=None)


def _served():
    from empc_core.rehearse.fake_robot import FakeRobot, FakeRobotOptions
    from empc_feeding.camera_scene import overhead_pose, plate_scene
    from empc_feeding.plugin import _feeding
    from empc_core.robots.kinova_gen3 import HOME, kinova_gen3

    o = _feeding.Options.model_validate({"model": "embodied", "plate": "thanksgiving"})
    robot = FakeRobot(kinova_gen3(), HOME, FakeRobotOptions(port=0, watchdog_s=0))
    url = robot.start()
    camera = FakeCamera(plate_scene(o.plate, o.food_types, o.render, o.geometry),
                        lambda: overhead_pose(o.plate, 0.35, (-0.1, 0.05)))
    return robot, camera, url


def _wait(fn, limit=15.0):
    end = time.monotonic() + limit
    while time.monotonic() < end:
        value = fn()
        if value:
            return value
        time.sleep(0.05)
    return fn()


def test_a_ctrl_c_while_the_camera_unsubscribes_still_closes_its_connection():
    # (the interpreter's exit after it must find no subscription reading images: empc study
    # returns normally after a second Ctrl-C)
    class Factory:
        _stop = False

    class Ros:
        factory, closed = Factory(), 0

        def close(self, timeout):
            self.closed += 1

    class Topic:
        def __init__(self, raises):
            self.raises, self.unsubscribed = raises, False

        def unsubscribe(self):
            self.unsubscribed = True
            if self.raises:
                raise KeyboardInterrupt

    camera, ros = Ros2Camera(), Ros()
    camera._ros, camera._topics = ros, [Topic(False), Topic(True), Topic(False)]
    with pytest.raises(KeyboardInterrupt):
        camera.close()
    assert ros.closed == 1 and ros.factory._stop and camera._ros is None and camera._topics == []
    assert "the run ended" in camera.problem
    camera.close()  # idempotent
    assert ros.closed == 1


@pytest.mark.realtime
def test_the_fake_robots_camera_over_rosbridge_arrives_as_rendered():
    robot, camera, url = _served()
    publisher = FakeCameraPublisher(robot, camera, rate_hz=4.0)
    ros = Ros2Camera(Ros2CameraOptions(url=url, preset="realsense", throttle_ms=0))
    try:
        ros.begin_run()
        publisher.start()
        frame = _wait(ros.latest)
        assert frame is not None, ros.problem
        shot = next(s for s in [publisher.last] if s is not None)
        # a later frame may have been rendered meanwhile: compare with the one of the same stamp
        assert frame.stamp == pytest.approx(shot.frame.stamp, abs=1e-6) or frame.stamp < shot.frame.stamp
        assert np.array_equal(frame.info.k, shot.frame.info.k) and frame.size == (640, 480)
        assert np.allclose(frame.pose, shot.frame.pose, atol=1e-9)
        assert np.array_equal(frame.colour, shot.frame.colour)  # PNG: lossless; the scene is still
        assert np.allclose(frame.depth, shot.frame.depth, atol=1e-6)
        # a pixel on an item through the received frame lands on the true surface
        rows, cols = np.nonzero(shot.item >= 0)
        i, j = rows[len(rows) // 2], cols[len(cols) // 2]
        assert np.linalg.norm(pixel_to_base(frame, (j + 0.5, i + 0.5)).point - shot.surface[i, j]) < 0.003
        # the camera stops: within the limit the newest frame is too old to use
        publisher.stop_publishing()
        time.sleep(1.2)
        last = ros.latest()
        assert frame_problem(last, time.time(), 1.0, camera="the wrist camera").startswith(
            "the newest picture from the wrist camera is ")
    finally:
        publisher.close()
        ros.close()
        robot.stop()


@pytest.mark.realtime
def test_a_depth_encoding_the_camera_cannot_read_gives_no_frame_and_says_why():
    robot, camera, url = _served()
    publisher = FakeCameraPublisher(robot, camera, rate_hz=4.0, depth_encoding="mono8")
    ros = Ros2Camera(Ros2CameraOptions(url=url, preset="realsense", throttle_ms=0))
    try:
        ros.begin_run()
        publisher.start()
        assert _wait(lambda: ros.problem.startswith("cannot read"))
        assert ros.latest() is None
        assert ros.problem == ("cannot read /camera/camera/aligned_depth_to_color/image_raw: the depth image's "
                               "encoding is 'mono8'; 16UC1 [mm] or 32FC1 [m] is needed")
    finally:
        publisher.close()
        ros.close()
        robot.stop()
