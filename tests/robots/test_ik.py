import math

import numpy as np
import pytest

from empc_core.robots.chain import Joint, KinematicChain, matrix_to_rotvec
from empc_core.robots.ik import IKResult, solve_ik


def arm() -> KinematicChain:
    """A 6-DoF arm: base yaw, shoulder and elbow pitch, a roll-pitch-roll wrist, 0.1 m tool."""
    return KinematicChain(
        [
            Joint("yaw", "base", "l1", (0, 0, 0.2), axis=(0, 0, 1), lower=-2.8, upper=2.8, velocity=1.0),
            Joint("shoulder", "l1", "l2", (0, 0, 0.1), axis=(0, 1, 0), lower=-1.8, upper=1.8, velocity=1.0),
            Joint("elbow", "l2", "l3", (0, 0, 0.35), axis=(0, 1, 0), lower=-2.4, upper=2.4, velocity=1.0),
            Joint("roll", "l3", "l4", (0, 0, 0.3), axis=(0, 0, 1), kind="continuous", velocity=1.5),
            Joint("pitch", "l4", "l5", (0, 0, 0.05), axis=(0, 1, 0), lower=-2.0, upper=2.0, velocity=1.5),
            Joint("flange", "l5", "l6", (0, 0, 0.05), axis=(0, 0, 1), kind="continuous", velocity=1.5),
        ],
        {"tool": ("l6", _translation(0.0, 0.0, 0.1))},
    )


def _translation(x, y, z):
    t = np.eye(4)
    t[:3, 3] = (x, y, z)
    return t


def pose_errors(chain, q, target, frame):
    t = chain.fk(q, frame)
    return (
        float(np.linalg.norm(t[:3, 3] - target[:3, 3])),
        float(np.linalg.norm(matrix_to_rotvec(target[:3, :3] @ t[:3, :3].T))),
    )


def random_targets(chain, count, seed, frame="tool"):
    rng = np.random.default_rng(seed)
    low = np.where(np.isfinite(chain.lower), chain.lower, -math.pi) * 0.9
    high = np.where(np.isfinite(chain.upper), chain.upper, math.pi) * 0.9
    return chain.fk(rng.uniform(low, high, (count, chain.dof)), frame)


def test_solves_reachable_targets_inside_limits():
    chain = arm()
    for target in random_targets(chain, 40, seed=0):
        result = solve_ik(chain, target, q0=np.zeros(6), frame="tool")
        assert isinstance(result, IKResult)
        assert result.success, result
        assert chain.within_limits(result.q)
        pos_err, rot_err = pose_errors(chain, result.q, target, "tool")
        assert pos_err <= 1e-3 and rot_err <= 1e-2
        assert result.position_error == pytest.approx(pos_err, abs=1e-12)
        assert result.rotation_error == pytest.approx(rot_err, abs=1e-9)
        assert result.iterations >= 0 and 0 <= result.restarts <= 30


def test_tighter_tolerances_are_met():
    chain = arm()
    target = random_targets(chain, 1, seed=1)[0]
    result = solve_ik(chain, target, frame="tool", pos_tol=1e-8, rot_tol=1e-8)
    assert result.success
    assert pose_errors(chain, result.q, target, "tool")[0] <= 1e-8


def test_stays_on_the_branch_of_a_nearby_start():
    chain = arm()
    q_true = np.array([0.3, 0.4, 1.0, 0.2, -0.5, 0.1])
    target = chain.fk(q_true, "tool")
    result = solve_ik(chain, target, q0=q_true + 0.05, frame="tool", restarts=0)
    assert result.success and result.restarts == 0
    np.testing.assert_allclose(result.q, q_true, atol=0.05)


def test_unreachable_target_fails_inside_limits():
    chain = arm()
    target = _translation(3.0, 0.0, 0.5)
    result = solve_ik(chain, target, frame="tool", restarts=3)
    assert not result.success
    assert result.restarts == 3
    assert result.position_error > 2.0
    assert chain.within_limits(result.q)


def planar(elbow_lower: float) -> KinematicChain:
    return KinematicChain(
        [
            Joint("shoulder", "base", "upper", lower=-3.0, upper=3.0, velocity=1.0),
            Joint("elbow", "upper", "fore", (1.0, 0, 0), lower=elbow_lower, upper=2.5, velocity=1.0),
            Joint("end", "fore", "tip", (1.0, 0, 0), kind="fixed"),
        ]
    )


def test_joint_limits_are_respected():
    # A planar pose fixes (q1, q2) uniquely; with the elbow limited to [0, 2.5] the pose of
    # (0.3, -1.0) is out of reach and (0.3, 1.0) is reachable, also from a start outside the limits.
    limited, free = planar(elbow_lower=0.0), planar(elbow_lower=-2.5)
    blocked = solve_ik(limited, free.fk([0.3, -1.0]), restarts=2)
    assert not blocked.success
    assert limited.within_limits(blocked.q)
    reachable = solve_ik(limited, free.fk([0.3, 1.0]), q0=[0.3, -1.0], pos_tol=1e-6, rot_tol=1e-6)
    assert reachable.success
    np.testing.assert_allclose(reachable.q, [0.3, 1.0], atol=1e-5)


def test_seeded_restarts_are_reproducible():
    chain = arm()
    target = random_targets(chain, 1, seed=7)[0]
    start = np.array([0.0, -1.8, 2.4, 0.0, 2.0, 0.0])  # on the limits: restarts are likely
    a = solve_ik(chain, target, q0=start, frame="tool", rng=11)
    b = solve_ik(chain, target, q0=start, frame="tool", rng=np.random.default_rng(11))
    np.testing.assert_array_equal(a.q, b.q)
    assert (a.iterations, a.restarts) == (b.iterations, b.restarts)


def test_chain_ik_delegates():
    chain = arm()
    target = random_targets(chain, 1, seed=2, frame="l5")[0]
    result = chain.ik(target, frame="l5", rot_tol=1e-3)
    assert result.success and result.rotation_error <= 1e-3
    assert pose_errors(chain, result.q, target, "l5")[0] <= 1e-3


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(target=np.eye(3)), r"\(4, 4\)"),
        (dict(pos_tol=0.0), "pos_tol"),
        (dict(max_iters=0), "max_iters"),
        (dict(restarts=-1), "restarts"),
        (dict(q0=[0.0, 0.0]), r"shape \(6,\)"),
        (dict(rotation_weight=0.0), "rotation_weight"),
    ],
)
def test_invalid_arguments(kwargs, message):
    args = {"target": np.eye(4), **kwargs}
    with pytest.raises(ValueError, match=message):
        solve_ik(arm(), **args)
    with pytest.raises(KeyError, match="unknown frame"):
        solve_ik(arm(), np.eye(4), frame="gripper")
