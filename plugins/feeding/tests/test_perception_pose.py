"""A perception pose as the arm's home: the wrist camera 0.35 m above the plate looking down,
every attempt starting and ending there, every IK along a run solving from it, the arm clear of
the food, a Stop's retreat ending there; and without it, today's home and motions."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from empc_core.domain import DomainContext, MotionOutcome
from empc_core.perception import FakeCameraOptions, project
from empc_core.robots.kinova_gen3 import HOME, UTENSIL_FRAME
from empc_feeding.acquisition import ideal_action
from empc_feeding.domain import FeedingOptions
from empc_feeding.embodied import EmbodiedFeedingDomain
from empc_feeding.execution import perception_home

ROOT = Path(__file__).resolve().parents[3]
CONFIG = ROOT / "configs" / "feeding_ros2_camera.yaml"
CAMERA = "camera_color_frame"


def _configured_execution() -> dict:
    return yaml.safe_load(CONFIG.read_text())["domain"]["options"]["execution"]


def _domain(plate: str, execution: dict) -> EmbodiedFeedingDomain:
    options = FeedingOptions.model_validate({"model": "embodied", "plate": plate, "execution": execution,
                                             "acquisition": {"slip_probability": 0.0}})
    return EmbodiedFeedingDomain(options, DomainContext(steps=7))


def _contact(domain, item):
    action = ideal_action(item, item.skill, domain.options.acquisition)
    return domain.plate.to_base(action.points) + [0.0, 0.0, domain.options.execution.contact_height_m], action.angle


@pytest.mark.parametrize("plate", ["thanksgiving", "fruit_salad"])
def test_the_perception_pose_holds_the_wrist_camera_above_the_plate_looking_down(plate):
    domain = _domain(plate, {})
    q = perception_home(domain.plate)
    pose = domain.planner.chain.fk(q, CAMERA)
    cx, cy, cz = domain.plate.centre
    assert pose[:3, 3] == pytest.approx([cx, cy, cz + 0.35], abs=1e-3)
    assert pose[:3, 2] == pytest.approx([0.0, 0.0, -1.0], abs=1e-3)  # the optical axis straight down
    assert pose[:3, 1] == pytest.approx([-1.0, 0.0, 0.0], abs=1e-3)  # the image's up (−y) along the base's +x


def test_the_shipped_camera_config_rests_where_the_camera_sees_the_whole_plate_and_the_fork_is_clear():
    home = np.array(_configured_execution()["home_rad"])
    assert _configured_execution()["end_at_home"] is True
    domain = _domain("thanksgiving", _configured_execution())
    chain, plate = domain.planner.chain, domain.plate
    assert domain.robot_home == pytest.approx(home.tolist(), abs=0) and np.allclose(domain.planner.home, home)
    # the config's angles are perception_home's, rounded to 1e-4 rad
    assert np.max(np.abs(home - perception_home(plate))) <= 0.5e-4 + 1e-12
    pose = chain.fk(home, CAMERA)
    assert pose[:3, 3] == pytest.approx(np.asarray(plate.centre) + [0, 0, 0.35], abs=2e-3)
    assert math.degrees(math.acos(-pose[2, 2])) < 0.5
    # the whole plate's rim is on the fake camera's 640 x 480 picture, 0.33 m in front of it
    camera = FakeCameraOptions()
    angle = np.linspace(0, 2 * np.pi, 72, endpoint=False)
    rim = np.column_stack((plate.centre[0] + plate.radius * np.cos(angle), plate.centre[1] + plate.radius * np.sin(angle),
                           np.full(72, plate.centre[2])))
    uv, z = project(rim, pose, camera.info().k)
    assert np.all((uv[:, 0] > 0) & (uv[:, 0] < camera.width) & (uv[:, 1] > 0) & (uv[:, 1] < camera.height))
    assert np.allclose(z, 0.35, atol=2e-3)
    # the fork points down with the camera, its tip 0.19 m above the plate (the camera sits 3 mm
    # behind the flange, the tip 0.16 m in front of it)
    tip = chain.fk(home, UTENSIL_FRAME)
    assert tip[2, 3] - plate.centre[2] == pytest.approx(0.35 - 0.163, abs=3e-3)


@pytest.mark.parametrize("plate", ["thanksgiving", "fruit_salad"])
def test_from_the_perception_pose_every_attempt_plans_and_ends_back_there_clear_of_the_food(plate):
    domain = _domain(plate, {"home_rad": [float(x) for x in perception_home(_domain(plate, {}).plate)],
                             "end_at_home": True})
    chain, home, o = domain.planner.chain, domain.planner.home, domain.options.execution
    item_top = domain.plate.centre[2] + 0.02  # (the fake camera's items are 2 cm tall)
    for item in domain.plate.items:
        points, roll = _contact(domain, item)
        ik = domain.planner.approach(points[0], roll)
        assert ik.success and ik.position_error < 1e-3, item.name
        plan = domain.planner.plan(item.skill, points, roll)
        assert plan.ok and [phase for phase, _ in plan.segments] == ["approach", "act", "home"], item.name
        segments = dict(plan.segments)
        assert np.array_equal(segments["approach"].positions[0], home)
        assert np.array_equal(segments["home"].positions[0], segments["act"].positions[-1])
        assert np.allclose(segments["home"].positions[-1], home, atol=1e-12)
        assert plan.duration == pytest.approx(sum(t.duration for t in segments.values()))
        for phase, traj in plan.segments:
            assert chain.within_limits(traj.positions).all(), (item.name, phase)
            assert np.all(np.abs(traj.velocities) <= chain.velocity_limits * (1 + 1e-9)), (item.name, phase)
        # the joint moves (to the approach pose and back home) keep the fork 5 cm over the food's top
        for phase in ("approach", "home"):
            lowest = chain.fk(segments[phase].positions, UTENSIL_FRAME)[:, 2, 3].min()
            assert lowest > item_top + 0.05, (item.name, phase, lowest)
        # a Stop halfway through the act: the retreat lifts the fork, then ends at the perception pose
        act = segments["act"]
        stopped = MotionOutcome("stopped", "Stop pressed", 1.0, tuple(act.positions[len(act.positions) // 2]), "act",
                                0.0)
        from empc_core.domain import Attempt, TaskStep

        attempt = Attempt(TaskStep(1, item.skill, item.name, {"item": item.name}), 0)
        safe = domain.safe_motion(attempt, stopped)
        assert safe is not None and np.allclose(safe.at(safe.duration)[1], home, atol=1e-9), item.name
    assert o.end_at_home


def test_without_a_home_the_model_home_and_todays_motions():
    domain = _domain("thanksgiving", {})
    assert domain.options.execution.home_rad is None and domain.options.execution.end_at_home is False
    assert np.array_equal(domain.planner.home, HOME) and domain.robot_home == [float(x) for x in HOME]
    item = domain.plate.item("turkey")
    points, roll = _contact(domain, item)
    assert [phase for phase, _ in domain.planner.plan("skewer", points, roll).segments] == ["approach", "act"]


@pytest.mark.parametrize("home, message", [
    ([0.0, 0.26, 3.14], r"home_rad must be 7 finite joint positions \[rad\] of kinova_gen3 \(joint_1, joint_2, "
                        r"joint_3, joint_4, joint_5, joint_6, joint_7\), got \[0.0, 0.26, 3.14\]"),
    ([0.0, 3.0, 3.14, -2.27, 0.0, 0.96, float("nan")], r"home_rad must be 7 finite"),
    ([0.0, 3.0, 3.14, -2.27, 0.0, 2.5, 1.57], r"home_rad is outside kinova_gen3's joint limits: joint_2 = 3 "
                                              r"\(limits -2.24 .. 2.24\); joint_6 = 2.5 \(limits -2.09 .. 2.09\)"),
])
def test_a_home_the_arm_cannot_take_is_refused_naming_the_field(home, message):
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match=message) as error:
        FeedingOptions.model_validate({"model": "embodied", "execution": {"home_rad": home}})
    assert error.value.errors()[0]["loc"] == ("execution", "home_rad")

