"""The memory of planned motions (empc_core/robots/memo.py): a remembered result is the one the
computation gives for the same arguments, and nothing else is shared."""

import numpy as np
import pytest

from empc_core.robots import memo
from empc_core.robots.ik import solve_ik
from empc_core.robots.memo import argument_key
from empc_core.robots.trajectory import (TrajectoryError, _plan_cartesian_path, _plan_joint_motion,
                                         plan_cartesian_path, plan_joint_motion)

from .test_trajectory import _pose, planar


def _same(a, b):
    for name in ("times", "positions", "velocities"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape and x.tobytes() == y.tobytes(), name


def test_a_remembered_joint_motion_is_the_computed_one_and_other_arguments_are_not_shared():
    chain = planar()
    first = plan_joint_motion(chain, [0.0, 0.0], [1.0, 0.3], cart_speed_cap=0.15, dt=0.02)
    again = plan_joint_motion(chain, [0.0, 0.0], [1.0, 0.3], cart_speed_cap=0.15, dt=0.02)
    assert again is first
    # an array where a list was given is another key (the same result, computed again)
    as_array = plan_joint_motion(chain, np.array([0.0, 0.0]), np.array([1.0, 0.3]), cart_speed_cap=0.15, dt=0.02)
    assert as_array is not first
    _same(as_array, first)
    _same(first, _plan_joint_motion(planar(), [0.0, 0.0], [1.0, 0.3], 0.15, None, 0.02))
    slower = plan_joint_motion(chain, [0.0, 0.0], [1.0, 0.3], cart_speed_cap=0.1, dt=0.02)
    finer = plan_joint_motion(chain, [0.0, 0.0], [1.0, 0.3], cart_speed_cap=0.15, dt=0.01)
    other_goal = plan_joint_motion(chain, [0.0, 0.0], [1.0, 0.3000001], cart_speed_cap=0.15, dt=0.02)
    assert len({id(first), id(slower), id(finer), id(other_goal)}) == 4
    assert slower.duration > first.duration
    assert finer.times.size > first.times.size
    _same(other_goal, _plan_joint_motion(planar(), [0.0, 0.0], [1.0, 0.3000001], 0.15, None, 0.02))
    with pytest.raises(ValueError):
        first.positions[0, 0] = 1.0  # shared, so read-only


def test_a_remembered_cartesian_path_is_the_computed_one():
    chain = planar(links=(0.4, 0.3, 0.2))
    q_start = np.array([0.3, 0.8, 0.6])
    target = chain.fk(q_start)
    target[0, 3] += 0.05
    first = plan_cartesian_path(chain, q_start, [target], max_step=0.01)
    assert plan_cartesian_path(chain, q_start.copy(), [target.copy()], max_step=0.01) is first
    _same(first, _plan_cartesian_path(planar(links=(0.4, 0.3, 0.2)), q_start, [target], 0.15, None, 0.01, 0.01,
                                      0.05, 0.2, None))
    assert plan_cartesian_path(chain, q_start, [target], max_step=0.02) is not first


def test_a_failed_path_is_raised_again_with_its_message_and_waypoint(monkeypatch):
    chain = planar(links=(0.4, 0.3, 0.2))
    q_start = np.array([0.3, 0.8, 0.6])
    reachable = chain.fk(q_start)
    reachable[0, 3] += 0.05
    calls = []
    real = _plan_cartesian_path

    def counted(*args):
        calls.append(1)
        return real(*args)

    monkeypatch.setattr("empc_core.robots.trajectory._plan_cartesian_path", counted)
    messages = []
    for _ in range(2):
        with pytest.raises(TrajectoryError, match="waypoint 1") as info:
            plan_cartesian_path(chain, q_start, [reachable, _pose(2.0, 0.0, 0.0)])
        assert info.value.waypoint_index == 1
        messages.append(str(info.value))
    assert len(calls) == 1 and messages[0] == messages[1]
    for _ in range(2):  # a bad argument is said every time, never remembered
        with pytest.raises(ValueError, match="waypoint 0"):
            plan_cartesian_path(chain, q_start, [np.eye(3)])
    assert len(calls) == 3


def test_ik_is_remembered_for_a_seed_but_not_for_a_generator():
    chain = planar(links=(0.4, 0.3, 0.2))
    target = chain.fk(np.array([0.2, 0.5, -0.4]))
    first = chain.ik(target, q0=np.zeros(3), rng=0)
    assert chain.ik(target, q0=np.zeros(3), rng=0) is first
    fresh = solve_ik(planar(links=(0.4, 0.3, 0.2)), target, q0=np.zeros(3), rng=0)
    assert first.q.tobytes() == fresh.q.tobytes() and first.iterations == fresh.iterations
    rng = np.random.default_rng(3)
    assert chain.ik(target, q0=np.zeros(3), rng=rng) is not chain.ik(target, q0=np.zeros(3), rng=rng)


def test_keys_tell_apart_what_equality_would_merge():
    assert argument_key(0.0) != argument_key(-0.0)
    assert argument_key(1) != argument_key(1.0) != argument_key(True)
    assert argument_key(np.zeros(2)) != argument_key(np.zeros((2, 1)))
    assert argument_key(np.zeros(2)) != argument_key(np.zeros(2, dtype=np.float32))
    assert argument_key([np.eye(2)]) == argument_key([np.eye(2)])
    assert argument_key({"a": 1, "b": None}) == argument_key({"b": None, "a": 1})
    assert argument_key(np.random.default_rng(0)) is None
    assert argument_key(np.array([object()])) is None


def test_the_memory_is_emptied_when_full(monkeypatch):
    monkeypatch.setattr(memo, "SIZE", 3)
    chain = planar()
    plans = [plan_joint_motion(chain, [0.0, 0.0], [0.1 * (k + 1), 0.0]) for k in range(3)]
    assert plan_joint_motion(chain, [0.0, 0.0], [0.1, 0.0]) is plans[0]
    plan_joint_motion(chain, [0.0, 0.0], [0.5, 0.0])  # the fourth: the memory starts again
    assert len(chain.__dict__["_remembered_motions"]) == 1
    again = plan_joint_motion(chain, [0.0, 0.0], [0.1, 0.0])
    assert again is not plans[0]
    _same(again, plans[0])
