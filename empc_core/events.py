"""The events of a session log, declared once: each event type's name, its fields with their
JSON types, units and meanings, and which component emits it.

Everything else derives from these records: the session builds its events with
:meth:`EventType.make` (a field an event type does not declare is an error, not a silent new
key), the export's JSON Schemas (:mod:`empc_core.export.schemas`, ``empc.<event>``) and its
channels (``/events/<event>`` and the topics :attr:`EventType.channels` lists) are made from
them, and the event table of ``docs/cli.md`` is checked against them by the tests.

Code that reads a log compares an event's ``"event"`` with these records' :attr:`~EventType.name`
(``SESSION_START.name``) rather than spelling the name again.

Units are SI as the log writes them: times of day in seconds since the epoch, durations in
seconds, joint positions in radians, picture sizes in pixels. ``g_t``, ``w_t``, ``g_des``,
``τ_w`` and the metrics are fractions in [0, 1].
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping

from .interactions import EFFECTS, FORMS

__all__ = ["Field", "EventType", "Event", "EVENT_TYPES", "event_type", "event_topic", "LOGGED", "COMMON_FIELDS",
           "SESSION_START", "G_DES_CHANGE", "G_DES_SCHEDULE_SKIPPED", "DECISION", "QUERY", "ANSWER",
           "PLAN_REVISION", "MOTION", "MOTION_STOPPED", "SAFE_MOTION", "ARM_MEASURED", "ATTEMPT", "STOP",
           "CONTINUE", "LINK_DROP", "SELF_REPORT", "GAZE", "STEP_END", "SESSION_END", "PICTURE", "CAMERA_FRAME",
           "SIGHT", "ARM_CLOCK"]


# -- JSON types ---------------------------------------------------------------------------

NUMBER: dict[str, Any] = {"type": "number"}
INTEGER: dict[str, Any] = {"type": "integer"}
STRING: dict[str, Any] = {"type": "string"}
BOOLEAN: dict[str, Any] = {"type": "boolean"}
OBJECT: dict[str, Any] = {"type": "object"}
ANY: dict[str, Any] = {}
FRACTION: dict[str, Any] = {"type": "number", "minimum": 0, "maximum": 1}
STEP: dict[str, Any] = {"type": "integer", "minimum": 0}
NULLABLE_NUMBER: dict[str, Any] = {"type": ["number", "null"]}
NULLABLE_STRING: dict[str, Any] = {"type": ["string", "null"]}
NULLABLE_BOOLEAN: dict[str, Any] = {"type": ["boolean", "null"]}
STRINGS: dict[str, Any] = {"type": "array", "items": STRING}
NUMBERS: dict[str, Any] = {"type": "array", "items": NUMBER}
SIZE: dict[str, Any] = {"type": "array", "items": INTEGER, "minItems": 2, "maxItems": 2}


@dataclass(frozen=True)
class Field:
    """One field of an event: its ``name``, JSON Schema ``type``, ``unit`` (empty: none, or a
    fraction in [0, 1] as ``type`` says), ``description`` and whether every event of the type
    has it (``required``)."""

    name: str
    type: Mapping[str, Any]
    description: str = ""
    unit: str = ""
    required: bool = False

    def schema(self) -> dict[str, Any]:
        """The field's JSON Schema, its unit in brackets after its meaning."""
        text = self.description + (f" [{self.unit}]" if self.unit else "")
        return {**self.type, **({"description": text} if text else {})}


def _f(name: str, type_: Mapping[str, Any], description: str = "", unit: str = "") -> Field:
    return Field(name, type_, description, unit)


def _r(name: str, type_: Mapping[str, Any], description: str = "", unit: str = "") -> Field:
    return Field(name, type_, description, unit, required=True)


class Event(dict):
    """One event as emitted: its JSON fields (a plain ``dict`` to every observer that only
    logs it) and what the log keeps only by its size or digest, for an observer that needs it:
    for a ``query``, the :class:`~empc_core.domain.QueryRequest` it was made from
    (:attr:`request`), e.g. the question's pictures (:mod:`empc_core.export.pictures`); for a
    ``decision``, the observation of the attempt it was made for (:attr:`observation`), e.g. the
    camera frame and what the robot saw on it (its ``camera_frame``, ``camera_box`` and
    ``sight``, when the domain offers them). Both are ``None`` otherwise."""

    __slots__ = ("request", "observation")

    def __init__(self, fields: Mapping[str, Any], request: Any = None, observation: Any = None):
        super().__init__(fields)
        self.request = request
        self.observation = observation


@dataclass(frozen=True)
class EventType:
    """An event type: its ``name`` (the ``"event"`` field), the component that emits it
    (``emitter``: ``session``, ``run control``, ``tablet``, ``picture log`` or ``export``), what
    it means (``summary``), its ``fields`` and the export topics made from it besides
    ``/events/<name>`` (``channels``). ``logged``: whether it is written to the session log
    (False: the export makes it from other events)."""

    name: str
    emitter: str
    summary: str
    fields: tuple[Field, ...]
    channels: tuple[str, ...] = ()
    logged: bool = True
    _names: frozenset[str] = field(default=frozenset(), init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        names = [f.name for f in self.fields]
        if len(set(names)) != len(names):
            raise ValueError(f"event {self.name!r} declares a field twice: {names}")
        object.__setattr__(self, "_names", frozenset(names))

    @property
    def field_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.fields)

    @property
    def required(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.fields if f.required)

    @property
    def topic(self) -> str:
        """The export's topic of every event of this type as logged."""
        return event_topic(self.name)

    def make(self, values: Mapping[str, Any] | None = None, /, *, request: Any = None, observation: Any = None,
             **more: Any) -> Event:
        """The event with ``values`` then ``more`` (in that order, as the log writes them),
        carrying ``request`` and ``observation`` (:class:`Event`); a field this type does not
        declare, or a required one missing, raises ``ValueError``."""
        fields = {**(values or {}), **more}
        unknown = [k for k in fields if k not in self._names]
        missing = [k for k in self.required if k not in fields]
        if unknown or missing:
            raise ValueError(f"event {self.name!r}: "
                             + (f"fields {unknown} are not declared (it has {list(self.field_names)})"
                                if unknown else f"required fields {missing} are missing"))
        return Event({"event": self.name, **fields}, request, observation)

    def is_(self, event: Mapping[str, Any]) -> bool:
        """Whether ``event`` (a logged event) is of this type."""
        return event.get("event") == self.name


# -- the fields every logged event gets from the log ----------------------------------------

COMMON_FIELDS: tuple[Field, ...] = (
    _r("event", STRING, "the event type"),
    _r("run_id", STRING, "the session's id in the log (new at every session_start)"),
    _r("logged_at", NUMBER, "wall-clock time the log wrote the event", "s since the epoch"),
    _r("session", {"type": "integer", "minimum": 1}, "the session's place in the log, from 1 (empc replay --session)"),
)

_T = _r("t", STEP, "task step t")
_ATTEMPT = _r("attempt", STEP, "attempt within the step, from 0")
_T_HELD = _f("t", INTEGER, "the task step the run was at")
_ATTEMPT_HELD = _f("attempt", INTEGER, "the attempt the run was at")
_BEFORE = _f("before", STRING, "decision, motion or end: where the session logged it")
_SKILL = _r("skill", STRING, "the step's skill")
_TARGET = _f("target", STRING, "the step's target")


# -- the events ------------------------------------------------------------------------------

SESSION_START = EventType("session_start", "session", "a run starts: its plan, targets and interaction types", (
    _r("seed", INTEGER, "the run's seed"), _r("domain", STRING, "the domain's name"),
    _r("policy", STRING, "the policy's name"), _r("T", INTEGER, "number of task steps"),
    _r("g_des", FRACTION, "desired engagement g_des"), _r("tau_w", FRACTION, "workload limit tau_w"),
    _f("skills", STRINGS, "each step's skill"), _f("targets", STRINGS, "each step's target"),
    _f("queries", STRINGS, "the interaction types' names"),
    _f("engagement_only", STRINGS, "questions whose answer changes nothing (fake queries)"),
    _f("interactions", OBJECT, "{name: {form, effect}} of every interaction type"),
    _f("robot", STRING, "the robot the domain names"),
    _f("robot_home", NUMBERS, "the robot's home joint positions", "rad"),
    _f("resumed_at_step", INTEGER, "the first step a resumed run did not take from its log")),
    channels=("/arm/joint_states", "/tf"))

G_DES_CHANGE = EventType("g_des_change", "session", "g_des changes from the next decision on", (
    _T, _r("g_des", FRACTION, "the new desired engagement"), _r("source", STRING, "schedule or user")))

G_DES_SCHEDULE_SKIPPED = EventType(
    "g_des_schedule_skipped", "session", "a scripted g_des left out: the user had chosen one", (
        _T, _r("g_des", FRACTION, "the scripted value"), _f("kept", FRACTION, "the user's value"),
        _f("reason", STRING, "why it was skipped")))

DECISION = EventType("decision", "session", "the policy's decision before an attempt", (
    _T, _ATTEMPT, _SKILL, _f("confidence", NUMBER, "the skill's confidence"),
    _r("query", NULLABLE_STRING, "the query asked, or null"),
    _r("forced", BOOLEAN, "the task-success constraint forced a task-assistive query"),
    _f("g_des", FRACTION, "desired engagement g_des"), _f("tau_w", FRACTION, "workload limit tau_w"),
    _f("engagement_before", NUMBER, "g_t before the decision"), _f("workload_before", NUMBER, "w_t before the decision"),
    _f("explanation", OBJECT, "why E-MPC chose it")))

QUERY = EventType("query", "session", "a question is put to the person", (
    _T, _ATTEMPT, _r("query", STRING, "the interaction type"), _r("query_id", INTEGER, "1, 2, ... per run"),
    _f("prompt", STRING, "the words shown or said"),
    _f("form", {"type": "string", "enum": list(FORMS)}, "how it was put to the person"),
    _f("effect", {"type": "string", "enum": list(EFFECTS)}, "what its answer does"),
    _f("options", {"type": ["array", "null"], "items": STRING}, "a choice's options"),
    _f("task_assistive", BOOLEAN, "its answer helps this step's skill"),
    _f("image_size", SIZE, "[W, H] of the picture", "px"),
    _f("subject", STRING, "the item the domain names")))

ANSWER = EventType("answer", "session", "the reply to a question, or that none came", (
    _T, _ATTEMPT, _r("query", STRING, "the interaction type"), _r("query_id", INTEGER, "the query's id"),
    _r("answered", BOOLEAN, "whether an answer came"), _f("reason", STRING, "why no answer came"),
    _f("source", STRING, "who answered"), _f("value", ANY, "the answer"),
    _f("response_time_s", NULLABLE_NUMBER, "time to answer", "s"),
    _f("correct", NULLABLE_BOOLEAN, "whether the answer was right, when known"),
    _f("details", OBJECT, "the responder's own details")),
    channels=("/answer/marks",))

PLAN_REVISION = EventType("plan_revision", "session", "an answer revised the plan (Domain.on_answer)", (
    _T, _ATTEMPT, _r("query", STRING, "the interaction type answered"), _f("query_id", INTEGER, "the query's id"),
    _f("effect", STRING, "the interaction's effect"), _f("reason", STRING, "the domain's reason"),
    _r("steps", {"type": "array", "items": OBJECT}, "the steps from t on as revised"),
    _f("targets", STRINGS, "the whole plan's targets now"), _f("details", OBJECT, "the domain's details")))

MOTION = EventType("motion", "session", "an attempt's motion starts (Domain.execute)", (
    _T, _ATTEMPT, _SKILL, _TARGET, _f("assisted", BOOLEAN, "with the task-assistive answer"),
    _f("again", BOOLEAN, "a stopped attempt done again")))

_MOTION_STOPPED_FIELDS = (
    _f("played_s", NUMBER, "how far the motion got", "s"), _f("phase", STRING, "the motion's phase"),
    _f("at", NUMBER, "when it stopped", "s since the epoch"),
    _f("positions", NUMBERS, "where the arm stopped", "rad"), _f("joint_names", STRINGS, "the joints of positions"))

MOTION_STOPPED = EventType("motion_stopped", "session", "an attempt's motion was stopped; it is done again", (
    _T, _ATTEMPT, _SKILL, _TARGET, _f("source", NULLABLE_STRING, "who stopped it"),
    _f("reason", STRING, "why"), *_MOTION_STOPPED_FIELDS))

SAFE_MOTION = EventType("safe_motion", "session", "the arm goes to the domain's safe state after a stop", (
    _T, _ATTEMPT, _SKILL, _TARGET, _f("duration_s", NUMBER, "the motion's duration", "s")))

ARM_MEASURED = EventType("arm_measured", "session", "the joint states a driver measured during an attempt", (
    _T, _ATTEMPT, _r("joint_names", STRINGS, "the joints"),
    _r("samples", {"type": "array", "items": {"type": "array"}},
       "[time, positions] pairs: wall-clock time [s since the epoch], joint positions [rad]")),
    channels=("/arm/measured",))

ATTEMPT = EventType("attempt", "session", "an attempt's outcome", (
    _T, _ATTEMPT, _SKILL, _TARGET, _r("success", BOOLEAN, "whether it succeeded"),
    _f("assisted", BOOLEAN, "it used the answer"), _f("reason", NULLABLE_STRING, "why it failed"),
    _f("info", OBJECT, "the domain's details; trajectory: {times [s], positions [rad]}")),
    channels=("/arm/joint_states", "/tf", "/arm/clock"))

STOP = EventType("stop", "run control", "Stop was pressed: the run holds", (
    _r("source", STRING, "who pressed it"), _f("at", NUMBER, "wall-clock time of the press", "s since the epoch"),
    _f("reason", STRING, "the stopper's reason"), _T_HELD, _ATTEMPT_HELD,
    _f("before", STRING, "decision, motion or end: where the run was held")))

CONTINUE = EventType("continue", "run control", "Continue was pressed: the run goes on", (
    _r("source", STRING, "who pressed it"), _f("at", NUMBER, "wall-clock time of the press", "s since the epoch"),
    _f("held_s", NUMBER, "how long the run was held", "s"), _T_HELD, _ATTEMPT_HELD,
    _f("before", STRING, "decision, motion or end: where the run was held")))

LINK_DROP = EventType("link_drop", "tablet", "the tablet's connection dropped and came back", (
    _r("at", NUMBER, "wall-clock time the drop began: the last connection closed, or the last message heard "
                     "on a link that fell silent", "s since the epoch"),
    _r("duration_s", {"type": "number", "minimum": 0}, "how long no tablet was connected", "s"),
    _r("how", {"type": "string", "enum": ["closed", "lost"]},
       "closed: the page closed its connection (reload, screen locked); lost: it fell silent"),
    _f("question", {"type": ["integer", "null"]}, "the tablet question open when it dropped, if any"),
    _T_HELD, _ATTEMPT_HELD, _BEFORE))

SELF_REPORT = EventType("self_report", "session", "the person's self-reported engagement", (
    _T, _r("value", NUMBER, "self-reported engagement")))

GAZE = EventType("gaze", "session", "where the person looked during a step", (
    _T, _r("on_target", INTEGER, "camera frames with a face on a task target"),
    _r("frames", INTEGER, "camera frames with a face")))

STEP_END = EventType("step_end", "session", "a task step's record at its end", (
    _T, _SKILL, _TARGET, _f("attempts", INTEGER, "attempts made"), _r("success", BOOLEAN, "whether the step succeeded"),
    _f("queries", STRINGS, "the queries answered"),
    _r("engagement", NUMBER, "g_t at the step's end"), _r("workload", FRACTION, "w_t at the step's end"),
    _r("g_des", FRACTION, "desired engagement g_des"), _r("tau_w", FRACTION, "workload limit tau_w"),
    _f("estimate", NUMBER, "the estimator's mean of g_t"), _f("estimate_sd", NUMBER, "its standard deviation"),
    _f("estimate_lo", NUMBER, "lower end of the 90 % interval"),
    _f("estimate_hi", NUMBER, "upper end of the 90 % interval")),
    channels=("/engagement", "/workload"))

SESSION_END = EventType("session_end", "session", "the run's end: its metrics", (
    _r("metrics", {"type": "object", "additionalProperties": NUMBER}, "the four metrics, fractions in [0, 1]"),))

PICTURE = EventType("picture", "picture log", "a question's picture (empc run --pictures), right after its query", (
    _f("t", STEP, "task step t"), _f("attempt", STEP, "attempt within the step, from 0"),
    _f("query", STRING, "the interaction type"), _r("query_id", INTEGER, "the query's id"),
    _r("which", STRING, "image (the picture drawn on) or context (the wider picture beside it)"),
    _r("format", STRING, "png"), _f("size", {"type": "array", "items": INTEGER}, "[W, H]", "px"),
    _r("data", {"type": "string", "contentEncoding": "base64"}, "the picture's bytes")),
    channels=("/query/image", "/query/context"))

CAMERA_FRAME = EventType(
    "camera_frame", "picture log",
    "the camera frame a decision used (empc run --pictures, with a camera), right after its decision", (
        _T, _ATTEMPT, _r("stamp", NUMBER, "when the camera took the frame", "s since the epoch"),
        _r("digest", STRING, "SHA-256 of the frame's colour and depth, as in the attempt's info.frame"),
        _f("source", STRING, "which camera"), _f("frame_id", STRING, "the camera's optical frame"),
        _f("size", SIZE, "[W, H] of the frame", "px"), _r("format", STRING, "jpeg"),
        _r("data", {"type": "string", "contentEncoding": "base64"}, "the frame's colour image"),
        _f("box", {"type": "array", "items": NUMBER, "minItems": 4, "maxItems": 4},
           "the question's crop on the frame, [u0, v0, u1, v1]", "px"),
        _f("k", {"type": "array", "items": NUMBER, "minItems": 9, "maxItems": 9}, "the 3x3 intrinsics, row-major",
           "px"),
        _f("pose", {"type": "array", "items": NUMBER, "minItems": 16, "maxItems": 16},
           "the optical frame in the base frame, 4x4 row-major", "m")),
    channels=("/camera/image",))

SIGHT = EventType(
    "sight", "picture log", "what the robot saw on a decision's camera frame (empc run --pictures, with a camera)", (
        _T, _ATTEMPT, _r("digest", STRING, "the camera_frame the decision used"),
        _f("mask", {"type": "string", "contentEncoding": "base64"}, "the item's mask on the frame, a 1-bit PNG"),
        _f("passes_px", {"type": "array"}, "the skill estimator's passes, (K, P, 2) on the frame", "px"),
        _f("origin", {"type": "array", "items": NUMBER, "minItems": 2, "maxItems": 2},
           "the crop's corner on the frame", "px"),
        _f("scale", NUMBER, "frame px per crop px"), _f("crop_px", INTEGER, "the crop's side", "crop px")))

ARM_CLOCK = EventType("arm_clock", "export", "which clock laid an attempt's trajectory out", (
    _T, _ATTEMPT, _r("clock", {"type": "string", "enum": ["log", "model"]}, "log or model"),
    _r("shift_s", NUMBER, "how far its knots were shifted", "s")),
    channels=("/arm/clock",), logged=False)

EVENT_TYPES: tuple[EventType, ...] = (
    SESSION_START, G_DES_CHANGE, G_DES_SCHEDULE_SKIPPED, DECISION, QUERY, ANSWER, PLAN_REVISION, MOTION,
    MOTION_STOPPED, SAFE_MOTION, ARM_MEASURED, ATTEMPT, STOP, CONTINUE, LINK_DROP, SELF_REPORT, GAZE, STEP_END,
    SESSION_END, PICTURE, CAMERA_FRAME, SIGHT, ARM_CLOCK)

LOGGED: tuple[EventType, ...] = tuple(e for e in EVENT_TYPES if e.logged)

_BY_NAME = {e.name: e for e in EVENT_TYPES}
if len(_BY_NAME) != len(EVENT_TYPES):  # pragma: no cover - a declaration error caught at import
    raise ValueError("two event types share a name")


def event_type(name: str) -> EventType | None:
    """The declared event type called ``name``; None for one declared nowhere here (a
    study's ``part_start``, a plugin's own)."""
    return _BY_NAME.get(name)


def event_topic(name: str) -> str:
    """The export's topic of every logged event called ``name``, declared here or not
    (``/events/<name>``)."""
    return f"/events/{name}"


def names(types: Iterable[EventType]) -> tuple[str, ...]:
    return tuple(e.name for e in types)
