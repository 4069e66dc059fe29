"""JSON Schemas of the exported channels: one per logged event type (``empc.<event>``), the
per-step numbers (``empc.Engagement``, ``empc.Workload``) and the standard messages Foxglove
draws (``foxglove.CompressedImage``, ``foxglove.FrameTransforms``, and ``sensor_msgs/msg/JointState``
written as JSON with ROS 2's field names).

An event's schema is made from its declaration in :mod:`empc_core.events` (the fields, their
types, units and meanings; ``docs/cli.md``'s table is checked against the same); plugins and newer versions may add fields (``additionalProperties`` stays open). An
event type this module does not know (a study's ``part_start``, a plugin's own) gets the
generic ``empc.event`` schema.
"""

from __future__ import annotations

from typing import Any

__all__ = ["EVENT_FIELDS", "event_schema", "ENGAGEMENT_SCHEMA", "WORKLOAD_SCHEMA", "JOINT_STATE_SCHEMA",
           "COMPRESSED_IMAGE_SCHEMA", "FRAME_TRANSFORMS_SCHEMA"]

from ..events import COMMON_FIELDS, EVENT_TYPES, event_type

_NUM = {"type": "number"}
_STR = {"type": "string"}
_FRACTION = {"type": "number", "minimum": 0, "maximum": 1}
_STRINGS = {"type": "array", "items": _STR}


def _d(schema: dict[str, Any], description: str) -> dict[str, Any]:
    return {**schema, "description": description}


_COMMON = {f.name: f.schema() for f in COMMON_FIELDS}
_T = _d({"type": "integer", "minimum": 0}, "task step t")

# event type -> (required fields, {field: schema}), from the one declaration of the events
# (empc_core.events), which docs/cli.md's event table is checked against
EVENT_FIELDS: dict[str, tuple[tuple[str, ...], dict[str, Any]]] = {
    e.name: (e.required, {f.name: f.schema() for f in e.fields}) for e in EVENT_TYPES}


def event_schema(kind: str) -> tuple[str, dict[str, Any]]:
    """The schema name and JSON Schema of events of type ``kind`` (the generic ``empc.event``
    for a type without one of its own)."""
    declared = event_type(kind)
    required, fields = EVENT_FIELDS.get(kind, ((), {}))
    name = f"empc.{kind}" if declared is not None else "empc.event"
    schema = {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": name,
        "description": f"the session log's {kind!r} event as logged, with its session" if kind in EVENT_FIELDS
        else "a session log event of a type without a schema of its own, as logged, with its session",
        "type": "object",
        "properties": {**_COMMON, **fields},
        "required": [*(f.name for f in COMMON_FIELDS if f.required), *required],
    }
    return name, schema


def _numbers(title: str, description: str, fields: dict[str, Any], required: tuple[str, ...]) -> dict[str, Any]:
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": title, "description": description,
            "type": "object", "properties": {"session": _COMMON["session"], "run_id": _COMMON["run_id"], "t": _T,
                                             **fields},
            "required": ["session", "run_id", "t", *required]}


ENGAGEMENT_SCHEMA = _numbers(
    "empc.Engagement", "engagement at the end of step t (from step_end)",
    {"g_t": _d(_NUM, "engagement g_t (the simulated user's true one, else the estimate)"),
     "g_des": _d(_FRACTION, "desired engagement g_des"),
     "estimate": _d(_NUM, "the estimator's mean of g_t"), "estimate_sd": _d(_NUM, "its standard deviation"),
     "estimate_lo": _d(_NUM, "lower end of its 90 % interval"), "estimate_hi": _d(_NUM, "upper end")},
    ("g_t", "g_des"))

WORKLOAD_SCHEMA = _numbers(
    "empc.Workload", "workload at the end of step t (from step_end)",
    {"w_t": _d(_FRACTION, "workload w_t"), "tau_w": _d(_FRACTION, "workload limit tau_w")}, ("w_t", "tau_w"))

_TIME = {"type": "object", "properties": {"sec": {"type": "integer", "minimum": 0},
                                          "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}}
_ROS_TIME = {"type": "object", "properties": {"sec": {"type": "integer", "minimum": 0},
                                              "nanosec": {"type": "integer", "minimum": 0, "maximum": 999999999}}}
_NUMBERS = {"type": "array", "items": _NUM}

JOINT_STATE_SCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "sensor_msgs/msg/JointState",
    "description": "joint positions [rad] of the arm, ROS 2's sensor_msgs/msg/JointState as JSON",
    "type": "object",
    "properties": {
        "header": {"type": "object", "properties": {"stamp": _ROS_TIME, "frame_id": _STR}},
        "name": _STRINGS, "position": _d(_NUMBERS, "[rad]"), "velocity": _d(_NUMBERS, "[rad/s]"),
        "effort": _NUMBERS,
    },
    "required": ["header", "name", "position", "velocity", "effort"],
}

COMPRESSED_IMAGE_SCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "foxglove.CompressedImage",
    "description": "a compressed image",
    "type": "object",
    "properties": {
        "timestamp": _TIME, "frame_id": _STR,
        "data": {"type": "string", "contentEncoding": "base64", "description": "compressed image data"},
        "format": _d(_STR, "image format (png)"),
    },
    "required": ["timestamp", "frame_id", "data", "format"],
}

_VECTOR3 = {"type": "object", "properties": {"x": _NUM, "y": _NUM, "z": _NUM}, "required": ["x", "y", "z"]}
_QUATERNION = {"type": "object", "properties": {"x": _NUM, "y": _NUM, "z": _NUM, "w": _NUM},
               "required": ["x", "y", "z", "w"]}

FRAME_TRANSFORMS_SCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "foxglove.FrameTransforms",
    "description": "the arm's link frames in its base frame [m], from the logged joint positions",
    "type": "object",
    "properties": {"transforms": {"type": "array", "items": {
        "type": "object",
        "properties": {"timestamp": _TIME, "parent_frame_id": _STR, "child_frame_id": _STR,
                       "translation": _VECTOR3, "rotation": _QUATERNION},
        "required": ["timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"]}}},
    "required": ["transforms"],
}
