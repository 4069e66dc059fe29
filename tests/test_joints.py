"""Wrapped joint readings and the goal check (empc_core/drivers/joints.py), numbers by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from empc_core.drivers.joints import check_goal, continuous_mask, flange_path_length, unwrap_near, wrap_to_pi

GEN3 = tuple(f"joint_{i}" for i in range(1, 8))
TWO_PI = 2 * math.pi


def test_readings_wrap_as_ros2_kortex_reports_them():
    # inside [-pi, pi]: unchanged (the feeding HOME's joint_3 = 3.14 is 0.0016 rad short of pi)
    assert wrap_to_pi(3.14) == 3.14 and wrap_to_pi(-math.pi) == -math.pi and wrap_to_pi(math.pi) == math.pi
    # 3.15 rad, 0.0084 rad past pi, reads 3.15 - 2 pi = -3.133185307179586
    assert wrap_to_pi(3.15) == pytest.approx(-3.133185307179586, abs=1e-12)
    assert wrap_to_pi(-3.5) == pytest.approx(2.783185307179586, abs=1e-12)  # -3.5 + 2 pi
    assert wrap_to_pi(7.0) == pytest.approx(0.7168146928204138, abs=1e-12)  # 7 - 2 pi
    assert wrap_to_pi(13.0) == pytest.approx(0.43362938564082704, abs=1e-12)  # 13 - 4 pi


def test_a_reading_is_taken_on_the_branch_nearest_the_plan():
    mask = continuous_mask(GEN3, ("joint_1", "joint_3", "joint_5", "joint_7"))
    assert mask.tolist() == [True, False, True, False, True, False, True]
    home = np.array([0.0, 0.26, 3.14, -2.27, 0.0, 0.96, 1.57])
    arm = home + [0, 0, 0.01, 0, 0, 0, 0]  # joint_3 at 3.15, past pi
    reading = wrap_to_pi(arm)
    assert reading[2] == pytest.approx(-3.133185307179586, abs=1e-12)
    # round((3.14 - (-3.1332)) / 2 pi) = round(0.99842) = 1 turn: -3.1332 + 2 pi = 3.15
    unwrapped = unwrap_near(reading, home, mask)
    assert unwrapped[2] == pytest.approx(3.15, abs=1e-12)
    assert np.allclose(unwrapped, arm, atol=1e-12)
    # a joint with limits is never moved by a turn, even when its reading is far from the plan
    far = unwrap_near([0, 3.0, 0, 0, 0, 0, 0], [0, -3.0, 0, 0, 0, 0, 0], mask)
    assert far[1] == 3.0
    # two turns away: round((10 - 0.5) / 2 pi) = round(1.512) = 2 turns: 0.5 + 4 pi = 13.066370614359172
    assert unwrap_near([0.5], [10.0], [True])[0] == pytest.approx(13.066370614359172, abs=1e-12)


def test_a_goal_that_turns_a_joint_the_long_way_is_refused_naming_it():
    home = [0.0, 0.26, 3.14, -2.27, 0.0, 0.96, 1.57]
    wrapped_point = [0.0, 0.26, -3.14, -2.27, 0.0, 0.96, 1.57]
    reason = check_goal(home, [wrapped_point], GEN3, what="the scoop act motion")
    # |-3.14 - 3.14| = 6.28 > pi
    assert reason == ("the scoop act motion would turn joint_3 by 6.280 rad from where the arm is to the first "
                      "point (at most 3.142 rad), so it was not sent")
    reason = check_goal(home, [home, wrapped_point], GEN3)
    assert "would turn joint_3 by 6.280 rad between points 1 and 2" in reason


def test_a_goal_that_goes_more_than_pi_from_the_start_in_small_steps_is_refused():
    start = np.zeros(7)
    points = np.zeros((3, 7))
    points[:, 0] = [2.0, 4.0, 3.0]  # steps 2.0, 2.0, 1.0 (each < pi), 4.0 from the start (> pi)
    assert check_goal(start, points, GEN3) == (
        "the motion would take joint_1 4.000 rad from where the arm is (0.000 → 4.000 rad at point 2; at most "
        "3.142 rad), so it was not sent")
    points[:, 0] = [1.0, 3.0, 3.1]  # 3.1 < pi from the start: fine
    assert check_goal(start, points, GEN3) == ""


class _Line:
    """A chain whose flange sits at (q_0, 0, 0) [m]: path lengths by hand (one continuous joint)."""

    lower, upper, velocity_limits = (-math.inf,), (math.inf,), (1.0,)

    def fk(self, q, frame=None):
        q = np.atleast_2d(q)
        poses = np.tile(np.eye(4), (q.shape[0], 1, 1))
        poses[:, 0, 3] = q[:, 0]
        return poses


def test_the_flange_path_of_one_motion_is_bounded():
    path = np.array([[0.0], [0.3], [0.1]])
    assert flange_path_length(_Line(), path) == pytest.approx(0.5)  # 0.3 + 0.2
    assert check_goal([0.0], [[0.3], [0.1]], ("joint_1",), chain=_Line(), max_path_m=0.6) == ""
    assert check_goal([0.0], [[0.3], [0.1]], ("joint_1",), chain=_Line(), max_path_m=0.4, what="the safe home motion") \
        == "the safe home motion would move the flange 0.50 m (at most 0.4 m in one motion), so it was not sent"


def test_the_way_home_planned_from_a_wrapped_reading_is_refused_twice_over():
    """The issue's case: joint_3 at 3.15 reads -3.1332; a joint move planned from that reading to
    HOME turns joint_3 by 6.273 rad (2 pi - 0.01) the long way and moves the flange 2.53 m."""
    from empc_core.plugins import load_robot
    from empc_core.robots import plan_joint_motion

    chain = load_robot("kinova_gen3")
    home = np.array([0.0, 0.26, 3.14, -2.27, 0.0, 0.96, 1.57])
    reading = wrap_to_pi(home + [0, 0, 0.01, 0, 0, 0, 0])
    long_way = plan_joint_motion(chain, reading, home)
    assert np.ptp(long_way.positions[:, 2]) == pytest.approx(2 * math.pi - 0.01, abs=1e-9)
    assert flange_path_length(chain, long_way.positions) > 2.5
    reason = check_goal(reading, long_way.positions[1:], GEN3, chain=chain, max_path_m=1.0)
    assert reason.startswith("the motion would take joint_3 6.273 rad from where the arm is (-3.133 → 3.140 rad")
    reason = check_goal(reading, long_way.positions[1:], GEN3, max_joint_step_rad=10.0, chain=chain, max_path_m=1.0)
    assert reason.startswith("the motion would move the flange 2.53 m (at most 1 m in one motion)")
    # taken on the plan's branch, the same pose is 0.01 rad from home: the short way
    here = unwrap_near(reading, home, continuous_mask(GEN3, ("joint_1", "joint_3", "joint_5", "joint_7")))
    short = plan_joint_motion(chain, here, home)
    assert check_goal(here, short.positions[1:], GEN3, chain=chain, max_path_m=1.0) == ""


def test_a_goal_outside_the_limits_or_faster_than_them_is_refused_naming_the_joint_and_the_numbers():
    # the trajectory controller checks neither (ros2_controllers' validate_trajectory_msg), so the driver does
    from empc_core.plugins import load_robot

    chain = load_robot("kinova_gen3")
    home = np.array([0.0, 0.26, 3.14, -2.27, 0.0, 0.96, 1.57])
    # joint_2's limits are about +-2.24 rad: 2.3 is outside at the second point
    points = np.vstack([home + [0, 0.5, 0, 0, 0, 0, 0], home + [0, 2.04, 0, 0, 0, 0, 0]])
    problem = check_goal(home, points, GEN3, what="the test motion", chain=chain)
    low, high = chain.lower[1], chain.upper[1]
    assert problem == (f"the test motion would take joint_2 to 2.300 rad at point 2, outside its limits "
                       f"[{low:.3f}, {high:.3f}] rad, so it was not sent")
    # joint_1 (limit 1.3963 rad/s, 1.536 with the margin of 1.1): 0.3 rad in 0.2 s is 1.5 rad/s, allowed
    one = np.array([home + [0.3, 0, 0, 0, 0, 0, 0]])
    limit = float(chain.velocity_limits[0])
    assert check_goal(home, one, GEN3, chain=chain, times=[0.2], max_speed_factor=1.1) == ""
    # ... and 0.3 rad in 0.15 s is 2.0 rad/s, over 1.536: refused, from where the arm is
    problem = check_goal(home, one, GEN3, what="the test motion", chain=chain, times=[0.15], max_speed_factor=1.1)
    assert problem == (f"the test motion would move joint_1 at 2.00 rad/s from where the arm is to the first point, "
                       f"faster than its limit {limit:.2f} rad/s (at most 1.1 times it), so it was not sent")
    # between two later points: 0.3 rad then 0.3 more in 0.1 s (3 rad/s)
    two = np.vstack([one[0], one[0] + [0.3, 0, 0, 0, 0, 0, 0]])
    problem = check_goal(home, two, GEN3, chain=chain, times=[0.5, 0.6], max_speed_factor=1.1)
    assert "would move joint_1 at 3.00 rad/s between points 1 and 2" in problem
    # without times (or without a margin) no speed is checked; times that do not increase are refused
    assert check_goal(home, one, GEN3, chain=chain) == ""
    assert "times do not increase strictly" in check_goal(home, two, GEN3, chain=chain, times=[0.5, 0.5],
                                                           max_speed_factor=1.1)
