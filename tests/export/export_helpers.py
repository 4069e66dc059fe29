"""Reading exported files back for the tests: MCAP with mcap's reader, rosbag2 with rosbags'."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

HOME = [0.0, 0.26, 3.14, -2.27, 0.0, 0.96, 1.57]  # Kinova Gen3 home [rad]
REACH = [0.3, 0.6, 3.14, -1.9, 0.0, 1.2, 1.57]


def write_log(path: Path, events: list[dict[str, Any]], run_id: str = "r1") -> Path:
    """``events`` (each with its ``logged_at``) as a JSON Lines log."""
    with path.open("a", encoding="utf-8") as fh:
        for event in events:
            fh.write(json.dumps({**event, "run_id": run_id}) + "\n")
    return path


def small_session(t0: float = 1000.0, robot: bool = True, finished: bool = True) -> list[dict[str, Any]]:
    """One hand-made session of two steps: a drawn answer at step 1 (a 100 x 80 picture), a
    motion of three knots at each step, an estimator's interval."""
    start = {"event": "session_start", "seed": 3, "domain": "picture", "policy": "EMPC", "T": 2, "g_des": 0.5,
             "tau_w": 0.4, "logged_at": t0}
    if robot:
        start.update(robot="kinova_gen3", robot_home=HOME)
    events = [
        start,
        {"event": "decision", "t": 1, "attempt": 0, "skill": "poke", "confidence": 0.2, "query": "draw_point",
         "forced": True, "g_des": 0.5, "tau_w": 0.4, "logged_at": t0 + 0.010},
        {"event": "query", "t": 1, "attempt": 0, "query": "draw_point", "query_id": 1, "prompt": "Where?",
         "form": "points", "options": None, "task_assistive": True, "image_size": [100, 80],
         "logged_at": t0 + 0.011},
        {"event": "answer", "t": 1, "attempt": 0, "query": "draw_point", "query_id": 1, "answered": True,
         "source": "tablet", "value": {"points": [[30.5, 40.5]], "angle": 0.0}, "response_time_s": 4.2,
         "correct": None, "logged_at": t0 + 4.250},
        {"event": "motion", "t": 1, "attempt": 0, "skill": "poke", "target": "item_1", "assisted": True,
         "logged_at": t0 + 4.300},
        {"event": "attempt", "t": 1, "attempt": 0, "skill": "poke", "target": "item_1", "success": True,
         "assisted": True, "reason": "", "info": {"trajectory": {"times": [0.0, 0.6, 1.2],
                                                                 "positions": [HOME, REACH, HOME]}},
         "logged_at": t0 + 5.600},
        {"event": "step_end", "t": 1, "skill": "poke", "target": "item_1", "attempts": 1, "success": True,
         "queries": ["draw_point"], "engagement": 0.61, "workload": 0.2, "g_des": 0.5, "tau_w": 0.4,
         "estimate": 0.55, "estimate_sd": 0.05, "estimate_lo": 0.47, "estimate_hi": 0.63, "logged_at": t0 + 5.700},
        {"event": "decision", "t": 2, "attempt": 0, "skill": "look", "confidence": 1.0, "query": None,
         "forced": False, "g_des": 0.5, "tau_w": 0.4, "logged_at": t0 + 5.710},
        {"event": "attempt", "t": 2, "attempt": 0, "skill": "look", "target": "item_2", "success": True,
         "assisted": False, "reason": "", "info": {"trajectory": {"times": [2.0, 2.5, 3.0],
                                                                  "positions": [HOME, REACH, HOME]}},
         "logged_at": t0 + 7.000},
        {"event": "step_end", "t": 2, "skill": "look", "target": "item_2", "attempts": 1, "success": True,
         "queries": [], "engagement": 0.58, "workload": 0.15, "g_des": 0.5, "tau_w": 0.4, "logged_at": t0 + 7.100},
    ]
    if finished:
        events.append({"event": "session_end", "metrics": {"skill_success": 1.0}, "logged_at": t0 + 7.2})
    return events


def read_mcap(path: Path) -> list[dict[str, Any]]:
    """Every message of the MCAP file at ``path`` in file order: topic, schema name, schema
    (parsed), encodings, log and publish time, the message (parsed JSON)."""
    from mcap.reader import make_reader

    out = []
    with path.open("rb") as fh:
        reader = make_reader(fh)
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            out.append({"topic": channel.topic, "schema": schema.name, "schema_encoding": schema.encoding,
                        "schema_data": json.loads(schema.data), "encoding": channel.message_encoding,
                        "log_time": message.log_time, "publish_time": message.publish_time,
                        "data": json.loads(message.data)})
    return out


def mcap_metadata(path: Path) -> dict[str, dict[str, str]]:
    from mcap.reader import make_reader

    with path.open("rb") as fh:
        return {m.name: dict(m.metadata) for m in make_reader(fh).iter_metadata()}


def read_rosbag2(path: Path) -> list[dict[str, Any]]:
    """Every message of the rosbag2 folder at ``path``, read and deserialised by rosbags: topic,
    type, time [ns] and the message object."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    out = []
    with Reader(path) as reader:
        for connection, timestamp, raw in reader.messages():
            out.append({"topic": connection.topic, "type": connection.msgtype, "time": timestamp,
                        "msg": store.deserialize_cdr(raw, connection.msgtype)})
    return out
