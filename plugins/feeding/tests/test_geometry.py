"""Item shapes, item frames and angles modulo π."""

import math

import numpy as np
import pytest

from empc_feeding.geometry import GeometryOptions, inside_shape, to_item_frame, wrap_angle

LOBES = GeometryOptions(irregular_lobes=5, irregular_lobe_depth=0.2)
SIZE = (0.06, 0.02)  # [m]


def test_item_frame_rotates_and_translates():
    local = to_item_frame([[1.0, 2.0 + 0.03]], (1.0, 2.0, math.pi / 2))
    assert local[0].tolist() == pytest.approx([0.03, 0.0])


@pytest.mark.parametrize("shape", ["round", "square", "long", "irregular"])
def test_centre_inside_and_far_point_outside(shape):
    hits = inside_shape([[0.0, 0.0], [0.0, 0.02], [0.05, 0.0]], shape, SIZE, LOBES)
    assert hits.tolist() == [True, False, False]


def test_square_corner_is_in_the_square_only():
    corner = [[0.029, 0.0095]]
    assert inside_shape(corner, "square", SIZE, LOBES)[0]
    for shape in ("round", "long", "irregular"):
        assert not inside_shape(corner, shape, SIZE, LOBES)[0]


def test_long_is_a_capsule():
    # Along the axis the capsule reaches the full half length; its end is rounded.
    assert inside_shape([[0.0299, 0.0]], "long", SIZE, LOBES)[0]
    assert not inside_shape([[0.0299, 0.009]], "long", SIZE, LOBES)[0]
    assert inside_shape([[0.015, 0.0099]], "long", SIZE, LOBES)[0]


def test_irregular_has_dents_between_lobes():
    tip = [[0.0299, 0.0]]  # phi = 0: a lobe touches the ellipse
    dent_angle = math.pi / 5  # between two of the five lobes
    dent = [[0.029 * math.cos(dent_angle), 0.0095 * math.sin(dent_angle)]]
    assert inside_shape(tip, "irregular", SIZE, LOBES)[0]
    assert inside_shape(dent, "round", SIZE, LOBES)[0] and not inside_shape(dent, "irregular", SIZE, LOBES)[0]


def test_scale_shrinks_about_the_centre():
    point = [[0.02, 0.0]]
    assert inside_shape(point, "square", SIZE, LOBES, scale=1.0)[0]
    assert not inside_shape(point, "square", SIZE, LOBES, scale=0.6)[0]


def test_unknown_shape_is_an_error():
    with pytest.raises(ValueError, match="unknown shape 'oval'"):
        inside_shape([[0.0, 0.0]], "oval", SIZE, LOBES)


def test_wrap_angle_is_modulo_pi():
    assert wrap_angle(math.pi + 0.1) == pytest.approx(0.1)
    assert wrap_angle(-math.pi / 2 - 0.1) == pytest.approx(math.pi / 2 - 0.1)
    assert wrap_angle(3.0, 2 * math.pi) == pytest.approx(3.0)
    assert np.allclose(wrap_angle(np.array([0.0, math.pi])), [0.0, 0.0])
