"""Reference forward kinematics of the Kinova Gen3 7-DoF, computed from Kinova's published arm
description, for the Gen3 model's tests (tests/data/gen3_fk_reference.json).

Provenance: the URDF ``gen3_7dof.urdf`` that Kinova publishes in Kinovarobotics/ros_kortex
(kortex_description/robots/gen3.xacro expanded at commit 6cd75d45f4d00413d73fe2af96f4d0c7d8f234be,
arm=gen3 dof=7 vision=true, no gripper; mesh elements removed), kept read-only beside this
checkout as ``../shared/data/kinova_gen3/gen3_7dof.urdf``. This script is independent of
``empc_core.robots`` (and of its Gen3 model, ``kinova_gen3``): it parses the URDF with ``xml.etree`` and composes
``Trans(xyz)·Rz(yaw)·Ry(pitch)·Rx(roll)·Rot(axis, q)`` joint by joint in plain numpy (Rodrigues'
formula for the axis, whatever it is). It writes the pose of every link of the file in
``base_link`` at a set of joint configurations, and the joint table (type, origin ``xyz`` and
``rpy``, axis, limits: the numbers of the file, not the file), so that the tests run from the
project's own data; the URDF itself is not copied.

    .venv/bin/python benchmarks/gen3_reference.py [--urdf PATH] [--out PATH]
    .venv/bin/python benchmarks/gen3_reference.py --check [--urdf PATH]   # the stored file is still this URDF's

``--check`` recomputes the reference from the URDF and compares it with the stored file (its
SHA-256 of the URDF, every joint field and every pose to 1e-11), printing what differs; exit 1
when anything does.

The configurations: zero, the named poses home and retract of ros_kortex's MoveIt config, each
joint alone at +0.7 rad (a flipped or swapped axis shows there joint by joint), and 12 seeded
uniform draws within the limits (continuous joints within ±π).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_URDF = ROOT.parent / "shared" / "data" / "kinova_gen3" / "gen3_7dof.urdf"
DEFAULT_OUT = ROOT / "tests" / "data" / "gen3_fk_reference.json"
SEED = 20250107

# ros_kortex gen3 MoveIt config (kinova_gen3_7dof_move_it_config, named states)
HOME = [0.0, 0.26, 3.14, -2.27, 0.0, 0.96, 1.57]
RETRACT = [0.0, -0.35, 3.14, -2.54, 0.0, -0.87, 1.57]


def _floats(text: str | None, default: str) -> list[float]:
    return [float(v) for v in (text or default).split()]


def parse(urdf: Path) -> list[dict]:
    """The joints of the file in document order, each a dict of its kinematic fields."""
    joints = []
    for j in ET.parse(urdf).getroot().iter("joint"):
        origin, axis, limit = j.find("origin"), j.find("axis"), j.find("limit")
        joints.append({
            "name": j.get("name"),
            "type": j.get("type"),
            "parent": j.find("parent").get("link"),
            "child": j.find("child").get("link"),
            "xyz": _floats(origin.get("xyz") if origin is not None else None, "0 0 0"),
            "rpy": _floats(origin.get("rpy") if origin is not None else None, "0 0 0"),
            "axis": _floats(axis.get("xyz") if axis is not None else None, "1 0 0"),
            "lower": float(limit.get("lower")) if limit is not None and limit.get("lower") is not None else None,
            "upper": float(limit.get("upper")) if limit is not None and limit.get("upper") is not None else None,
            "velocity": float(limit.get("velocity")) if limit is not None and limit.get("velocity") else None,
        })
    return joints


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF convention: fixed-axis roll about x, then pitch about y, then yaw about z."""
    cr, sr, cp, sp, cy, sy = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def axis_angle(axis, angle: float) -> np.ndarray:
    """Rodrigues' rotation by ``angle`` about the unit vector along ``axis``."""
    k = np.asarray(axis, dtype=float)
    k = k / np.linalg.norm(k)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * kx + (1 - math.cos(angle)) * kx @ kx


def link_poses(joints: list[dict], q) -> dict[str, np.ndarray]:
    """The 4×4 pose in the root link of every link, ``q`` the movable joints in file order."""
    by_child = {j["child"]: j for j in joints}
    movable = [j["name"] for j in joints if j["type"] != "fixed"]
    value = dict(zip(movable, q, strict=True))
    root = next(j["parent"] for j in joints if j["parent"] not in by_child)
    poses = {root: np.eye(4)}

    def pose(link: str) -> np.ndarray:
        if link not in poses:
            j = by_child[link]
            step = np.eye(4)
            step[:3, :3] = rpy_matrix(*j["rpy"])
            step[:3, 3] = j["xyz"]
            turn = np.eye(4)
            if j["type"] in ("revolute", "continuous"):
                turn[:3, :3] = axis_angle(j["axis"], value[j["name"]])
            elif j["type"] == "prismatic":
                turn[:3, 3] = np.asarray(j["axis"]) * value[j["name"]]
            poses[link] = pose(j["parent"]) @ step @ turn
        return poses[link]

    for j in joints:
        pose(j["child"])
    return poses


def configurations(joints: list[dict]) -> dict[str, list[float]]:
    movable = [j for j in joints if j["type"] != "fixed"]
    out = {"zero": [0.0] * len(movable), "home": HOME, "retract": RETRACT}
    for i in range(len(movable)):
        q = [0.0] * len(movable)
        q[i] = 0.7
        out[f"joint_{i + 1}_at_0.7"] = q
    rng = np.random.default_rng(SEED)
    low = np.array([-math.pi if j["lower"] is None else j["lower"] for j in movable])
    high = np.array([math.pi if j["upper"] is None else j["upper"] for j in movable])
    for k in range(12):
        out[f"random_{k}"] = [float(x) for x in rng.uniform(low, high)]
    return out


def _dumps(reference: dict) -> str:
    """JSON with one line per joint and one line per link pose (a readable diff)."""
    lines = ["{", f' "provenance": {json.dumps(reference["provenance"], indent=2)},'.replace("\n", "\n "), ' "joints": [']
    lines += [f"  {json.dumps(j)}," for j in reference["joints"]]
    lines[-1] = lines[-1].rstrip(",")
    lines += [" ],", ' "configurations": [']
    for i, c in enumerate(reference["configurations"]):
        lines.append(f'  {{"name": {json.dumps(c["name"])}, "q": {json.dumps(c["q"])}, "poses": {{')
        items = list(c["poses"].items())
        for k, (link, t) in enumerate(items):
            lines.append(f"   {json.dumps(link)}: {json.dumps(t)}" + ("," if k < len(items) - 1 else ""))
        lines.append("  }}" + ("," if i < len(reference["configurations"]) - 1 else ""))
    lines += [" ]", "}"]
    return "\n".join(lines) + "\n"


JOINT_FIELDS = ("name", "type", "parent", "child", "xyz", "rpy", "axis", "lower", "upper", "velocity")


def differences(stored: dict, fresh: dict, atol: float = 1e-11) -> list[str]:
    """What differs between a stored reference and one computed afresh from the URDF."""
    found = []
    if stored["provenance"]["source_sha256"] != fresh["provenance"]["source_sha256"]:
        found.append(f"source_sha256 {stored['provenance']['source_sha256']} != {fresh['provenance']['source_sha256']}")
    if stored["joints"] != fresh["joints"]:
        for a, b in zip(stored["joints"], fresh["joints"]):
            if a != b:
                found.append(f"joint {b['name']}: stored {a}, the URDF gives {b}")
        if len(stored["joints"]) != len(fresh["joints"]):
            found.append(f"{len(stored['joints'])} joints stored, the URDF has {len(fresh['joints'])}")
    for a, b in zip(stored["configurations"], fresh["configurations"]):
        for link, pose in b["poses"].items():
            if link not in a["poses"] or not np.allclose(a["poses"][link], pose, rtol=0, atol=atol):
                found.append(f"{b['name']}: pose of {link}")
    return found


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--urdf", type=Path, default=DEFAULT_URDF)
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    ap.add_argument("--check", action="store_true", help="compare the stored --out file with the URDF; write nothing")
    args = ap.parse_args(argv)
    data = args.urdf.read_bytes()
    joints = parse(args.urdf)
    configs = configurations(joints)
    header = ET.parse(args.urdf).getroot()
    comment = next((line.strip() for line in data.decode().splitlines() if "Expanded with" in line), "")
    reference = {
        "provenance": {
            "source": "Kinova Gen3 7-DoF URDF (Kinovarobotics/ros_kortex, kortex_description), "
                      "../shared/data/kinova_gen3/gen3_7dof.urdf",
            "source_header": comment.removeprefix("<!--").strip(),
            "source_sha256": hashlib.sha256(data).hexdigest(),
            "robot": header.get("name"),
            "generated_by": "benchmarks/gen3_reference.py (xml.etree + numpy; independent of empc_core.robots)",
            "command": ".venv/bin/python benchmarks/gen3_reference.py",
            "convention": "pose[link] = 4x4 homogeneous transform of the link frame in base_link, row-major; "
                          "q in radians, movable joints in file order",
        },
        "joints": [{k: j[k] for k in JOINT_FIELDS} for j in joints],
        "configurations": [],
    }
    for name, q in configs.items():
        poses = link_poses(joints, q)
        reference["configurations"].append({
            "name": name, "q": [float(x) for x in q],
            "poses": {link: [[round(float(v), 12) for v in row] for row in t] for link, t in poses.items()},
        })
    if args.check:
        found = differences(json.loads(args.out.read_text()), reference)
        for line in found:
            print(line)
        print(f"{args.out}: " + (f"{len(found)} differences from {args.urdf}" if found else
                                 f"the same as {args.urdf} (sha256 {reference['provenance']['source_sha256'][:12]}…): "
                                 f"{len(reference['joints'])} joints, {len(configs)} configurations"))
        return 1 if found else 0
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(_dumps(reference))
    print(f"{args.out}: {len(configs)} configurations × {len(reference['configurations'][0]['poses'])} links "
          f"from {args.urdf} (sha256 {reference['provenance']['source_sha256'][:12]}…)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
