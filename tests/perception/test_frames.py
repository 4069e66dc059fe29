"""Frames a run must not use, said in words; the perception kinds in the registry."""

from __future__ import annotations

import numpy as np
import pytest

from empc_core.perception import CameraInfo, Frame, frame_problem
from empc_core.plugins import get_registry

INFO = CameraInfo.pinhole(4, 3, 2.0, 2.0, 1.5, 1.0)


def frame(stamp=100.0, colour=None, depth=None, info=INFO):
    colour = np.zeros((3, 4, 3), np.uint8) if colour is None else colour
    depth = np.ones((3, 4), np.float32) if depth is None else depth
    return Frame(colour, depth, info, np.eye(4), stamp)


@pytest.mark.parametrize("f, moved_at, reason", [
    (None, None, "no picture from the wrist camera yet"),
    (frame(stamp=98.0), None, "the newest picture from the wrist camera is 2.0 s old (the limit is 1 s): is it running?"),
    (frame(stamp=99.5), 99.8, "the newest picture from the wrist camera was taken before the arm's last motion ended"),
    (frame(colour=np.zeros((3, 4), np.uint8)), None,
     "the picture from the wrist camera is not an RGB image (shape (3, 4), uint8)"),
    (frame(depth=np.ones((2, 4), np.float32)), None,
     "the depth from the wrist camera is not aligned to its colour image (depth 4x2, colour 4x3)"),
    (frame(info=CameraInfo.pinhole(8, 6, 2.0, 2.0, 1.5, 1.0)), None,
     "the camera info of the wrist camera is for 8x6 images, the picture is 4x3"),
    (frame(stamp=99.5), 99.0, ""),
])
def test_a_frame_the_run_must_not_use_says_why(f, moved_at, reason):
    assert frame_problem(f, 100.0, 1.0, moved_at, "the wrist camera") == reason


def test_the_record_of_a_frame_names_it_by_stamp_size_and_digest():
    a, b = frame(), frame(colour=np.full((3, 4, 3), 1, np.uint8))
    assert a.record()["width"] == 4 and a.record()["height"] == 3 and a.record()["stamp"] == 100.0
    assert a.digest() == frame().digest() != b.digest() and len(a.digest()) == 64


def test_camera_info_from_a_rosbridge_message():
    msg = {"header": {"frame_id": "camera_color_optical_frame"}, "width": 640, "height": 480,
           "k": [615.0, 0.0, 320.0, 0.0, 616.0, 240.0, 0.0, 0.0, 1.0]}
    info = CameraInfo.from_message(msg)
    assert (info.width, info.height, info.frame_id) == (640, 480, "camera_color_optical_frame")
    assert info.k[1, 1] == 616.0 and info.k[0, 2] == 320.0


def test_the_perception_kinds_are_registered_with_their_built_ins():
    reg = get_registry()
    assert reg.names("camera") == ["fake", "ros2"]
    assert reg.names("segmenter") == ["classical"]
    assert reg.names("skill_estimator") == ["example", "simulated"]
    assert reg.get("skill_estimator", "simulated").factory.needs_truth is True
    est = reg.create("skill_estimator", "example", {"dropout": 0.5})
    assert est.options.dropout == 0.5
