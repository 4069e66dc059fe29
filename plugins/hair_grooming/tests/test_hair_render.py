import numpy as np


def test_image_and_pixel_round_trip(hair_domain):
    head = hair_domain.head
    for name, section in head.sections.items():
        view = hair_domain.views[name]
        assert view.image.shape == (160, 160, 3) and view.image.dtype == np.uint8
        theta = section.theta + np.linspace(-1, 1, 5) * section.half_theta * 0.9
        phi = section.phi + np.linspace(1, -1, 5) * section.half_phi * 0.9
        points = head.point(theta, phi)
        px = view.to_px(points)
        assert np.all((px >= 0) & (px <= 160))
        assert np.allclose(view.from_px(px), points, atol=1e-9)
        # the section's centre is highlighted, a corner is background
        u, v = view.to_px(head.point(section.theta, section.phi))[0].astype(int)
        assert tuple(view.image[v, u]) != tuple(view.image[0, 0])


def test_pixel_off_the_head_maps_to_nothing(hair_domain):
    view = hair_domain.views["crown"]
    assert np.all(np.isnan(view.from_px([[0.0, 0.0]])))
