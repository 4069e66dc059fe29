"""The crop image, its mask and the pixel mapping."""

import math

import numpy as np
import pytest

from empc_feeding.geometry import inside_shape, to_item_frame


def test_crop_size_and_dtype(thanksgiving):
    crop = thanksgiving.crops["turkey"]
    n = thanksgiving.options.render.crop_px
    assert crop.image.shape == (n, n, 3) and crop.image.dtype == np.uint8
    assert crop.mask.shape == (n, n) and crop.mask.dtype == bool
    assert not crop.image.flags.writeable


def test_mapping_round_trips_within_a_pixel(thanksgiving):
    crop = thanksgiving.crops["green_beans"]
    rng = np.random.default_rng(0)
    points = crop.centre + rng.uniform(-0.05, 0.05, (50, 2))
    pixels = crop.to_px(points)
    assert np.allclose(crop.from_px(pixels), points, atol=1e-12)
    # Rounding to whole pixels moves a point by at most one pixel's size.
    back = crop.from_px(np.floor(pixels) + 0.5)
    assert np.max(np.abs(back - points)) <= 1.0 / crop.px_per_m


def test_image_axes_up_is_plus_x_left_is_plus_y(thanksgiving):
    crop = thanksgiving.crops["turkey"]
    n, ppm = crop.mask.shape[0], crop.px_per_m
    assert crop.to_px([crop.centre]).tolist() == [[n / 2, n / 2]]
    up, left = crop.to_px([crop.centre + [0.01, 0.0], crop.centre + [0.0, 0.01]])
    assert up.tolist() == pytest.approx([n / 2, n / 2 - 0.01 * ppm])
    assert left.tolist() == pytest.approx([n / 2 - 0.01 * ppm, n / 2])


@pytest.mark.parametrize("theta", [0.0, 0.4, math.pi / 2, 2.5, -1.0])
def test_image_angles_count_from_image_right_counter_clockwise_on_screen(thanksgiving, theta):
    crop = thanksgiving.crops["turkey"]
    a, b = crop.to_px([crop.centre, crop.centre + 0.01 * np.array([math.cos(theta), math.sin(theta)])])
    on_screen = math.atan2(-(b[1] - a[1]), b[0] - a[0])  # v grows downwards
    assert math.cos(crop.angle_to_image(theta) - on_screen) == pytest.approx(1.0)
    assert math.cos(crop.angle_from_image(crop.angle_to_image(theta)) - theta) == pytest.approx(1.0)


def test_item_colour_at_centre_plate_colour_at_corner(thanksgiving):
    item = thanksgiving.plate.item("noodles")  # at the plate's centre: every corner is on the plate
    crop = thanksgiving.crops["noodles"]
    n = crop.mask.shape[0]
    assert crop.image[n // 2, n // 2].tolist() == list(thanksgiving.options.food_types[item.food].colour)
    assert crop.image[0, 0].tolist() == list(thanksgiving.options.render.plate_colour)
    assert np.hypot(*crop.from_px([[0.5, 0.5]])[0]) <= thanksgiving.plate.radius


def test_table_colour_beyond_the_rim(thanksgiving):
    crop = thanksgiving.crops["turkey"]  # near the plate's +x edge: its crop's top corners are off it
    assert np.hypot(*crop.from_px([[0.5, 0.5]])[0]) > thanksgiving.plate.radius
    assert crop.image[0, 0].tolist() == list(thanksgiving.options.render.table_colour)


def test_mask_is_the_item_footprint(thanksgiving):
    item = thanksgiving.plate.item("green_beans")
    crop = thanksgiving.crops["green_beans"]
    rows, cols = np.nonzero(crop.mask)
    centres = crop.from_px(np.column_stack((cols + 0.5, rows + 0.5)))
    assert inside_shape(to_item_frame(centres, item.pose), item.shape, item.size, thanksgiving.options.geometry).all()
    # The footprint's area in pixels matches the capsule's area.
    length, width = item.size
    area_px = (width * (length - width) + math.pi * width**2 / 4) * crop.px_per_m**2
    assert crop.mask.sum() == pytest.approx(area_px, rel=0.03)


def test_in_mask_at_the_centre_beside_the_item_and_off_the_crop(thanksgiving):
    item = thanksgiving.plate.item("green_beans")
    crop = thanksgiving.crops["green_beans"]
    yaw = item.pose[2]
    across = np.array([-math.sin(yaw), math.cos(yaw)])
    points = [crop.centre, crop.centre + 0.01 * across, crop.centre + [1.0, 0.0]]
    assert crop.in_mask(points).tolist() == [True, False, False]


def test_the_plate_picture_shows_every_item_and_rings_the_one_asked_about(thanksgiving):
    from empc_feeding.render import render_plate

    options = thanksgiving.options
    plate = thanksgiving.plate
    turkey = plate.item("turkey")
    image = render_plate(plate, options.food_types, options.render, options.geometry, highlight=turkey, size_px=320)
    assert image.shape == (320, 320, 3) and image.dtype == np.uint8
    colours = {tuple(c) for c in image.reshape(-1, 3)}
    for item in plate.items:
        assert tuple(options.food_types[item.food].colour) in colours, item.name
    ring = (image == (255, 213, 0)).all(axis=2)
    rows, cols = np.nonzero(ring)
    # The ring's centre is the turkey's pixel: image up is the plate's +x, image left its +y.
    px_per_m = 320 / (2.15 * plate.radius)
    x, y = turkey.pose[:2]
    assert cols.mean() == pytest.approx(160 - y * px_per_m, abs=2.0)
    assert rows.mean() == pytest.approx(160 - x * px_per_m, abs=2.0)
    plain = render_plate(plate, options.food_types, options.render, options.geometry)
    assert not (plain == (255, 213, 0)).all(axis=2).any()
