"""The Gen3 model against the numbers of Kinova's URDF (its joint table and reference poses,
stored in tests/data/gen3_fk_reference.json with their provenance), IK and trajectory limits."""

import math
from pathlib import Path

import numpy as np
import pytest

from empc_core.robots.chain import matrix_to_rotvec
from empc_core.robots.trajectory import plan_cartesian_path, plan_joint_motion
from empc_core.robots.kinova_gen3 import DEFAULT_UTENSIL_OFFSET, HOME, RETRACT, UTENSIL_FRAME, kinova_gen3

REPO_ROOT = Path(__file__).resolve().parents[1]

LINKS = (
    "base_link",
    "shoulder_link",
    "half_arm_1_link",
    "half_arm_2_link",
    "forearm_link",
    "spherical_wrist_1_link",
    "spherical_wrist_2_link",
    "bracelet_link",
    "end_effector_link",
)


@pytest.fixture(scope="module")
def gen3():
    return kinova_gen3()


@pytest.fixture(scope="module")
def urdf_joints(reference):
    """The URDF's joints keyed by child link: (parent, type, xyz, rpy, axis, lower, upper,
    velocity), from the stored joint table (benchmarks/gen3_reference.py read them from the file;
    ``--check`` says whether the stored table is still the file's)."""
    joints = {}
    for j in reference["joints"]:
        movable = j["type"] != "fixed"
        joints[j["child"]] = (
            j["parent"], j["type"], j["xyz"], j["rpy"], j["axis"],
            (-math.inf if j["lower"] is None else j["lower"]) if movable else None,
            (math.inf if j["upper"] is None else j["upper"]) if movable else None,
            j["velocity"],
        )
    return joints


def textbook_fk(urdf_joints, q, link="end_effector_link"):
    """``T = Π Trans(xyz)·Rz(y)·Ry(p)·Rx(r)·Rot(axis, q)`` from the base to ``link``."""
    path = []
    while link in urdf_joints:
        path.append(urdf_joints[link])
        link = urdf_joints[link][0]
    t = np.eye(4)
    values = iter(q)
    for _, kind, xyz, (r, p, y), axis, *_ in reversed(path):
        step = np.eye(4)
        step[:3, :3] = _rot_z(y) @ _rot_y(p) @ _rot_x(r)
        step[:3, 3] = xyz
        t = t @ step
        if kind != "fixed":
            assert axis == [0.0, 0.0, 1.0]
            turn = np.eye(4)
            turn[:3, :3] = _rot_z(next(values))
            t = t @ turn
    return t


def _rot_x(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rot_y(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def angle_between(a, b):
    return float(np.linalg.norm(matrix_to_rotvec(a[:3, :3] @ b[:3, :3].T)))


def joint_box(chain, fraction):
    """The limits shrunk to ``fraction`` about 0; continuous joints within ``±fraction·π``."""
    low = np.where(np.isfinite(chain.lower), chain.lower, -math.pi)
    high = np.where(np.isfinite(chain.upper), chain.upper, math.pi)
    return fraction * low, fraction * high


def test_structure(gen3):
    assert gen3.link_names == LINKS
    assert gen3.joint_names == tuple(f"joint_{i}" for i in range(1, 8))
    assert gen3.dof == 7
    assert set(gen3.frame_names) == {"camera_link", "camera_depth_frame", "camera_color_frame", UTENSIL_FRAME}


def test_readme_sanity_values(gen3):
    np.testing.assert_allclose(gen3.fk(np.zeros(7))[:3, 3], (0.0, -0.02486, 1.187385), atol=1e-5)
    np.testing.assert_allclose(gen3.fk(HOME)[:3, 3], (0.4561, 0.0020, 0.4342), atol=1e-3)


# ---------------------------------------------------------------- against the stored reference
# tests/data/gen3_fk_reference.json: the URDF's joint table (origins, axes, limits) and the poses
# of every link at 22 configurations, computed from Kinova's URDF by benchmarks/gen3_reference.py
# (independent of empc_core.robots; its provenance names the file and its SHA-256). The file
# itself is not in the project; `benchmarks/gen3_reference.py --check --urdf PATH` says whether
# the stored numbers are still that file's.

REFERENCE_FILE = Path(__file__).parent / "data" / "gen3_fk_reference.json"


@pytest.fixture(scope="module")
def reference():
    import json

    return json.loads(REFERENCE_FILE.read_text())


def test_reference_says_where_it_came_from(reference):
    prov = reference["provenance"]
    assert "ros_kortex" in prov["source_header"] and "gen3.xacro" in prov["source_header"]
    assert len(prov["source_sha256"]) == 64 and prov["generated_by"].startswith("benchmarks/gen3_reference.py")
    names = [c["name"] for c in reference["configurations"]]
    assert {"zero", "home", "retract"} <= set(names) and sum(n.startswith("joint_") for n in names) == 7


def test_fk_of_every_link_matches_the_reference(gen3, reference):
    frames = [*LINKS[1:], "camera_link", "camera_depth_frame", "camera_color_frame"]
    for config in reference["configurations"]:
        q = np.array(config["q"])
        for link in frames:
            expected = np.array(config["poses"][link])
            actual = gen3.fk(q, link)
            where = f"{link} at {config['name']}"
            assert np.linalg.norm(actual[:3, 3] - expected[:3, 3]) < 1e-9, where
            assert angle_between(actual, expected) < 1e-9, where


def test_batched_fk_matches_the_reference(gen3, reference):
    configs = reference["configurations"]
    batched = gen3.fk(np.array([c["q"] for c in configs]))
    for config, actual in zip(configs, batched, strict=True):
        expected = np.array(config["poses"]["end_effector_link"])
        assert np.linalg.norm(actual[:3, 3] - expected[:3, 3]) < 1e-9, config["name"]
        assert angle_between(actual, expected) < 1e-9, config["name"]


def test_joint_table_matches_the_reference(gen3, reference):
    movable = [j for j in reference["joints"] if j["type"] != "fixed"]
    assert [j["name"] for j in movable] == list(gen3.joint_names)
    by_name = {j["name"]: j for j in reference["joints"]}
    for joint in gen3.joints:
        ref = by_name[joint.name]
        assert (joint.parent, joint.child, joint.kind) == (ref["parent"], ref["child"], ref["type"])
        if joint.kind == "fixed":
            continue
        np.testing.assert_array_equal(joint.axis, ref["axis"])
        assert joint.lower == (-math.inf if ref["lower"] is None else ref["lower"])
        assert joint.upper == (math.inf if ref["upper"] is None else ref["upper"])
        assert joint.velocity == ref["velocity"]


def test_the_stored_poses_are_the_stored_joint_tables(reference):
    import importlib.util

    assert all(len(j["xyz"]) == 3 and len(j["rpy"]) == 3 for j in reference["joints"])
    spec = importlib.util.spec_from_file_location("gen3_reference", REPO_ROOT / "benchmarks" / "gen3_reference.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    for config in reference["configurations"]:
        poses = script.link_poses(reference["joints"], config["q"])
        for link, expected in config["poses"].items():
            np.testing.assert_allclose(poses[link], expected, atol=1e-11)


def test_fk_matches_urdf(gen3, urdf_joints):
    rng = np.random.default_rng(0)
    low, high = joint_box(gen3, 1.0)
    poses = [np.zeros(7), HOME, RETRACT, *rng.uniform(low, high, (20, 7))]
    batched = gen3.fk(np.array(poses))
    for q, from_batch in zip(poses, batched, strict=True):
        for link in LINKS[1:]:
            expected = textbook_fk(urdf_joints, q, link)
            actual = gen3.fk(q, link)
            assert np.linalg.norm(actual[:3, 3] - expected[:3, 3]) < 1e-6
            assert angle_between(actual, expected) < 1e-6
        expected = textbook_fk(urdf_joints, q)
        assert np.linalg.norm(from_batch[:3, 3] - expected[:3, 3]) < 1e-4
        assert angle_between(from_batch, expected) < 1e-4


def test_camera_frames_match_urdf(gen3, urdf_joints):
    for frame in ("camera_link", "camera_depth_frame", "camera_color_frame"):
        for q in (np.zeros(7), HOME):
            expected = textbook_fk(urdf_joints, q, frame)
            actual = gen3.fk(q, frame)
            np.testing.assert_allclose(actual, expected, atol=1e-9)


def test_limits_match_urdf(gen3, urdf_joints):
    for i, link in enumerate(LINKS[1:8]):
        _, kind, _, _, _, lower, upper, velocity = urdf_joints[link]
        assert gen3.joints[i].kind == kind
        assert gen3.lower[i] == lower and gen3.upper[i] == upper
        assert gen3.velocity_limits[i] == velocity


def test_utensil_tip_sits_on_the_flange_axis(gen3):
    for q in (HOME, RETRACT):
        flange, tip = gen3.fk(q), gen3.fk(q, UTENSIL_FRAME)
        np.testing.assert_allclose(tip[:3, :3], flange[:3, :3], atol=1e-12)
        np.testing.assert_allclose(tip[:3, 3], flange[:3, 3] + flange[:3, :3] @ DEFAULT_UTENSIL_OFFSET, atol=1e-12)
    custom = kinova_gen3(utensil_offset=(0.01, 0.0, 0.2))
    np.testing.assert_allclose(custom.fk(HOME, UTENSIL_FRAME)[:3, 3], (custom.fk(HOME) @ [0.01, 0.0, 0.2, 1.0])[:3])
    with pytest.raises(ValueError, match="utensil_offset"):
        kinova_gen3(utensil_offset=(0.0, 0.16))


def test_named_poses_are_inside_the_limits(gen3):
    assert gen3.within_limits(HOME) and gen3.within_limits(RETRACT)
    assert not HOME.flags.writeable


@pytest.mark.parametrize("frame", ["end_effector_link", UTENSIL_FRAME])
def test_ik_solves_random_reachable_targets_from_home(gen3, frame):
    rng = np.random.default_rng(42)
    targets = gen3.fk(rng.uniform(*joint_box(gen3, 0.9), (100, 7)), frame)
    solved = 0
    for target in targets:
        result = gen3.ik(target, q0=HOME, frame=frame)
        assert gen3.within_limits(result.q)
        reached = gen3.fk(result.q, frame)
        pos_err = np.linalg.norm(reached[:3, 3] - target[:3, 3])
        rot_err = angle_between(target, reached)
        assert result.success == (pos_err <= 1e-3 and rot_err <= 1e-2)
        solved += result.success
    assert solved >= 99


def assert_trajectory_within_limits(gen3, trajectory, cap, frame):
    assert np.all(gen3.within_limits(trajectory.positions))
    assert np.all(np.abs(trajectory.velocities) <= gen3.velocity_limits * (1 + 1e-9))
    jv = gen3.jacobian(trajectory.positions, frame)[:, :3, :]
    speed = np.linalg.norm(np.einsum("gij,gj->gi", jv, trajectory.velocities), axis=1)
    assert np.all(speed <= cap * (1 + 1e-9))
    tip = gen3.fk(trajectory.positions, frame)[:, :3, 3]
    assert np.all(np.linalg.norm(np.diff(tip, axis=0), axis=1) / np.diff(trajectory.times) <= cap * (1 + 1e-9))


def test_home_to_retract(gen3):
    trajectory = plan_joint_motion(gen3, HOME, RETRACT, frame=UTENSIL_FRAME)
    assert_trajectory_within_limits(gen3, trajectory, 0.15, UTENSIL_FRAME)
    np.testing.assert_allclose(trajectory.positions[[0, -1]], [HOME, RETRACT], atol=1e-12)


@pytest.mark.parametrize("seed", range(12))
def test_joint_motions_respect_position_velocity_and_cartesian_limits(gen3, seed):
    rng = np.random.default_rng(seed)
    start, goal = rng.uniform(*joint_box(gen3, 1.0), (2, 7))
    cap = float(rng.uniform(0.05, 0.3))
    trajectory = plan_joint_motion(gen3, start, goal, cart_speed_cap=cap, frame=UTENSIL_FRAME)
    assert_trajectory_within_limits(gen3, trajectory, cap, UTENSIL_FRAME)
    np.testing.assert_allclose(trajectory.positions[[0, -1]], [start, goal], atol=1e-12)


@pytest.mark.parametrize("seed", range(6))
def test_cartesian_paths_respect_limits(gen3, seed):
    rng = np.random.default_rng(seed)
    start = gen3.fk(HOME, UTENSIL_FRAME)
    waypoints = []
    pose = start
    for _ in range(2):
        pose = pose.copy()
        pose[:3, 3] += rng.uniform(-0.08, 0.08, 3)
        waypoints.append(pose)
    waypoints.append(start)
    trajectory = plan_cartesian_path(gen3, HOME, waypoints, frame=UTENSIL_FRAME)
    assert_trajectory_within_limits(gen3, trajectory, 0.15, UTENSIL_FRAME)
    end = gen3.fk(trajectory.positions[-1], UTENSIL_FRAME)
    assert np.linalg.norm(end[:3, 3] - start[:3, 3]) <= 1e-3
