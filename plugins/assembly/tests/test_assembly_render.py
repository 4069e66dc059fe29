import numpy as np

from empc_assembly.render import render_view
from empc_assembly.scene import Scene


def test_pixel_round_trip_and_orientation(make_domain):
    d = make_domain()
    part = d.scene.part("peg_1")
    view = render_view(d.scene, part.hole_xy, d.options.render)
    assert view.image.shape == (160, 160, 3) and view.image.dtype == np.uint8
    pts = np.array([[0.5, 0.0], [0.51, -0.07], [0.49, -0.06]])
    assert np.allclose(view.from_px(view.to_px(pts)), pts)
    assert np.allclose(view.to_px(part.hole_xy), [[80, 80]])
    u, v = view.to_px([part.hole_xy + [0.01, 0.0]])[0]  # +x is image up
    assert v < 80 and abs(u - 80) < 1e-9
    u, v = view.to_px([part.hole_xy + [0.0, 0.01]])[0]  # +y is image left
    assert u < 80


def test_image_shows_hole_part_and_outline(make_domain):
    d = make_domain()
    o = d.options
    part = d.scene.part("peg_1")
    view = render_view(d.scene, part.hole_xy, o.render)
    assert tuple(view.image[80, 80]) == tuple(o.fixture.hole_colour)
    assert tuple(view.image[2, 2]) == tuple(o.fixture.colour)
    seated = render_view(d.scene, part.hole_xy, o.render, parts={"peg_1": np.r_[part.hole_xy, 0.0]},
                         outline=("peg_1", part.hole_xy + [0.0, 0.02], 0.0))
    assert tuple(seated.image[80, 80]) == tuple(part.kind.colour)
    colours = seated.image.reshape(-1, 3)
    assert np.any(np.all(colours == o.render.estimate_colour, axis=1))
    assert not view.image.flags.writeable


def test_domains_with_the_same_options_share_a_view_of_the_same_cell_and_nothing_else(make_domain):
    one, two = make_domain(), make_domain()
    step = next(s for s in one.task_plan(np.random.default_rng(0)) if s.skill == "pick")
    attempt = one.prepare_attempt(step, 0, np.random.default_rng(3))
    view = one._view(attempt)
    assert two._view(attempt) is view
    obs = attempt.observation
    poses = one.state.visible_poses(step.info["round"], list(one.scene.parts))
    fresh = render_view(one.scene, obs.estimate.xy, one.options.render, parts=poses,
                        outline=(obs.part, obs.estimate.xy, obs.estimate.yaw))
    assert fresh.image.tobytes() == view.image.tobytes() and fresh.centre.tobytes() == view.centre.tobytes()
    # another estimate, another cell or other options: another view
    other = one.prepare_attempt(step, 0, np.random.default_rng(4))
    assert one._view(other) is not view
    one.state.get(step.info["key"]).held = True  # the part is picked up: no longer on the table
    moved = one._view(attempt)
    assert moved is not view and moved.image.tobytes() != view.image.tobytes()
    larger = make_domain(render={"image_px": 120})._view(attempt)
    assert larger.image.shape == (120, 120, 3)
