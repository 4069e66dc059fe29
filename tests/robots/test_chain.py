import math

import numpy as np
import pytest

from empc_core.robots.chain import Joint, KinematicChain, matrix_to_rotvec, rotvec_to_matrix, rpy_to_matrix

L1, L2 = 1.0, 0.5  # [m]


def _pose(xyz, rpy):
    t = np.eye(4)
    t[:3, :3] = rpy_to_matrix(rpy)
    t[:3, 3] = xyz
    return t


PROBE = _pose((0.0, 0.02, 0.1), (0.1, 0.2, 0.3))


def planar(frames=None) -> KinematicChain:
    """Two links in the xy plane: ``tip = (L1 cos q1 + L2 cos(q1+q2), L1 sin q1 + L2 sin(q1+q2), 0)``."""
    return KinematicChain(
        [
            Joint("shoulder", "base", "upper", kind="revolute", lower=-3.0, upper=3.0, velocity=1.0),
            Joint("elbow", "upper", "fore", origin_xyz=(L1, 0, 0), lower=-2.5, upper=2.5, velocity=2.0),
            Joint("wrist", "fore", "tip", origin_xyz=(L2, 0, 0), kind="fixed"),
        ],
        frames,
    )


def skewed() -> KinematicChain:
    """A spatial chain with tilted, negative and x axes and non-trivial origins."""
    return KinematicChain(
        [
            Joint("a", "l0", "l1", (0.1, 0.0, 0.3), (0.2, -0.1, 0.4), (0, 0, 1), "continuous", velocity=1.0),
            Joint("b", "l1", "l2", (0.0, 0.2, 0.1), (1.5708, 0.0, 0.0), (1, 1, 0), "revolute", -2.0, 2.0, 1.0),
            Joint("c", "l2", "l3", (0.3, 0.0, 0.0), (0.0, 0.3, -0.2), (0, 0, -1), "revolute", -1.0, 1.5, 1.0),
            Joint("d", "l3", "l4", (0.0, 0.0, 0.25), (0.0, 0.0, 0.0), (1, 0, 0), "continuous", velocity=1.0),
            Joint("e", "l4", "l5", (0.05, 0.05, 0.1), (3.1416, 0.0, 0.0), kind="fixed"),
        ],
        {"probe": ("l5", PROBE)},
    )


def textbook_fk(chain: KinematicChain, q, link: str) -> np.ndarray:
    """``Π T_origin · Rot(axis, q)`` with 4×4 products: the reference for the compiled recursion."""
    t = np.eye(4)
    values = iter(q)
    for joint in chain.joints:
        t = t @ _pose(joint.origin_xyz, joint.origin_rpy)
        if joint.movable:
            rot = np.eye(4)
            rot[:3, :3] = rotvec_to_matrix(np.asarray(joint.axis) * next(values))
            t = t @ rot
        if joint.child == link:
            return t
    raise AssertionError(link)


def test_planar_fk_matches_hand_computation():
    chain = planar()
    for q1, q2 in [(0.0, 0.0), (math.pi / 2, -math.pi / 2), (0.3, 1.1), (-2.0, 2.4)]:
        t = chain.fk([q1, q2])
        expected = (L1 * math.cos(q1) + L2 * math.cos(q1 + q2), L1 * math.sin(q1) + L2 * math.sin(q1 + q2), 0.0)
        np.testing.assert_allclose(t[:3, 3], expected, atol=1e-12)
        c, s = math.cos(q1 + q2), math.sin(q1 + q2)
        np.testing.assert_allclose(t[:3, :3], [[c, -s, 0], [s, c, 0], [0, 0, 1]], atol=1e-12)
        np.testing.assert_allclose(t[3], [0, 0, 0, 1])
    np.testing.assert_allclose(chain.fk([math.pi / 2, -math.pi / 2])[:3, 3], (L2, L1, 0.0), atol=1e-12)
    np.testing.assert_allclose(chain.fk([0.0, 0.0], "fore")[:3, 3], (L1, 0.0, 0.0), atol=1e-12)
    np.testing.assert_allclose(chain.fk([0.7, 0.2], "base"), np.eye(4))


def test_attributes():
    chain = planar()
    assert chain.joint_names == ("shoulder", "elbow")
    assert chain.link_names == ("base", "upper", "fore", "tip")
    assert chain.dof == 2 and chain.base_link == "base" and chain.tip_link == "tip"
    np.testing.assert_array_equal(chain.lower, [-3.0, -2.5])
    np.testing.assert_array_equal(chain.upper, [3.0, 2.5])
    np.testing.assert_array_equal(chain.velocity_limits, [1.0, 2.0])
    with pytest.raises(ValueError):
        chain.lower[0] = 0.0  # read-only
    assert skewed().frame_names == ("probe",)
    assert skewed().lower[0] == -math.inf


def test_extra_frame_offset():
    offset = _pose((0.1, 0.0, 0.0), (0.0, 0.0, math.pi / 2))
    chain = planar({"pen": ("tip", offset)})
    q = np.array([0.4, -0.9])
    np.testing.assert_allclose(chain.fk(q, "pen"), chain.fk(q) @ offset, atol=1e-12)


def test_compiled_fk_matches_textbook_product():
    chain = skewed()
    rng = np.random.default_rng(3)
    for q in rng.uniform(-1.0, 1.0, (20, chain.dof)):
        for link in chain.link_names[1:]:
            np.testing.assert_allclose(chain.fk(q, link), textbook_fk(chain, q, link), atol=1e-12)
        np.testing.assert_allclose(chain.fk(q, "probe"), textbook_fk(chain, q, "l5") @ PROBE, atol=1e-12)


def test_batched_fk_equals_looped():
    chain = skewed()
    q = np.random.default_rng(4).uniform(-1.0, 1.0, (37, chain.dof))
    for frame in (None, "l2", "probe", "l0"):
        batched = chain.fk(q, frame)
        assert batched.shape == (37, 4, 4)
        np.testing.assert_allclose(batched, np.stack([chain.fk(row, frame) for row in q]), atol=1e-13)
    frames = chain.fk_all(q)
    assert list(frames) == [*chain.link_names, "probe"]
    np.testing.assert_allclose(frames["probe"], chain.fk(q, "probe"), atol=1e-13)
    single = chain.fk_all(q[5])
    np.testing.assert_allclose(single["l3"], chain.fk(q[5], "l3"), atol=1e-13)


def numeric_jacobian(chain, q, frame, h=1e-6):
    jac = np.zeros((6, chain.dof))
    t0 = chain.fk(q, frame)
    for i in range(chain.dof):
        dq = np.zeros(chain.dof)
        dq[i] = h
        plus, minus = chain.fk(q + dq, frame), chain.fk(q - dq, frame)
        jac[:3, i] = (plus[:3, 3] - minus[:3, 3]) / (2 * h)
        jac[3:, i] = (
            matrix_to_rotvec(plus[:3, :3] @ t0[:3, :3].T) - matrix_to_rotvec(minus[:3, :3] @ t0[:3, :3].T)
        ) / (2 * h)
    return jac


@pytest.mark.parametrize("frame", [None, "probe", "l2", "l3"])
def test_jacobian_matches_finite_differences(frame):
    chain = skewed()
    rng = np.random.default_rng(5)
    qs = rng.uniform(-1.0, 1.0, (10, chain.dof))
    for q in qs:
        np.testing.assert_allclose(chain.jacobian(q, frame), numeric_jacobian(chain, q, frame), atol=1e-7)
    np.testing.assert_allclose(chain.jacobian(qs, frame), np.stack([chain.jacobian(q, frame) for q in qs]), atol=1e-13)


def test_planar_jacobian_by_hand():
    q1, q2 = 0.3, 0.8
    jac = planar().jacobian([q1, q2])
    s1, c1, s12, c12 = math.sin(q1), math.cos(q1), math.sin(q1 + q2), math.cos(q1 + q2)
    expected = np.array(
        [
            [-L1 * s1 - L2 * s12, -L2 * s12],
            [L1 * c1 + L2 * c12, L2 * c12],
            [0, 0],
            [0, 0],
            [0, 0],
            [1, 1],
        ]
    )
    np.testing.assert_allclose(jac, expected, atol=1e-12)
    # joints beyond the frame do not move it
    np.testing.assert_allclose(planar().jacobian([q1, q2], "upper")[:, 1], 0.0)


def test_within_limits():
    chain = planar()
    assert chain.within_limits([0.0, 2.5])
    assert not chain.within_limits([0.0, 2.6])
    assert chain.within_limits([0.0, 2.6], tol=0.2)
    np.testing.assert_array_equal(chain.within_limits([[0, 0], [3.1, 0], [0, -2.6]]), [True, False, False])
    assert skewed().within_limits([100.0, 0.0, 0.0, -100.0])  # continuous joints are unlimited


def test_unknown_frame_lists_known_frames():
    with pytest.raises(KeyError, match=r"unknown frame 'hand'.*'base'.*'tip'"):
        planar().fk([0, 0], "hand")
    with pytest.raises(KeyError, match="probe"):
        skewed().jacobian(np.zeros(4), "nowhere")


@pytest.mark.parametrize("q", [[0.0], [0.0, 0.0, 0.0], np.zeros((3, 3)), np.zeros((2, 2, 2)), 0.0])
def test_wrong_q_shape_names_expected_shape(q):
    with pytest.raises(ValueError, match=r"shape \(2,\) or \(N, 2\)"):
        planar().fk(q)
    with pytest.raises(ValueError, match=r"shape \(2,\)"):
        planar().jacobian(q)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(kind="prismatic", lower=-1, upper=1), "kind"),
        (dict(lower=-1.0), "finite limits"),
        (dict(lower=1.0, upper=-1.0), "finite limits"),
        (dict(kind="continuous", lower=-1.0, upper=1.0), "continuous"),
        (dict(axis=(0, 0, 0), lower=-1, upper=1), "axis"),
        (dict(axis=(0, 1), lower=-1, upper=1), "axis"),
        (dict(origin_xyz=(0, math.nan, 0), lower=-1, upper=1), "origin_xyz"),
        (dict(origin_rpy="abc", lower=-1, upper=1), "origin_rpy"),
        (dict(lower=-1, upper=1, velocity=0.0), "velocity"),
    ],
)
def test_joint_validation_names_joint_and_field(kwargs, message):
    with pytest.raises(ValueError, match=message) as info:
        Joint("j7", "a", "b", **kwargs)
    assert "'j7'" in str(info.value)


def test_joint_normalises_axis_and_ignores_axis_of_fixed_joints():
    assert Joint("j", "a", "b", axis=(0, 0, 2), lower=-1, upper=1).axis == (0.0, 0.0, 1.0)
    assert not Joint("f", "a", "b", axis=(0, 0, 0), kind="fixed").movable
    with pytest.raises(ValueError, match="same link"):
        Joint("j", "a", "a", kind="fixed")


def test_chain_validation():
    a = Joint("a", "l0", "l1", kind="continuous")
    with pytest.raises(ValueError, match="at least one joint"):
        KinematicChain([])
    with pytest.raises(ValueError, match=r"joint 'b': parent 'l5'"):
        KinematicChain([a, Joint("b", "l5", "l2", kind="continuous")])
    with pytest.raises(ValueError, match="unique"):
        KinematicChain([a, Joint("a", "l1", "l2", kind="continuous")])
    with pytest.raises(ValueError, match="each link once"):
        KinematicChain([a, Joint("b", "l1", "l0", kind="continuous")])
    with pytest.raises(ValueError, match="unknown link 'l9'"):
        KinematicChain([a], {"f": ("l9", np.eye(4))})
    with pytest.raises(ValueError, match="clashes"):
        KinematicChain([a], {"l1": ("l0", np.eye(4))})
    with pytest.raises(ValueError, match="rotation"):
        KinematicChain([a], {"f": ("l1", np.diag([1.0, 2.0, 1.0, 1.0]))})
    with pytest.raises(ValueError, match=r"\(4, 4\)"):
        KinematicChain([a], {"f": ("l1", np.eye(3))})


@pytest.mark.parametrize(
    "w",
    [
        (0.1, 0.2, -0.3),
        (0.0, 0.0, 0.0),
        (1e-9, -2e-9, 0.0),
        (0.0, 0.0, math.pi),
        (math.pi / math.sqrt(2), -math.pi / math.sqrt(2), 0.0),
        tuple(np.array([0.3, -2.9, 0.2]) / np.linalg.norm([0.3, -2.9, 0.2]) * (math.pi - 1e-7)),
        tuple(np.array([1.0, 1.0, 1.0]) / math.sqrt(3) * 2.9),
    ],
)
def test_rotation_vector_round_trip(w):
    rot = rotvec_to_matrix(w)
    np.testing.assert_allclose(rot @ rot.T, np.eye(3), atol=1e-12)
    back = matrix_to_rotvec(rot)
    if abs(np.linalg.norm(w) - math.pi) < 1e-6:  # ±axis describe the same half-turn
        np.testing.assert_allclose(rotvec_to_matrix(back), rot, atol=1e-9)
        assert np.linalg.norm(back) == pytest.approx(math.pi, abs=1e-6)
    else:
        np.testing.assert_allclose(back, w, atol=1e-9)


def test_rpy_is_fixed_axis_xyz():
    r, p, y = 0.3, -0.4, 1.1
    expected = rotvec_to_matrix((0, 0, y)) @ rotvec_to_matrix((0, p, 0)) @ rotvec_to_matrix((r, 0, 0))
    np.testing.assert_allclose(rpy_to_matrix((r, p, y)), expected, atol=1e-12)


@pytest.mark.parametrize("frame", [None, "probe", "l2", "l0"])
def test_batched_jacobian_has_the_bits_of_np_cross(frame):
    """The batched Jacobian's linear rows are z × (p − o) written out; they must be the very
    numbers np.cross gives (planned durations, hence every recorded run, depend on them)."""
    chain = skewed()
    qs = np.random.default_rng(11).uniform(-3.0, 3.0, (257, chain.dof))
    jac = chain.jacobian(qs, frame)
    ref = chain._frame(frame)
    states = chain._propagate(qs, ref.link)
    target = chain._pose_batch(states[ref.link], ref)[:, :3, 3]
    expected = np.zeros_like(jac)
    for i, link in enumerate(chain._joint_link):
        if link > ref.link:
            break
        cols, pos = states[link]
        expected[:, :3, i] = np.cross(cols[2].T, target - pos.T)
        expected[:, 3:, i] = cols[2].T
    assert jac.tobytes() == expected.tobytes()


def test_pose_check_gives_np_allclose_verdicts():
    from empc_core.robots.rotations import check_pose

    rng = np.random.default_rng(2)
    for scale in (0.0, 1e-7, 4e-7, 1e-6, 3e-6, 1e-3):
        for _ in range(50):
            pose = np.eye(4)
            pose[:3, :3] = rotvec_to_matrix(rng.normal(size=3)) + scale * rng.normal(size=(3, 3))
            pose[3] = [0.0, 0.0, 0.0, 1.0] + scale * 1e-3 * rng.normal(size=4)
            if rng.random() < 0.2:
                pose[:3, :3] *= -1.0  # a reflection
            rot = pose[:3, :3]
            ok = (np.allclose(rot @ rot.T, np.eye(3), atol=1e-6) and np.linalg.det(rot) > 0
                  and np.allclose(pose[3], (0.0, 0.0, 0.0, 1.0)))
            try:
                checked = check_pose(pose, "pose")
            except ValueError:
                assert not ok
            else:
                assert ok and checked.tobytes() == pose.tobytes()
