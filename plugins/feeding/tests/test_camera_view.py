"""The robot's picture of an item from the fake camera: the crop, drawn points and angles back
into 3-D, the example estimator on the crop, and the frames a run must not use."""

from __future__ import annotations

import math

import numpy as np
import pytest

from empc_core.perception import (ClassicalSegmenter, ExampleEstimator, ExampleEstimatorOptions, FakeCamera, assess,
                                  project)
from empc_feeding.acquisition import ideal_action
from empc_feeding.camera_scene import overhead_pose, plate_scene
from empc_feeding.camera_view import CameraPerception, CameraViewOptions, FrameUnavailable
from empc_feeding.plugin import _feeding

pytest.importorskip("cv2")


class Clock:
    def __init__(self):
        self.now = 1000.0

    def __call__(self):
        return self.now

    def sleep(self, s):
        self.now += s


def setup(offset=(-0.1, 0.05), plate="thanksgiving"):
    o = _feeding.Options.model_validate({"model": "embodied", "plate": plate})
    clock = Clock()
    camera = FakeCamera(plate_scene(o.plate, o.food_types, o.render, o.geometry),
                        lambda: overhead_pose(o.plate, 0.35, offset), clock=clock)
    estimator = ExampleEstimator(ExampleEstimatorOptions(across=("skewer",)))
    view = CameraPerception(camera, ClassicalSegmenter(), estimator, o.plate, CameraViewOptions(), clock=clock,
                            sleep=clock.sleep)
    return o, camera, view, clock


def top(o, item):
    return o.plate.to_base([item.pose[:2]])[0] + [0.0, 0.0, 0.02]


@pytest.mark.parametrize("offset", [(0.0, 0.0), (-0.1, 0.05)])
def test_a_point_drawn_on_the_crop_reaches_the_base_frame_within_3_mm(offset):
    o, camera, view, _ = setup(offset)
    frame = view.frame()
    for item in o.plate.items:
        crop = view.view(item, frame)
        truth = top(o, item)
        uv, _ = project([truth], frame.pose, frame.info.k)
        drawn = crop.to_crop(uv)[0]
        assert 0 <= drawn[0] < 160 and 0 <= drawn[1] < 160, item.name  # the item is on its crop
        assert crop.mask[int(drawn[1]), int(drawn[0])], item.name
        assert np.linalg.norm(crop.to_base(drawn, 3.0) - truth) < 0.003, item.name


def test_a_drawn_angle_on_the_crop_becomes_the_utensils_rotation():
    o, camera, view, _ = setup()
    frame = view.frame()
    for item in o.plate.items:
        ideal = ideal_action(item, "skewer", o.acquisition)
        crop = view.view(item, frame)
        a = top(o, item)
        b = a + 0.02 * np.array([math.cos(ideal.angle), math.sin(ideal.angle), 0.0])
        uv = crop.to_crop(project(np.vstack([a, b]), frame.pose, frame.info.k)[0])
        image_angle = math.atan2(-(uv[1, 1] - uv[0, 1]), uv[1, 0] - uv[0, 0])
        got = crop.yaw(uv[0], image_angle, a)
        assert abs((got - ideal.angle + math.pi / 2) % math.pi - math.pi / 2) < 0.01, item.name


def test_the_example_estimator_on_the_cameras_crop_finds_the_items_and_the_papers_rule_reads_its_mask():
    o, camera, view, _ = setup()
    frame = view.frame()
    rng = np.random.default_rng(5)
    for item in o.plate.items:
        crop = view.view(item, frame)
        est, action, variance_m2, depth = view.estimate(crop, item.skill, item.skill, rng)
        ideal = ideal_action(item, item.skill, o.acquisition)
        centre = action.points.mean(axis=0)
        assert np.hypot(*(centre - np.asarray(item.pose[:2]))) < 0.006, item.name
        assert 0.30 < depth < 0.45 and variance_m2 > 0
        a = assess(est, 1.0, 0.05, crop.in_mask_px(est.points) if item.skill in ("skewer", "scoop") else None)
        assert a.in_mask in (True, None), item.name
        if item.skill == "skewer" and item.shape == "long":
            assert abs((action.angle - ideal.angle + math.pi / 2) % math.pi - math.pi / 2) < 0.15, item.name


def test_a_stopped_camera_holds_the_run_with_the_reason_and_looks_again_after_continue():
    o, camera, view, clock = setup()
    camera.latest()
    camera.stop()
    clock.now += 3.0
    said = []

    class Control:
        closed = False

        def __init__(self):
            self.polls = 0

        def stop(self, source, reason):
            said.append((source, reason))

        @property
        def stopped(self):
            self.polls += 1
            if self.polls > 3:  # Continue pressed once the camera runs again
                camera.stop(False)
                return False
            return True

    control = Control()
    view.control = lambda: control
    frame = view.frame()
    assert frame.stamp == clock.now  # a new picture, never the old one
    # it waited wait_s = 2 s for a new one first, then held: 3 + 2 s old
    assert said == [("camera", "the newest picture from the fake camera is 5.0 s old (the limit is 1 s): is it running?")]


def test_a_frame_from_before_the_arms_last_motion_is_waited_past():
    o, camera, view, clock = setup()
    camera.latest()
    camera.stop()
    view.moved_at = lambda: 1000.01  # the arm stopped moving just after the last picture
    view.options = CameraViewOptions(wait_s=0.5)  # (not long enough for the picture to go stale as well)
    with pytest.raises(FrameUnavailable, match="was taken before the arm's last motion ended"):
        view.frame()  # (no run: nobody to hold for)
    assert clock.now >= 1000.0 + view.options.wait_s  # it waited first


def test_an_item_not_where_the_layout_says_is_said():
    o, camera, view, _ = setup()
    frame = view.frame()
    moved = o.plate.items[0].model_copy(update={"pose": (-0.2, 0.2, 0.0)})
    with pytest.raises(LookupError, match=r"^the turkey is not where the plate's layout puts it \(nothing found "
                                          r"within 3 cm\)$"):
        view.view(moved, frame)


def test_an_item_the_camera_cannot_find_holds_the_run_and_is_looked_for_again_after_continue():
    o, camera, view, _ = setup()
    moved = o.plate.items[0].model_copy(update={"pose": (-0.2, 0.2, 0.0)})
    with pytest.raises(FrameUnavailable, match=r"the turkey is not where the plate's layout puts it .*: check the "
                                               r"plate and the camera, then press Continue$"):
        view.view(moved)  # (no run: nobody to hold for, and nothing is acted on)
    said, looks = [], []

    class Control:
        closed = False
        polls = 0

        def stop(self, source, reason):
            said.append((source, reason))

        @property
        def stopped(self):
            self.polls += 1
            return self.polls <= 3  # Continue pressed after a while

    control = Control()
    view.control = lambda: control
    real_locate = view.locate

    def locate(frame, item):
        looks.append(frame.stamp)
        return real_locate(frame, moved if len(looks) == 1 else item)  # the first look finds nothing there

    view.locate = locate
    original = o.plate.items[0]
    crop = view.view(original)
    assert len(said) == 1 and said[0][0] == "camera"
    assert said[0][1].endswith("the turkey is not where the plate's layout puts it (nothing found within 3 cm): "
                               "check the plate and the camera, then press Continue")
    assert len(looks) == 2 and crop.mask.any()  # looked for again on a frame after Continue, and found


def test_the_crop_answers_as_a_drawn_crop_does_in_plate_coordinates():
    o, camera, view, _ = setup()
    frame = view.frame()
    for item in o.plate.items:
        crop = view.view(item, frame)
        assert crop.surface_z == pytest.approx(o.plate.centre[2] + 0.02, abs=0.0015)  # the 1 mm depth steps
        centre = np.array([item.pose[:2]])
        px = crop.to_px(centre)
        assert np.allclose(crop.from_px(px), centre, atol=0.002)
        assert crop.in_mask(centre).all() and not crop.in_mask(centre + [0.0, 0.2]).any()
        ideal = ideal_action(item, "skewer", o.acquisition)
        back = crop.angle_from_image(crop.angle_to_image(ideal.angle))
        assert abs((back - ideal.angle + math.pi / 2) % math.pi - math.pi / 2) < 0.01


def test_the_plate_around_the_item_comes_from_the_same_frame_with_the_item_outlined():
    from empc_feeding.camera_view import plate_context

    o, camera, view, _ = setup()
    frame = view.frame()
    item = o.plate.item("carrots")
    crop = view.view(item, frame)
    image = plate_context(crop, o.plate)
    assert image.shape == (320, 320, 3) and image.dtype == np.uint8
    yellow = np.all(image == (255, 213, 0), axis=-1)
    assert yellow.sum() > 100  # the outline
    rows, cols = np.nonzero(yellow)
    # the outline is round the carrots: where the carrots' colour is on the context picture
    carrot = np.all(image == o.food_types["carrots"].colour, axis=-1)
    cr, cc = np.nonzero(carrot)
    assert abs(rows.mean() - cr.mean()) < 6 and abs(cols.mean() - cc.mean()) < 6
