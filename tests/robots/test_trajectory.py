import math

import numpy as np
import pytest

from empc_core.errors import EmpcError
from empc_core.robots.chain import Joint, KinematicChain
from empc_core.robots.trajectory import JointTrajectory, TrajectoryError, plan_cartesian_path, plan_joint_motion

PEAK = 1.875  # max of s'(τ) = 30τ²(1 − τ)², at τ = ½


def planar(links=(1.0, 0.5), velocity=(1.0, 2.0, 2.0)) -> KinematicChain:
    """Planar arm of revolute z joints with the given link lengths [m] and speed limits [rad/s]."""
    joints = []
    x = 0.0
    for i, length in enumerate(links):
        joints.append(Joint(f"j{i}", f"l{i}", f"l{i + 1}", (x, 0, 0), lower=-2.5, upper=2.5, velocity=velocity[i]))
        x = length
    joints.append(Joint("end", f"l{len(links)}", "tip", (x, 0, 0), kind="fixed"))
    return KinematicChain(joints)


def tip_speeds(chain, trajectory, frame=None):
    jv = chain.jacobian(trajectory.positions, frame)[:, :3, :]
    return np.linalg.norm(np.einsum("gij,gj->gi", jv, trajectory.velocities), axis=1)


def assert_feasible(chain, trajectory, cap, dt, frame=None):
    times = trajectory.times
    assert times[0] == 0.0 and np.all(np.diff(times) > 0) and np.all(np.diff(times) <= dt + 1e-12)
    assert np.all(chain.within_limits(trajectory.positions))
    assert np.all(np.abs(trajectory.velocities) <= chain.velocity_limits * (1 + 1e-9))
    assert np.all(tip_speeds(chain, trajectory, frame) <= cap * (1 + 1e-9))
    tip = chain.fk(trajectory.positions, frame)[:, :3, 3]
    assert np.all(np.linalg.norm(np.diff(tip, axis=0), axis=1) / np.diff(times) <= cap * (1 + 1e-9))
    np.testing.assert_array_equal(trajectory.velocities[[0, -1]], 0.0)


def test_joint_speed_bound_gives_the_min_jerk_duration():
    chain = planar()
    trajectory = plan_joint_motion(chain, [0.0, 0.0], [1.0, 0.0], cart_speed_cap=math.inf)
    # joint 0 moves 1 rad at ≤ 1 rad/s: T = 1.875 · 1 rad / (1 rad/s)
    assert trajectory.duration == pytest.approx(PEAK, rel=1e-9)
    np.testing.assert_array_equal(trajectory.positions[0], [0.0, 0.0])
    np.testing.assert_allclose(trajectory.positions[-1], [1.0, 0.0], atol=1e-15)
    assert np.max(np.abs(trajectory.velocities[:, 0])) == pytest.approx(1.0, rel=1e-3)
    # min-jerk midpoint: half way at half time
    q_mid, v_mid = trajectory.sample(trajectory.duration / 2)
    np.testing.assert_allclose(q_mid, [0.5, 0.0], atol=1e-4)
    np.testing.assert_allclose(v_mid, [1.0, 0.0], atol=1e-3)


def test_cartesian_cap_gives_the_duration_for_the_tip_speed():
    chain = planar()
    cap = 0.15
    trajectory = plan_joint_motion(chain, [0.0, 0.0], [1.0, 0.0], cart_speed_cap=cap, dt=0.02)
    # the stretched tip runs at 1.5 m · q̇, so T = 1.5 · 1.875 / 0.15 (plus the 1 % margin)
    expected = 1.5 * PEAK / cap
    assert expected <= trajectory.duration <= 1.011 * expected
    assert_feasible(chain, trajectory, cap, 0.02)
    assert np.max(tip_speeds(chain, trajectory)) >= 0.98 * cap


@pytest.mark.parametrize("seed", range(8))
def test_random_joint_motions_respect_all_caps(seed):
    chain = planar(links=(0.4, 0.3, 0.2), velocity=(0.8, 1.2, 2.0))
    rng = np.random.default_rng(seed)
    start, goal = rng.uniform(-2.5, 2.5, (2, 3))
    cap = rng.uniform(0.05, 0.5)
    trajectory = plan_joint_motion(chain, start, goal, cart_speed_cap=cap, dt=0.01)
    assert_feasible(chain, trajectory, cap, 0.01)
    np.testing.assert_allclose(trajectory.positions[-1], goal, atol=1e-12)
    # the duration is tight: one of the caps is (nearly) reached
    joint_ratio = np.max(np.abs(trajectory.velocities) / chain.velocity_limits)
    assert max(joint_ratio, np.max(tip_speeds(chain, trajectory)) / cap) >= 0.98


def test_no_motion_is_one_sample():
    trajectory = plan_joint_motion(planar(), [0.3, 0.2], [0.3, 0.2])
    assert trajectory.times.tolist() == [0.0]
    np.testing.assert_array_equal(trajectory.positions, [[0.3, 0.2]])


def test_invalid_motion_requests():
    chain = planar()
    with pytest.raises(ValueError, match=r"q_goal is outside the joint limits at \['j1'\]"):
        plan_joint_motion(chain, [0.0, 0.0], [0.0, 3.0])
    with pytest.raises(ValueError, match="q_start must be 2"):
        plan_joint_motion(chain, [0.0], [0.0, 0.0])
    with pytest.raises(ValueError, match="dt"):
        plan_joint_motion(chain, [0.0, 0.0], [1.0, 0.0], dt=0.0)
    with pytest.raises(ValueError, match="cart_speed_cap"):
        plan_joint_motion(chain, [0.0, 0.0], [1.0, 0.0], cart_speed_cap=-1.0)


def _pose(x, y, yaw):
    t = np.eye(4)
    t[:2, :2] = [[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]
    t[:3, 3] = (x, y, 0.0)
    return t


def test_cartesian_path_follows_straight_lines_and_stops_at_waypoints():
    chain = planar(links=(0.4, 0.3, 0.2))
    q_start = np.array([0.3, 0.8, 0.6])
    start = chain.fk(q_start)
    yaw = math.atan2(start[1, 0], start[0, 0])
    x0, y0 = start[0, 3], start[1, 3]
    waypoints = [_pose(x0 - 0.1, y0, yaw), _pose(x0 - 0.1, y0 - 0.1, yaw + 0.3)]
    trajectory = plan_cartesian_path(chain, q_start, waypoints, cart_speed_cap=0.1, dt=0.01)
    assert_feasible(chain, trajectory, 0.1, 0.01)
    tip = chain.fk(trajectory.positions)
    np.testing.assert_allclose(tip[-1][:3, 3], waypoints[-1][:3, 3], atol=1e-3)
    # first segment: on the line y = y0 with the start yaw, until x = x0 - 0.1
    first = tip[:, 0, 3] > x0 - 0.1 + 1e-3
    assert first.sum() > 10
    np.testing.assert_allclose(tip[first, 1, 3], y0, atol=1.5e-3)
    np.testing.assert_allclose(np.arctan2(tip[first, 1, 0], tip[first, 0, 0]), yaw, atol=1e-2)
    # the arm rests at the first waypoint
    at_waypoint = np.linalg.norm(tip[:, :3, 3] - waypoints[0][:3, 3], axis=1) < 1e-3
    assert np.any(at_waypoint & np.all(trajectory.velocities == 0.0, axis=1))


def test_unreachable_waypoint_names_its_index():
    chain = planar(links=(0.4, 0.3, 0.2))
    q_start = np.array([0.3, 0.8, 0.6])
    start = chain.fk(q_start)
    reachable = start.copy()
    reachable[0, 3] += 0.05
    unreachable = _pose(2.0, 0.0, 0.0)
    with pytest.raises(TrajectoryError, match="waypoint 1") as info:
        plan_cartesian_path(chain, q_start, [reachable, unreachable])
    assert info.value.waypoint_index == 1
    assert isinstance(info.value, EmpcError)
    with pytest.raises(ValueError, match="waypoint 0"):
        plan_cartesian_path(chain, q_start, [np.eye(3)])


def test_empty_path_is_the_start():
    trajectory = plan_cartesian_path(planar(), [0.1, 0.2], [])
    np.testing.assert_array_equal(trajectory.positions, [[0.1, 0.2]])


def test_joint_trajectory_validation_and_sampling():
    trajectory = JointTrajectory([0.0, 1.0, 3.0], [[0.0], [1.0], [2.0]], [[0.0], [1.0], [0.0]])
    assert trajectory.duration == 3.0
    q, v = trajectory.sample([0.5, 2.0, 10.0])
    np.testing.assert_allclose(q, [[0.5], [1.5], [2.0]])
    np.testing.assert_allclose(v, [[0.5], [0.5], [0.0]])
    assert trajectory.sample(0.5)[0].shape == (1,)
    with pytest.raises(ValueError, match="increase strictly"):
        JointTrajectory([0.0, 1.0, 1.0], np.zeros((3, 1)), np.zeros((3, 1)))
    with pytest.raises(ValueError, match="start at 0"):
        JointTrajectory([0.5, 1.0], np.zeros((2, 1)), np.zeros((2, 1)))
    with pytest.raises(ValueError, match="positions"):
        JointTrajectory([0.0, 1.0], np.zeros((3, 1)), np.zeros((3, 1)))
    with pytest.raises(ValueError, match="velocities"):
        JointTrajectory([0.0, 1.0], np.zeros((2, 1)), np.zeros((2, 2)))
    with pytest.raises(ValueError):
        trajectory.positions[0, 0] = 1.0  # read-only


def test_display_payload_joins_and_resamples_trajectories():
    from empc_core.robots import JointTrajectory, display_payload

    a = JointTrajectory(np.array([0.0, 0.25]), np.array([[0.0, 0.0], [1.0, 2.0]]), np.zeros((2, 2)))
    b = JointTrajectory(np.array([0.0, 0.1]), np.array([[1.0, 2.0], [1.0, 3.0]]), np.zeros((2, 2)))
    out = display_payload([a, b], dt=0.1)
    times, q = np.array(out["times"]), np.array(out["positions"])
    # a: 0, 0.1, 0.2, 0.25; b (shifted by 0.25, its start dropped): 0.35
    np.testing.assert_allclose(times, [0.0, 0.1, 0.2, 0.25, 0.35])
    np.testing.assert_allclose(q, [[0, 0], [0.4, 0.8], [0.8, 1.6], [1, 2], [1, 3]])
    assert display_payload([]) == {"times": [], "positions": []}


def test_motion_plan_duration_and_display_cover_every_segment():
    from empc_core.robots import JointTrajectory, MotionPlan

    a = JointTrajectory(np.array([0.0, 0.25]), np.zeros((2, 2)), np.zeros((2, 2)))
    b = JointTrajectory(np.array([0.0, 0.1]), np.ones((2, 2)), np.zeros((2, 2)))
    plan = MotionPlan(True, "", 0.0, (("approach", a), ("act", b)))
    assert plan.duration == pytest.approx(0.35)
    assert plan.display()["times"][-1] == pytest.approx(0.35)
    assert MotionPlan(False, "out of reach", 0.2).display() == {"times": [], "positions": []}
