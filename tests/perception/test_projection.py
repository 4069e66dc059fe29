"""Back-projection of drawn pixels through aligned depth, K and the camera pose, by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from empc_core.perception import CameraInfo, Frame, NoDepth, drawn_angle_to_yaw, look_at, pixel_to_base, project
from empc_core.perception.projection import back_project, nearest_depth

INFO = CameraInfo.pinhole(640, 480, 500.0, 500.0, 319.5, 239.5, "camera_color_optical_frame")
DOWN = look_at((0.5, 0.0, 0.5), (0.5, 0.0, 0.0), up=(1.0, 0.0, 0.0))  # straight down, image up = base +x


def frame(depth_value=0.4, pose=DOWN) -> Frame:
    depth = np.full((480, 640), depth_value, dtype=np.float32)
    return Frame(np.zeros((480, 640, 3), np.uint8), depth, INFO, pose, 100.0)


def test_the_looking_down_pose_by_hand():
    # optical z down, optical y (image down) = base -x, optical x (image right) = base -y
    assert np.allclose(DOWN[:3, :3], [[0, -1, 0], [-1, 0, 0], [0, 0, -1]])


@pytest.mark.parametrize("pixel, expected", [
    ((320.0, 240.0), (0.5, 0.0, 0.1)),     # the principal point: straight below, 0.4 m down
    ((370.0, 240.0), (0.5, -0.04, 0.1)),   # 50 px right: 50/500 · 0.4 m = 4 cm towards base -y
    ((320.0, 190.0), (0.54, 0.0, 0.1)),    # 50 px up: 4 cm towards base +x
    ((270.0, 290.0), (0.46, 0.04, 0.1)),
])
def test_a_pixel_back_projects_to_the_point_computed_by_hand(pixel, expected):
    got = pixel_to_base(frame(), pixel)
    assert np.allclose(got.point, expected, atol=1e-12)
    assert got.depth_m == pytest.approx(0.4) and got.offset_px == pytest.approx(0.0)


def test_the_pixel_convention_half_a_pixel_from_k():
    # tablet pixel (u, v) = (0.5, 0.5) is the centre of column 0, row 0: K's u = 0, v = 0
    cam = back_project([[0.5, 0.5]], [2.0], INFO.k)[0]
    assert np.allclose(cam, [(0 - 319.5) / 500 * 2.0, (0 - 239.5) / 500 * 2.0, 2.0])


def test_project_inverts_back_projection_for_a_tilted_camera():
    pose = look_at((0.2, 0.3, 0.6), (0.55, -0.05, 0.02), up=(1.0, 0.0, 0.0))
    f = frame(pose=pose)
    rng = np.random.default_rng(3)
    pixels = rng.uniform([0, 0], [640, 480], (20, 2))
    depths = rng.uniform(0.2, 1.0, 20)
    points = back_project(pixels, depths, INFO.k) @ pose[:3, :3].T + pose[:3, 3]
    back, z = project(points, pose, INFO.k)
    assert np.allclose(back, pixels) and np.allclose(z, depths)
    assert f.size == (640, 480)


def test_a_pixel_without_depth_takes_the_nearest_valid_one_within_the_radius():
    f = frame()
    f.depth[230:251, 310:331] = 0.0  # no depth around the drawn pixel ...
    f.depth[240, 321] = 0.5          # 1 px right
    f.depth[239, 319] = 0.6          # diagonal: farther
    f.depth[240, 317] = 0.7          # 3 px left: as far as the radius
    got = pixel_to_base(f, (320.5, 240.5), radius_px=3)
    assert got.depth_pixel == (321, 240) and got.depth_m == pytest.approx(0.5) and got.offset_px == pytest.approx(1.0)
    # the drawn pixel's own ray at the neighbour's depth: 0.5 m down from 0.5 m; (320.5, 240.5) is
    # half a pixel right of and below K's centre: 0.5/500 · 0.5 m = 0.5 mm towards base -y and -x
    assert np.allclose(got.point, [0.4995, -0.0005, 0.0], atol=1e-12)


def test_no_depth_within_the_radius_asks_again_and_says_why():
    f = frame()
    f.depth[230:251, 310:331] = np.nan
    with pytest.raises(NoDepth, match=r"^the camera measured no depth within 3 px of the point \(320, 240\); "
                                      r"please choose a spot nearby$"):
        pixel_to_base(f, (320.5, 240.5), radius_px=3)
    assert nearest_depth(f.depth, (320.5, 240.5), 12)[1] == (320, 229)  # the first valid ring, reading order first


def test_a_point_off_the_picture_is_refused():
    with pytest.raises(NoDepth, match=r"not on the 640x480 picture"):
        pixel_to_base(frame(), (700.0, 10.0))


@pytest.mark.parametrize("image_angle, yaw", [
    (math.pi / 2, 0.0),             # up on the screen: base +x
    (0.0, -math.pi / 2),            # right on the screen: base -y (a line: -π/2 ≡ π/2)
    (math.pi / 4, -math.pi / 4),    # up and to the right: +x and -y
    (3 * math.pi / 4, math.pi / 4),
    (-math.pi / 2, 0.0),            # down is the same line as up
])
def test_a_drawn_angle_becomes_the_utensils_rotation_on_the_plate(image_angle, yaw):
    f = frame()
    p = pixel_to_base(f, (320.0, 240.0)).point
    assert drawn_angle_to_yaw(f, (320.0, 240.0), image_angle, p) == pytest.approx(yaw, abs=1e-9)


def test_a_drawn_angle_on_a_tilted_view_recovers_the_line_on_the_plate():
    pose = look_at((0.25, 0.2, 0.55), (0.5, 0.0, 0.0), up=(1.0, 0.0, 0.0))
    f = frame(pose=pose)
    for yaw in (-1.2, -0.3, 0.0, 0.7, 1.5):
        a = np.array([0.5, 0.0, 0.0])
        b = a + 0.03 * np.array([math.cos(yaw), math.sin(yaw), 0.0])
        (ua, va), (ub, vb) = project(np.vstack([a, b]), pose, INFO.k)[0]
        image_angle = math.atan2(-(vb - va), ub - ua)  # counter-clockwise on the screen, v down
        got = drawn_angle_to_yaw(f, (ua, va), image_angle, a, step_px=2.0)
        assert math.isclose((got - yaw + math.pi / 2) % math.pi - math.pi / 2, 0.0, abs_tol=2e-3)
