"""JSON Schemas of the exported channels: one per logged event type (``empc.<event>``), the
per-step numbers (``empc.Engagement``, ``empc.Workload``) and the standard messages Foxglove
draws (``foxglove.CompressedImage``, ``foxglove.FrameTransforms``, and ``sensor_msgs/msg/JointState``
written as JSON with ROS 2's field names).

An event's schema lists the fields ``docs/cli.md`` documents for it, each with its type and
meaning; plugins and newer versions may add fields (``additionalProperties`` stays open). An
event type this module does not know (a study's ``part_start``, a plugin's own) gets the
generic ``empc.event`` schema.
"""

from __future__ import annotations

from typing import Any

from ..interactions import EFFECTS, FORMS

__all__ = ["EVENT_FIELDS", "event_schema", "ENGAGEMENT_SCHEMA", "WORKLOAD_SCHEMA", "JOINT_STATE_SCHEMA",
           "COMPRESSED_IMAGE_SCHEMA", "FRAME_TRANSFORMS_SCHEMA"]

_NUM = {"type": "number"}
_INT = {"type": "integer"}
_STR = {"type": "string"}
_BOOL = {"type": "boolean"}
_FRACTION = {"type": "number", "minimum": 0, "maximum": 1}
_NULLABLE_NUM = {"type": ["number", "null"]}
_NULLABLE_STR = {"type": ["string", "null"]}
_STRINGS = {"type": "array", "items": _STR}


def _d(schema: dict[str, Any], description: str) -> dict[str, Any]:
    return {**schema, "description": description}


_COMMON = {
    "event": _d(_STR, "the event type"),
    "run_id": _d(_STR, "the session's id in the log (new at every session_start)"),
    "logged_at": _d(_NUM, "wall-clock time the log wrote the event [s since the epoch]"),
    "session": _d({"type": "integer", "minimum": 1}, "the session's place in the log, from 1 (empc replay --session)"),
}

_T = _d({"type": "integer", "minimum": 0}, "task step t")
_ATTEMPT = _d({"type": "integer", "minimum": 0}, "attempt within the step, from 0")

# event type -> (required fields, {field: schema}); the fields of docs/cli.md's event table
EVENT_FIELDS: dict[str, tuple[tuple[str, ...], dict[str, Any]]] = {
    "session_start": (("seed", "domain", "policy", "T", "g_des", "tau_w"), {
        "seed": _d(_INT, "the run's seed"), "domain": _STR, "policy": _STR,
        "T": _d(_INT, "number of task steps"), "g_des": _d(_FRACTION, "desired engagement g_des"),
        "tau_w": _d(_FRACTION, "workload limit tau_w"), "skills": _STRINGS, "targets": _STRINGS,
        "queries": _STRINGS, "engagement_only": _d(_STRINGS, "questions whose answer changes nothing (fake queries)"),
        "interactions": _d({"type": "object"}, "{name: {form, effect}} of every interaction type"),
        "robot": _d(_STR, "the robot the domain names"),
        "robot_home": _d({"type": "array", "items": _NUM}, "the robot's home joint positions [rad]"),
        "resumed_at_step": _INT}),
    "g_des_change": (("t", "g_des", "source"), {
        "t": _T, "g_des": _d(_FRACTION, "the new desired engagement"),
        "source": _d(_STR, "schedule or user")}),
    "g_des_schedule_skipped": (("t", "g_des"), {
        "t": _T, "g_des": _d(_FRACTION, "the scripted value"), "kept": _d(_FRACTION, "the user's value"),
        "reason": _STR}),
    "decision": (("t", "attempt", "skill", "query", "forced"), {
        "t": _T, "attempt": _ATTEMPT, "skill": _STR, "confidence": _d(_NUM, "the skill's confidence"),
        "query": _d(_NULLABLE_STR, "the query asked, or null"),
        "forced": _d(_BOOL, "the task-success constraint forced a task-assistive query"),
        "g_des": _FRACTION, "tau_w": _FRACTION, "engagement_before": _d(_NUM, "g_t before the decision"),
        "workload_before": _d(_NUM, "w_t before the decision"), "explanation": {"type": "object"}}),
    "query": (("t", "attempt", "query", "query_id"), {
        "t": _T, "attempt": _ATTEMPT, "query": _STR, "query_id": _d(_INT, "1, 2, ... per run"),
        "prompt": _STR, "form": _d({"type": "string", "enum": list(FORMS)}, "how it was put to the person"),
        "effect": _d({"type": "string", "enum": list(EFFECTS)}, "what its answer does"), "answer_kind": _d(_STR, "the old name of form"),
        "options": {"type": ["array", "null"], "items": _STR}, "task_assistive": _BOOL,
        "image_size": _d({"type": "array", "items": _INT, "minItems": 2, "maxItems": 2}, "[W, H] of the picture [px]"),
        "subject": _STR}),
    "answer": (("t", "attempt", "query", "query_id", "answered"), {
        "t": _T, "attempt": _ATTEMPT, "query": _STR, "query_id": _INT, "answered": _BOOL,
        "reason": _d(_STR, "why no answer came"), "source": _STR, "value": _d({}, "the answer"),
        "response_time_s": _d(_NULLABLE_NUM, "time to answer [s]"), "correct": {"type": ["boolean", "null"]},
        "details": {"type": "object"}}),
    "plan_revision": (("t", "attempt", "query", "steps"), {
        "t": _T, "attempt": _ATTEMPT, "query": _STR, "query_id": _INT, "effect": _STR, "reason": _STR,
        "steps": _d({"type": "array", "items": {"type": "object"}}, "the steps from t on as revised"),
        "targets": _STRINGS, "details": {"type": "object"}}),
    "motion": (("t", "attempt", "skill"), {
        "t": _T, "attempt": _ATTEMPT, "skill": _STR, "target": _STR, "assisted": _BOOL}),
    "attempt": (("t", "attempt", "skill", "success"), {
        "t": _T, "attempt": _ATTEMPT, "skill": _STR, "target": _STR, "success": _BOOL, "assisted": _BOOL,
        "reason": _NULLABLE_STR, "info": _d({"type": "object"}, "the domain's details; trajectory: {times [s], positions [rad]}")}),
    "stop": (("source",), {
        "source": _STR, "at": _d(_NUM, "wall-clock time of the press [s since the epoch]"), "t": _INT,
        "attempt": _INT, "before": _d(_STR, "decision, motion or end")}),
    "continue": (("source",), {
        "source": _STR, "at": _NUM, "t": _INT, "attempt": _INT, "before": _STR,
        "held_s": _d(_NUM, "how long the run was held [s]")}),
    "link_drop": (("at", "duration_s", "how"), {
        "at": _d(_NUM, "wall-clock time the drop began: the last connection closed, or the last message heard "
                       "on a link that fell silent [s since the epoch]"),
        "duration_s": _d({"type": "number", "minimum": 0}, "how long no tablet was connected [s]"),
        "how": _d({"type": "string", "enum": ["closed", "lost"]},
                  "closed: the page closed its connection (reload, screen locked); lost: it fell silent"),
        "question": _d({"type": ["integer", "null"]}, "the tablet question open when it dropped, if any"),
        "t": _INT, "attempt": _INT, "before": _d(_STR, "decision, motion or end: where the session logged it")}),
    "self_report": (("t", "value"), {"t": _T, "value": _d(_NUM, "self-reported engagement")}),
    "step_end": (("t", "skill", "success", "engagement", "workload", "g_des", "tau_w"), {
        "t": _T, "skill": _STR, "target": _STR, "attempts": _INT, "success": _BOOL, "queries": _STRINGS,
        "engagement": _d(_NUM, "g_t at the step's end"), "workload": _d(_FRACTION, "w_t at the step's end"),
        "g_des": _FRACTION, "tau_w": _FRACTION, "estimate": _d(_NUM, "the estimator's mean of g_t"),
        "estimate_sd": _NUM, "estimate_lo": _d(_NUM, "lower end of the 90 % interval"),
        "estimate_hi": _d(_NUM, "upper end of the 90 % interval")}),
    "session_end": (("metrics",), {"metrics": _d({"type": "object", "additionalProperties": _NUM},
                                                 "the four metrics, fractions in [0, 1]")}),
    "picture": (("query_id", "which", "format", "data"), {
        "t": _T, "attempt": _ATTEMPT, "query": _STR, "query_id": _INT,
        "which": _d(_STR, "image (the picture drawn on) or context (the wider picture beside it)"),
        "format": _d(_STR, "png"), "size": _d({"type": "array", "items": _INT}, "[W, H] [px]"),
        "data": _d({"type": "string", "contentEncoding": "base64"}, "the picture's bytes")}),
    "camera_frame": (("t", "attempt", "stamp", "digest", "format", "data"), {
        "t": _T, "attempt": _ATTEMPT,
        "stamp": _d(_NUM, "when the camera took the frame [s since the epoch]"),
        "digest": _d(_STR, "SHA-256 of the frame's colour and depth, as in the attempt's info.frame"),
        "source": _d(_STR, "which camera"), "frame_id": _d(_STR, "the camera's optical frame"),
        "size": _d({"type": "array", "items": _INT}, "[W, H] [px]"), "format": _d(_STR, "jpeg"),
        "data": _d({"type": "string", "contentEncoding": "base64"}, "the frame's colour image"),
        "box": _d({"type": "array", "items": _NUM}, "the question's crop on the frame, [u0, v0, u1, v1] [px]"),
        "k": _d({"type": "array", "items": _NUM}, "the 3x3 intrinsics, row-major [px]"),
        "pose": _d({"type": "array", "items": _NUM}, "the optical frame in the base frame, 4x4 row-major [m]")}),
    "sight": (("t", "attempt", "digest"), {
        "t": _T, "attempt": _ATTEMPT, "digest": _d(_STR, "the camera_frame the decision used"),
        "mask": _d({"type": "string", "contentEncoding": "base64"}, "the item's mask on the frame, a 1-bit PNG"),
        "passes_px": _d({"type": "array"}, "the skill estimator's passes, (K, P, 2) [frame px]"),
        "origin": _d({"type": "array", "items": _NUM}, "the crop's corner on the frame [px]"),
        "scale": _d(_NUM, "frame px per crop px"), "crop_px": _d(_INT, "the crop's side [crop px]")}),
}


def event_schema(kind: str) -> tuple[str, dict[str, Any]]:
    """The schema name and JSON Schema of events of type ``kind`` (the generic ``empc.event``
    for a type without one of its own)."""
    required, fields = EVENT_FIELDS.get(kind, ((), {}))
    name = f"empc.{kind}" if kind in EVENT_FIELDS else "empc.event"
    schema = {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": name,
        "description": f"the session log's {kind!r} event as logged, with its session" if kind in EVENT_FIELDS
        else "a session log event of a type without a schema of its own, as logged, with its session",
        "type": "object",
        "properties": {**_COMMON, **fields},
        "required": ["event", "run_id", "logged_at", "session", *required],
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
