"""`empc export`: every event, every step's numbers, the arm and every picture of a log, read
back with mcap's reader and with rosbags', against values worked out by hand and the log."""

from __future__ import annotations

import base64
import io
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from empc_core.cli import main

sys.path.insert(0, str(Path(__file__).resolve().parent))  # export_helpers, beside this file
from export_helpers import HOME, REACH, mcap_metadata, read_mcap, read_rosbag2, small_session, write_log  # noqa: E402

pytest.importorskip("mcap")
ROOT = Path(__file__).resolve().parents[2]


def export(capsys, *args: str) -> str:
    code = main(["export", *map(str, args)])
    out = capsys.readouterr()
    assert code == 0, out.err
    return out.err


def by_topic(messages, topic):
    return [m for m in messages if m["topic"] == topic]


def test_a_hand_made_session_gives_the_numbers_and_times_worked_out_by_hand(tmp_path, capsys):
    log = write_log(tmp_path / "s.jsonl", small_session(t0=1000.0))
    export(capsys, log, "--to", tmp_path / "s.mcap")
    messages = read_mcap(tmp_path / "s.mcap")
    # every event on its own channel, as logged with its session
    events = [m for m in messages if m["topic"].startswith("/events/")]
    logged = [json.loads(line) for line in log.read_text(encoding="utf-8").splitlines()]
    assert [m["data"] for m in events] == [{**e, "session": 1} for e in logged]
    assert all(m["topic"] == f"/events/{m['data']['event']}" and m["schema"] == f"empc.{m['data']['event']}"
               for m in events)
    assert [m["log_time"] for m in events] == [round(e["logged_at"] * 1000) * 1_000_000 for e in logged]
    # the per-step numbers at each step_end's time
    assert [(m["log_time"], m["data"]) for m in by_topic(messages, "/engagement")] == [
        (1_005_700_000_000, {"session": 1, "run_id": "r1", "t": 1, "g_t": 0.61, "g_des": 0.5, "estimate": 0.55,
                             "estimate_sd": 0.05, "estimate_lo": 0.47, "estimate_hi": 0.63}),
        (1_007_100_000_000, {"session": 1, "run_id": "r1", "t": 2, "g_t": 0.58, "g_des": 0.5})]
    assert [(m["log_time"], m["data"]["w_t"], m["data"]["tau_w"]) for m in by_topic(messages, "/workload")] == [
        (1_005_700_000_000, 0.2, 0.4), (1_007_100_000_000, 0.15, 0.4)]
    # the arm: home at the start; step 1's knots from its motion event (1004.3 s); step 2 has no
    # motion event, so its knots end at the attempt (1007.0 s) and start 1.0 s (its duration) before
    joints = by_topic(messages, "/arm/joint_states")
    assert [m["log_time"] for m in joints] == [1_000_000_000_000, 1_004_300_000_000, 1_004_900_000_000,
                                               1_005_500_000_000, 1_006_000_000_000, 1_006_500_000_000,
                                               1_007_000_000_000]
    assert [m["data"]["position"] for m in joints] == [HOME, HOME, REACH, HOME, HOME, REACH, HOME]
    assert joints[2]["data"]["header"]["stamp"] == {"sec": 1004, "nanosec": 900_000_000}
    assert all(m["data"]["name"] == [f"joint_{k}" for k in range(1, 8)] for m in joints)
    assert all(m["schema"] == "sensor_msgs/msg/JointState" for m in joints)
    # the person's marks: on a blank surface of the logged size (the log has no picture)
    (marks,) = by_topic(messages, "/answer/marks")
    from PIL import Image

    image = np.asarray(Image.open(io.BytesIO(base64.b64decode(marks["data"]["data"]))))
    assert image.shape == (80, 100, 3) and marks["data"]["format"] == "png"
    assert tuple(image[40, 30]) == (255, 214, 0)  # the point at (30.5, 40.5) px, filled
    assert tuple(image[5, 5]) in {(236, 236, 236), (210, 210, 210)}  # the blank surface
    assert marks["log_time"] == 1_004_250_000_000 and marks["data"]["frame_id"] == "query_1"
    assert not by_topic(messages, "/query/image")
    meta = mcap_metadata(tmp_path / "s.mcap")
    assert meta["empc"]["unfinished_sessions"] == "" and "no question pictures" in meta["empc"]["pictures"]
    assert meta["empc.session.1"] == {"run_id": "r1", "steps": "2", "finished": "true", "domain": "picture",
                                      "policy": "EMPC", "seed": "3"}


def test_the_link_frames_compose_to_the_robots_forward_kinematics(tmp_path, capsys):
    from scipy.spatial.transform import Rotation

    from empc_core.plugins import load_robot

    log = write_log(tmp_path / "s.jsonl", small_session())
    export(capsys, log, "--to", tmp_path / "s.mcap")
    messages = read_mcap(tmp_path / "s.mcap")
    frames = by_topic(messages, "/tf")
    joints = by_topic(messages, "/arm/joint_states")
    assert [m["log_time"] for m in frames] == [m["log_time"] for m in joints]
    chain = load_robot("kinova_gen3")
    for frame, joint in zip(frames, joints):
        pose = {}
        for tf in frame["data"]["transforms"]:
            m = np.eye(4)
            m[:3, :3] = Rotation.from_quat([tf["rotation"][k] for k in "xyzw"]).as_matrix()
            m[:3, 3] = [tf["translation"][k] for k in "xyz"]
            pose[tf["child_frame_id"]] = (tf["parent_frame_id"], m)

        def in_base(name):
            if name == "base_link":
                return np.eye(4)
            parent, m = pose[name]
            return in_base(parent) @ m

        q = np.array(joint["data"]["position"])
        for name in ("end_effector_link", "utensil_tip", "camera_color_frame"):
            np.testing.assert_allclose(in_base(name), chain.fk(q, name), atol=1e-6)


def test_several_sessions_one_file_each_message_names_its_session_or_one_file_per_session(tmp_path, capsys):
    log = write_log(tmp_path / "two.jsonl", small_session(t0=1000.0), run_id="r1")
    write_log(log, small_session(t0=2000.0, robot=False), run_id="r2")
    export(capsys, log, "--to", tmp_path / "all.mcap")
    messages = read_mcap(tmp_path / "all.mcap")
    json_messages = [m for m in messages if "session" in m["data"]]
    assert {m["data"]["session"] for m in json_messages} == {1, 2}
    assert all(m["data"]["run_id"] == ("r1" if m["data"]["session"] == 1 else "r2") for m in json_messages)
    assert all(m["log_time"] < 2_000_000_000_000 for m in json_messages if m["data"]["session"] == 1)
    assert len(by_topic(messages, "/engagement")) == 4
    # session 2 names no robot: no joint states of its own (its trajectories name joint_1 ... without frames)
    second = [m for m in by_topic(messages, "/arm/joint_states") if m["log_time"] >= 2_000_000_000_000]
    assert len(second) == 6 and not [m for m in by_topic(messages, "/tf") if m["log_time"] >= 2_000_000_000_000]

    err = export(capsys, log, "--to", tmp_path / "each.mcap", "--split")
    one, two = read_mcap(tmp_path / "each-1.mcap"), read_mcap(tmp_path / "each-2.mcap")
    assert not (tmp_path / "each.mcap").exists()
    assert one + two == messages  # the same messages, split where the sessions are
    assert {m["data"].get("session") for m in two} - {None} == {2}
    export(capsys, log, "--to", tmp_path / "second.mcap", "--session", "2")
    assert read_mcap(tmp_path / "second.mcap") == two
    assert mcap_metadata(tmp_path / "second.mcap")["empc"]["sessions"] == "2"
    assert err == ""


@pytest.mark.slow
def test_a_real_run_every_event_step_and_picture_with_valid_schemas(tmp_path, capsys):
    """A feeding run (the embodied Gen3) with its pictures logged, exported to MCAP and to rosbag2."""
    from jsonschema import Draft202012Validator

    log = tmp_path / "run.jsonl"
    assert main(["run", str(ROOT / "configs" / "feeding.yaml"), "--log", str(log), "--pictures", "--quiet"]) == 0
    capsys.readouterr()
    logged = [json.loads(line) for line in log.read_text(encoding="utf-8").splitlines()]
    export(capsys, log, "--to", tmp_path / "run.mcap")
    messages = read_mcap(tmp_path / "run.mcap")
    events = [m for m in messages if m["topic"].startswith("/events/")]
    assert [m["data"] for m in events] == [{**e, "session": 1} for e in logged]
    for topic in {m["topic"] for m in messages}:  # a headless run: every channel's times only go forward
        times = [m["log_time"] for m in messages if m["topic"] == topic]
        assert times == sorted(times), topic
    assert any(m["data"]["clock"] == "model" for m in messages if m["topic"] == "/arm/clock")
    validators = {}
    for m in messages:
        assert m["schema_encoding"] == "jsonschema" and m["encoding"] == "json"
        if m["schema"] not in validators:
            Draft202012Validator.check_schema(m["schema_data"])
            validators[m["schema"]] = Draft202012Validator(m["schema_data"])
        errors = [e.message for e in validators[m["schema"]].iter_errors(m["data"])]
        assert not errors, (m["topic"], errors)
    steps = [e for e in logged if e["event"] == "step_end"]
    engagement = by_topic(messages, "/engagement")
    assert [(m["data"]["t"], m["data"]["g_t"], m["data"]["g_des"], m["data"]["estimate_lo"], m["data"]["estimate_hi"])
            for m in engagement] == [(e["t"], e["engagement"], e["g_des"], e["estimate_lo"], e["estimate_hi"])
                                     for e in steps]
    assert [(m["data"]["w_t"], m["data"]["tau_w"]) for m in by_topic(messages, "/workload")] == [
        (e["workload"], e["tau_w"]) for e in steps]
    pictures = [e for e in logged if e["event"] == "picture"]
    queries = [e for e in logged if e["event"] == "query"]
    assert pictures and len([p for p in pictures if p["which"] == "image"]) == len(queries)
    for which in ("image", "context"):
        shown = [m["data"]["data"] for m in by_topic(messages, f"/query/{which}")]
        assert shown == [p["data"] for p in pictures if p["which"] == which]
    drawn = [e for e in logged if e["event"] == "answer" and isinstance(e.get("value"), dict)]
    assert drawn and len(by_topic(messages, "/answer/marks")) == len(drawn)
    knots = sum(len(e["info"]["trajectory"]["times"]) for e in logged
                if e["event"] == "attempt" and "trajectory" in e.get("info", {}))
    assert len(by_topic(messages, "/arm/joint_states")) == knots + 1  # and the home pose
    assert "as logged" in mcap_metadata(tmp_path / "run.mcap")["empc"]["pictures"]

    pytest.importorskip("rosbags")
    export(capsys, log, "--to", tmp_path / "bag", "--format", "rosbag2")
    bag = read_rosbag2(tmp_path / "bag")
    types = {m["topic"]: m["type"] for m in bag}
    assert types["/events/step_end"] == "std_msgs/msg/String" and types["/engagement/g_t"] == "std_msgs/msg/Float64"
    assert types["/arm/joint_states"] == "sensor_msgs/msg/JointState" and types["/tf"] == "tf2_msgs/msg/TFMessage"
    assert types["/query/image"] == types["/answer/marks"] == "sensor_msgs/msg/CompressedImage"
    bag_events = [m for m in bag if m["topic"].startswith("/events/")]
    # (rosbags reads in time order, the MCAP below is in file order: compare them sorted by time)
    assert sorted((m["time"], m["topic"], m["msg"].data) for m in bag_events) == sorted(
        (m["log_time"], m["topic"], json.dumps(m["data"], ensure_ascii=False, separators=(",", ":"))) for m in events)
    for field, topic in (("g_t", "/engagement/g_t"), ("g_des", "/engagement/g_des"),
                         ("estimate", "/engagement/estimate"), ("estimate_hi", "/engagement/estimate_hi")):
        assert [m["msg"].data for m in bag if m["topic"] == topic] == [m["data"][field] for m in engagement]
    assert [m["msg"].data for m in bag if m["topic"] == "/workload/w_t"] == [e["workload"] for e in steps]
    bag_joints = sorted(((m["time"], m["msg"].header.stamp.sec, m["msg"].header.stamp.nanosec, list(m["msg"].name),
                          list(m["msg"].position)) for m in bag if m["topic"] == "/arm/joint_states"))
    assert bag_joints == sorted((m["log_time"], m["data"]["header"]["stamp"]["sec"],
                                 m["data"]["header"]["stamp"]["nanosec"], m["data"]["name"], m["data"]["position"])
                                for m in by_topic(messages, "/arm/joint_states"))
    for topic in ("/query/image", "/query/context", "/answer/marks"):
        assert [bytes(m["msg"].data) for m in bag if m["topic"] == topic] == [
            base64.b64decode(m["data"]["data"]) for m in by_topic(messages, topic)]
    tf_bag = sorted((m["time"], [(t.header.frame_id, t.child_frame_id, t.transform.translation.x,
                                  t.transform.rotation.w) for t in m["msg"].transforms])
                    for m in bag if m["topic"] == "/tf")
    assert tf_bag == sorted((m["log_time"], [(t["parent_frame_id"], t["child_frame_id"], t["translation"]["x"],
                                              t["rotation"]["w"]) for t in m["data"]["transforms"]])
                            for m in by_topic(messages, "/tf"))
    metadata = (tmp_path / "bag" / "metadata.yaml").read_text(encoding="utf-8")
    assert "storage_identifier: mcap" in metadata and f"message_count: {len(bag)}" in metadata


def test_a_nan_in_the_log_becomes_null_not_invalid_json(tmp_path, capsys):
    events = small_session()
    events[1]["confidence"] = float("nan")
    log = tmp_path / "nan.jsonl"
    write_log(log, events)
    assert "NaN" in log.read_text(encoding="utf-8")
    export(capsys, log, "--to", tmp_path / "nan.mcap")
    (decision, *_) = by_topic(read_mcap(tmp_path / "nan.mcap"), "/events/decision")
    assert decision["data"]["confidence"] is None


def test_a_headless_run_is_laid_out_on_the_model_clock_and_the_measured_arm_has_its_own_channel(tmp_path, capsys):
    """Two motions of 1.2 s logged a millisecond apart (a run not played in real time): the second
    starts 1 ms after the first ends (times by hand); the measured arm keeps its own times."""
    knots = {"times": [0.0, 0.6, 1.2], "positions": [HOME, REACH, HOME]}
    events = [
        {"event": "session_start", "seed": 1, "domain": "picture", "policy": "EMPC", "T": 2, "g_des": 0.5,
         "tau_w": 0.4, "robot": "kinova_gen3", "robot_home": HOME, "logged_at": 1000.0},
        {"event": "motion", "t": 1, "attempt": 0, "skill": "poke", "target": "a", "assisted": False,
         "logged_at": 1000.010},
        {"event": "attempt", "t": 1, "attempt": 0, "skill": "poke", "target": "a", "success": True,
         "assisted": False, "reason": "", "info": {"trajectory": knots}, "logged_at": 1000.011},
        {"event": "motion", "t": 2, "attempt": 0, "skill": "poke", "target": "b", "assisted": False,
         "logged_at": 1000.012},
        {"event": "arm_measured", "t": 2, "attempt": 0, "joint_names": [f"joint_{k}" for k in range(1, 8)],
         "samples": [[1000.5, HOME], [1000.4, REACH], [1000.6, REACH]], "logged_at": 1000.0125},
        {"event": "attempt", "t": 2, "attempt": 0, "skill": "poke", "target": "b", "success": True,
         "assisted": False, "reason": "", "info": {"trajectory": knots}, "logged_at": 1000.013},
        {"event": "session_end", "metrics": {}, "logged_at": 1000.020},
    ]
    log = write_log(tmp_path / "headless.jsonl", events)
    assert main(["export", str(log), "--to", str(tmp_path / "h.mcap")]) == 0
    capsys.readouterr()
    messages = read_mcap(tmp_path / "h.mcap")
    joints = [m["log_time"] for m in messages if m["topic"] == "/arm/joint_states"]
    # home at 1000.000; step 1 from its motion (1000.010) on the log clock; step 2 logged at 1000.012,
    # before step 1 ends (1001.210): it starts at 1001.211, the model clock, 1.199 s later than logged
    assert joints == [1_000_000_000_000, 1_000_010_000_000, 1_000_610_000_000, 1_001_210_000_000,
                      1_001_211_000_000, 1_001_811_000_000, 1_002_411_000_000]
    clocks = [m["data"] for m in messages if m["topic"] == "/arm/clock"]
    assert [(c["t"], c["clock"], c["shift_s"]) for c in clocks] == [(1, "log", 0.0), (2, "model", 1.199)]
    measured = [m for m in messages if m["topic"] == "/arm/measured"]
    assert [m["log_time"] for m in measured] == [1_000_500_000_000, 1_000_600_000_000]  # 1000.4 went back: left out
    assert [m["data"]["position"] for m in measured] == [HOME, REACH]
    for topic in {m["topic"] for m in messages}:
        times = [m["log_time"] for m in messages if m["topic"] == topic]
        assert times == sorted(times), topic
