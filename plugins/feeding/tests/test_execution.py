"""Arm motions of the skills: reach, the phases, and the joint limits along them."""

import math

import numpy as np
import pytest

from empc_feeding.acquisition import ideal_action
from empc_feeding.execution import ROBOT, ArmPlanner, arm_planner, utensil_pose
from empc_core.robots.kinova_gen3 import HOME, UTENSIL_FRAME


@pytest.fixture(scope="module")
def planner(thanksgiving) -> ArmPlanner:
    return thanksgiving.planner


def contact_points(domain, item_name):
    item = domain.plate.item(item_name)
    action = ideal_action(item, item.skill, domain.options.acquisition)
    return domain.plate.to_base(action.points) + [0.0, 0.0, domain.options.execution.contact_height_m], action.angle


def test_utensil_points_down_at_its_roll():
    pose = utensil_pose([0.4, 0.1, 0.05], 0.3)
    assert np.allclose(pose[:3, :3].T @ pose[:3, :3], np.eye(3)) and np.linalg.det(pose[:3, :3]) == pytest.approx(1.0)
    assert pose[:3, 2].tolist() == [0.0, 0.0, -1.0]
    assert pose[:3, 0].tolist() == pytest.approx([math.cos(0.3), math.sin(0.3), 0.0])
    assert pose[:3, 3].tolist() == [0.4, 0.1, 0.05]


def test_planners_are_shared_per_options(thanksgiving):
    assert arm_planner(thanksgiving.options.execution) is thanksgiving.planner


@pytest.mark.parametrize("item", ["turkey", "mashed_potato", "noodles"])
def test_each_skill_plans_approach_then_act(thanksgiving, planner, item):
    points, roll = contact_points(thanksgiving, item)
    skill = thanksgiving.plate.item(item).skill
    plan = planner.plan(skill, points, roll)
    assert plan.ok and plan.reason == "" and plan.approach_ik_error_m < 1e-3
    assert [phase for phase, _ in plan.segments] == ["approach", "act"]
    approach, act = (traj for _, traj in plan.segments)
    chain = planner.chain
    assert np.allclose(approach.positions[0], HOME)
    assert np.allclose(act.positions[0], approach.positions[-1])
    # The act ends lifted above the last contact point, pointing down.
    end = chain.fk(act.positions[-1], UTENSIL_FRAME)
    assert end[:3, 3] == pytest.approx(points[-1] + [0.0, 0.0, thanksgiving.options.execution.approach_height_m], abs=2e-3)
    assert end[2, 2] == pytest.approx(-1.0, abs=1e-3)
    assert plan.duration == pytest.approx(approach.duration + act.duration) and plan.duration > 0


def test_the_act_touches_the_food(thanksgiving, planner):
    points, roll = contact_points(thanksgiving, "turkey")
    act = dict(planner.plan("skewer", points, roll).segments)["act"]
    heights = planner.chain.fk(act.positions, UTENSIL_FRAME)[:, 2, 3]
    assert heights.min() == pytest.approx(points[0, 2], abs=2e-3)


def test_a_twirl_turns_the_utensil(thanksgiving, planner):
    points, roll = contact_points(thanksgiving, "noodles")
    act = dict(planner.plan("twirl", points, roll).segments)["act"]
    x_axis = planner.chain.fk(act.positions, UTENSIL_FRAME)[:, :2, 0]
    turned = np.unwrap(np.arctan2(x_axis[:, 1], x_axis[:, 0]))
    assert np.ptp(turned) == pytest.approx(thanksgiving.options.execution.twirl_turn_rad, abs=0.02)


@pytest.mark.parametrize("plate", ["thanksgiving", "fruit_salad"])
def test_trajectories_stay_within_joint_limits(plate, request):
    domain = request.getfixturevalue(plate)
    chain = domain.planner.chain
    for item in domain.plate.items:
        points, roll = contact_points(domain, item.name)
        plan = domain.planner.plan(item.skill, points, roll)
        assert plan.ok, item.name
        for phase, traj in plan.segments:
            assert np.all(np.diff(traj.times) > 0) and np.max(np.diff(traj.times)) <= domain.options.execution.dt_s + 1e-12
            assert chain.within_limits(traj.positions).all(), (item.name, phase)
            assert np.all(np.abs(traj.velocities) <= chain.velocity_limits * (1 + 1e-9)), (item.name, phase)


def test_an_unreachable_target_is_a_failed_plan_not_an_error(planner):
    plan = planner.plan("skewer", [[2.0, 0.0, 0.03]], 0.0)
    assert not plan.ok and plan.segments == () and plan.duration == 0.0
    assert f"out of reach of {ROBOT}" in plan.reason and plan.approach_ik_error_m > 0.5


def test_a_failing_cartesian_segment_is_a_failed_plan(thanksgiving, planner):
    # A scoop from the plate to a point far beyond reach: the approach is fine, the drag is not.
    points, roll = contact_points(thanksgiving, "mashed_potato")
    points[1] = [1.5, 0.0, points[1, 2]]
    plan = planner.plan("scoop", points, roll)
    assert not plan.ok and "scoop motion failed" in plan.reason
    assert [phase for phase, _ in plan.segments] == ["approach"]
