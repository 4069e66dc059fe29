"""Ideal actions and the geometric test of an acquisition."""

import math

import numpy as np
import pytest

from empc_feeding.acquisition import Action, ideal_action, judge


def verdict(domain, item_name, action):
    item = domain.plate.item(item_name)
    return judge(action, item, item.skill, domain.options.acquisition, domain.options.geometry)


@pytest.mark.parametrize("plate", ["thanksgiving", "fruit_salad"])
def test_the_ideal_action_acquires_every_item(plate, request):
    domain = request.getfixturevalue(plate)
    for item in domain.plate.items:
        v = judge(ideal_action(item, item.skill, domain.options.acquisition), item, item.skill,
                  domain.options.acquisition, domain.options.geometry)
        assert v.acquired and v.point_error_m == 0.0 and v.angle_error_rad == pytest.approx(0.0, abs=1e-12), item.name


def test_ideal_skewer_crosses_the_item_s_length(thanksgiving):
    item = thanksgiving.plate.item("green_beans")
    action = ideal_action(item, "skewer", thanksgiving.options.acquisition)
    assert action.points.tolist() == [list(item.pose[:2])]
    assert math.cos(action.angle - item.pose[2]) == pytest.approx(0.0, abs=1e-12)


def test_ideal_scoop_runs_along_the_item(thanksgiving):
    item = thanksgiving.plate.item("mashed_potato")
    o = thanksgiving.options.acquisition
    action = ideal_action(item, "scoop", o)
    start, end = action.points
    assert np.linalg.norm(end - start) == pytest.approx(o.scoop_span * item.size[0])
    assert (start + end) / 2 == pytest.approx(np.array(item.pose[:2]))
    assert action.angle == pytest.approx(item.pose[2])


def test_a_point_outside_the_region_fails(thanksgiving):
    item = thanksgiving.plate.item("green_beans")
    ideal = ideal_action(item, "skewer", thanksgiving.options.acquisition)
    across = np.array([math.cos(ideal.angle), math.sin(ideal.angle)])
    # The bean is 12 mm wide; its acquirable region 0.6 of that: 3.6 mm either side.
    inside = verdict(thanksgiving, "green_beans", Action(ideal.points + 0.003 * across, ideal.angle))
    outside = verdict(thanksgiving, "green_beans", Action(ideal.points + 0.005 * across, ideal.angle))
    assert inside.acquired
    assert not outside.inside_region and not outside.acquired and outside.point_error_m == pytest.approx(0.005)


def test_the_angle_must_be_within_tolerance_modulo_pi(thanksgiving):
    ideal = ideal_action(thanksgiving.plate.item("carrots"), "skewer", thanksgiving.options.acquisition)
    tolerance = thanksgiving.options.acquisition.angle_tolerance_rad["long"]
    near = verdict(thanksgiving, "carrots", Action(ideal.points, ideal.angle + math.pi + 0.8 * tolerance))
    far = verdict(thanksgiving, "carrots", Action(ideal.points, ideal.angle + 1.2 * tolerance))
    assert near.acquired and near.angle_error_rad == pytest.approx(0.8 * tolerance)
    assert far.inside_region and not far.angle_ok and not far.acquired


def test_a_round_item_takes_any_angle(thanksgiving):
    ideal = ideal_action(thanksgiving.plate.item("cranberry_sauce"), "scoop", thanksgiving.options.acquisition)
    start, end = ideal.points
    centre = (start + end) / 2
    turned = Action.scoop(centre + (start - centre)[::-1] * [1, -1], centre + (end - centre)[::-1] * [1, -1])
    assert verdict(thanksgiving, "cranberry_sauce", turned).acquired


def test_a_scoop_needs_both_points_inside(thanksgiving):
    ideal = ideal_action(thanksgiving.plate.item("mashed_potato"), "scoop", thanksgiving.options.acquisition)
    start, end = ideal.points
    v = verdict(thanksgiving, "mashed_potato", Action.scoop(start, end + (end - start) * 2))
    assert not v.inside_region and v.angle_ok
