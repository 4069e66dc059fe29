"""The fake camera's frames against what its scene truly holds: back-projected pixels land on the
true surface, the classical segmenter finds the true masks."""

from __future__ import annotations

import numpy as np
import pytest

from empc_core.perception import ClassicalSegmenter, FakeCamera, mask_iou, pixel_to_base, frame_problem
from empc_feeding.camera_scene import overhead_pose, plate_scene
from empc_feeding.domain import FeedingOptions

PLATES = ["thanksgiving", "fruit_salad"]


def _options(plate: str) -> FeedingOptions:
    from empc_feeding.plugin import _feeding

    return _feeding.Options.model_validate({"model": "embodied", "plate": plate})


def camera_for(plate: str, pose) -> tuple[FakeCamera, FeedingOptions]:
    o = _options(plate)
    scene = plate_scene(o.plate, o.food_types, o.render, o.geometry)
    return FakeCamera(scene, lambda: pose(o.plate)), o


@pytest.mark.parametrize("offset", [(0.0, 0.0), (-0.12, 0.08)])  # from straight above, and tilted
def test_100_random_pixels_in_items_back_project_within_3_mm_of_the_true_surface(offset):
    camera, o = camera_for("thanksgiving", lambda plate: overhead_pose(plate, 0.35, offset))
    shot = camera.capture()
    rng = np.random.default_rng(30)
    rows, cols = np.nonzero(shot.item >= 0)
    assert rows.size > 1000
    errors = []
    for k in rng.choice(rows.size, 100, replace=False):
        i, j = rows[k], cols[k]
        got = pixel_to_base(shot.frame, (j + 0.5, i + 0.5)).point
        errors.append(np.linalg.norm(got - shot.surface[i, j]))
        # the true point lies on the item's top
        assert shot.surface[i, j][2] == pytest.approx(o.plate.centre[2] + 0.02, abs=1e-9)
    assert max(errors) < 0.003


def test_a_frame_shows_the_items_where_the_plate_says_they_are():
    camera, o = camera_for("thanksgiving", overhead_pose)
    shot = camera.capture()
    for item in o.plate.items:
        mask = shot.mask(item.name)
        rows, cols = np.nonzero(mask)
        centre = shot.surface[rows, cols].mean(axis=0)  # the mean of the item's true top points
        expected = np.asarray(o.plate.to_base([item.pose[:2]])[0])
        assert np.hypot(*(centre[:2] - expected[:2])) < 0.004, item.name


@pytest.mark.parametrize("plate", PLATES)
@pytest.mark.parametrize("offset", [(0.0, 0.0), (-0.1, -0.05)])
def test_the_classical_segmenter_finds_every_item_with_iou_at_least_0_9(plate, offset):
    camera, o = camera_for(plate, lambda p: overhead_pose(p, 0.35, offset))
    shot = camera.capture()
    segments = ClassicalSegmenter().segment(shot.frame)
    assert len(segments) == len(o.plate.items)
    for item in o.plate.items:
        truth = shot.mask(item.name)
        best = max(mask_iou(s.mask, truth) for s in segments)
        assert best >= 0.9, (plate, item.name, best)


def test_a_stopped_camera_keeps_its_last_frame_which_goes_stale():
    now = [1000.0]
    camera, o = camera_for("thanksgiving", overhead_pose)
    camera.clock = lambda: now[0]
    first = camera.latest()
    camera.stop()
    now[0] += 5.0
    assert camera.latest() is first
    assert frame_problem(camera.latest(), now[0], 1.0, camera="the wrist camera") == (
        "the newest picture from the wrist camera is 5.0 s old (the limit is 1 s): is it running?")
    camera.stop(False)
    assert camera.latest().stamp == now[0]


def test_a_picture_drawn_while_the_camera_moved_is_stamped_when_its_pose_was_read():
    o = _options("thanksgiving")
    scene = plate_scene(o.plate, o.food_types, o.render, o.geometry)
    still, moved = overhead_pose(o.plate, 0.35), overhead_pose(o.plate, 0.35, (0.01, 0.0))
    times = iter([10.0, 12.5, 20.0, 22.5])  # (the clock is read before the pose and after the drawing)
    poses = iter([still, still, still, moved])  # (the pose is read before and after the drawing)
    camera = FakeCamera(scene, lambda: next(poses), clock=lambda: next(times))
    first = camera.capture()
    assert first.frame.stamp == 12.5 and np.array_equal(first.frame.pose, still)  # still: when drawn
    second = camera.capture()
    assert second.frame.stamp == 20.0 and np.array_equal(second.frame.pose, still)  # moved: when its pose was read
    # so a run that needs a picture taken after a motion that ended at 21 s refuses it
    assert "before the arm's last motion ended" in frame_problem(second.frame, 22.6, 5.0, 21.0, "the camera")
