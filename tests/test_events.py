"""The events declared once (empc_core.events): an event the session logs, its JSON Schema, its
export channels and the event table of docs/cli.md cannot disagree."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from empc_core.testing import EventRecorder
from empc_core.config import parse_run_config
from empc_core.events import (ARM_CLOCK, ATTEMPT, DECISION, EVENT_TYPES, LOGGED, QUERY, STEP_END, Event,
                              event_topic, event_type)
from empc_core.export.messages import SessionConverter
from empc_core.export.schemas import EVENT_FIELDS, event_schema
from empc_core.runner import build_session

ROOT = Path(__file__).resolve().parents[1]
CLI_MD = ROOT / "docs" / "cli.md"


def _valid(value, schema, where):
    """The problems of ``value`` against ``schema`` (the subset of JSON Schema the declarations use)."""
    problems = []
    kinds = schema.get("type")
    if kinds is not None:
        kinds = [kinds] if isinstance(kinds, str) else kinds
        checks = {"number": lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
                  "integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
                  "string": lambda v: isinstance(v, str), "boolean": lambda v: isinstance(v, bool),
                  "object": lambda v: isinstance(v, dict), "array": lambda v: isinstance(v, list),
                  "null": lambda v: v is None}
        if not any(checks[k](value) for k in kinds):
            return [f"{where}: {value!r} is not {kinds}"]
    if "enum" in schema and value not in schema["enum"]:
        problems.append(f"{where}: {value!r} not in {schema['enum']}")
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if "minimum" in schema and value < schema["minimum"]:
            problems.append(f"{where}: {value} < {schema['minimum']}")
        if "maximum" in schema and value > schema["maximum"]:
            problems.append(f"{where}: {value} > {schema['maximum']}")
    if isinstance(value, list):
        if "items" in schema:
            for i, item in enumerate(value):
                problems += _valid(item, schema["items"], f"{where}[{i}]")
        if len(value) < schema.get("minItems", 0) or len(value) > schema.get("maxItems", len(value)):
            problems.append(f"{where}: {len(value)} items")
    if isinstance(value, dict):
        for name in schema.get("required", ()):
            if name not in value:
                problems.append(f"{where}: no {name!r}")
        for name, item in value.items():
            sub = schema.get("properties", {}).get(name, schema.get("additionalProperties"))
            if isinstance(sub, dict):
                problems += _valid(item, sub, f"{where}.{name}")
    return problems


def _events_of_a_run():
    """The events of a simulated feeding run that reports, looks and has a scripted g_des."""
    cfg = parse_run_config({
        "domain": {"name": "feeding", "options": {"model": "embodied"}}, "policy": {"name": "empc"},
        "estimator": {"name": "particle", "options": {"particles": 100}}, "task": {"steps": 6},
        "user": {"g_des_schedule": [{"step": 2, "g_des": 0.5}]},
        "responder": {"name": "simulated_user", "options": {"signals": {"report_every": 2, "gaze": True}}}}, "t")
    session = build_session(cfg, "t", extra_observers=[recorder := EventRecorder()])
    session.control.stop("monitor", "a look at the plate")  # held before the first decision ...
    session.control.resume("monitor")  # ... and let go at once: both logged at its checkpoint
    session.run(4)
    return recorder.events


@pytest.fixture(scope="module")
def run_events():
    return _events_of_a_run()


def test_every_event_of_a_run_is_declared_and_fits_its_schema(run_events):
    kinds = {e["event"] for e in run_events}
    assert {"session_start", "decision", "query", "answer", "motion", "attempt", "self_report", "gaze",
            "step_end", "session_end", "g_des_change", "stop", "continue"} <= kinds
    for i, event in enumerate(run_events):
        declared = event_type(event["event"])
        assert declared is not None and declared.logged, event["event"]
        assert set(event) - {"event"} <= set(declared.field_names), (event["event"], set(event))
        name, schema = event_schema(event["event"])
        assert name == f"empc.{event['event']}"
        logged = {**event, "run_id": "0123456789ab", "logged_at": 1.7e9, "session": 1}
        assert _valid(logged, schema, f"event {i} ({event['event']})") == []


def test_a_query_event_carries_the_request_it_was_made_from(run_events):
    queries = [e for e in run_events if QUERY.is_(e)]
    assert queries and all(isinstance(e, Event) and e.request is not None for e in queries)
    for e in queries:
        assert (e.request.query.name, e.request.step.index, e.request.attempt) == (e["query"], e["t"], e["attempt"])
        assert e.request.prompt == e["prompt"]
    assert all(e.request is None for e in run_events if not QUERY.is_(e) and isinstance(e, Event))


def test_a_decision_event_carries_the_observation_of_its_attempt(run_events):
    decisions = [e for e in run_events if DECISION.is_(e)]
    assert decisions and all(isinstance(e, Event) and e.observation is not None for e in decisions)
    # the feeding domain's perception, estimated for the skill the decision was made for
    assert all(e.observation.skill == e["skill"] for e in decisions)
    assert all(e.observation is None for e in run_events if not DECISION.is_(e) and isinstance(e, Event))


def test_an_event_type_refuses_a_field_it_does_not_declare_and_a_missing_required_one():
    with pytest.raises(ValueError, match=r"event 'step_end': fields \['engagment'\] are not declared"):
        STEP_END.make(t=0, skill="skewer", success=True, engagment=0.5, workload=0.1, g_des=0.6, tau_w=0.4)
    with pytest.raises(ValueError, match=r"event 'attempt': required fields \['success'\] are missing"):
        ATTEMPT.make(t=0, attempt=0, skill="skewer")
    made = ATTEMPT.make({"t": 1, "attempt": 0}, skill="skewer", success=False)
    assert list(made) == ["event", "t", "attempt", "skill", "success"] and made.request is None


def test_the_schemas_are_the_declarations():
    assert set(EVENT_FIELDS) == {e.name for e in EVENT_TYPES}
    for e in EVENT_TYPES:
        required, fields = EVENT_FIELDS[e.name]
        assert required == e.required and list(fields) == list(e.field_names)
        unit = {f.name: f.unit for f in e.fields}
        for name, schema in fields.items():
            assert not unit[name] or schema["description"].endswith(f"[{unit[name]}]")
    name, generic = event_schema("part_start")  # a study's event: no schema of its own
    assert name == "empc.event" and generic["required"] == ["event", "run_id", "logged_at", "session"]


def test_the_export_makes_only_the_channels_an_event_declares(run_events):
    converter = SessionConverter(1)
    seen = set()
    for i, event in enumerate(run_events):
        declared = event_type(event["event"])
        allowed = {declared.topic, *declared.channels}
        if ATTEMPT.is_(event):
            allowed |= {ARM_CLOCK.topic, *ARM_CLOCK.channels}
        for message in converter.feed({**event, "logged_at": 1.7e9 + i, "run_id": "0123456789ab"}):
            assert message.topic in allowed, (event["event"], message.topic)
            seen.add(message.topic)
    assert {"/events/step_end", "/engagement", "/workload", "/answer/marks"} <= seen
    assert event_topic("part_start") == "/events/part_start"


def _table(heading: str) -> list[list[str]]:
    """The rows (cells) of the table of docs/cli.md whose header row is ``heading``."""
    lines = CLI_MD.read_text(encoding="utf-8").splitlines()
    start = lines.index(heading)
    rows = []
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip("|").split("|")])
    return rows


def _lead_fields(text: str) -> list[str]:
    """The field names a row lists first: its cell before the first ``:`` or ``;``, without
    what is in backticks or parentheses, each item's first word."""
    text = re.sub(r"`[^`]*`", "", text)
    while re.search(r"\([^()]*\)", text):
        text = re.sub(r"\([^()]*\)", "", text)
    lead = re.split(r"[:;]", text, maxsplit=1)[0]
    items = [part for item in lead.split(",") for part in item.split(" and ")]
    return [item.split()[0] for item in items if item.split()]


def test_the_docs_event_table_lists_every_logged_event_with_its_declared_fields():
    rows = _table("| event | fields |")
    documented = {}
    for names, fields in rows:
        for name in re.findall(r"`([a-z_]+)`", names):
            documented[name] = fields
    assert set(documented) == {e.name for e in LOGGED}
    for e in LOGGED:
        text = documented[e.name]
        missing = [f.name for f in e.fields if not re.search(rf"\b{re.escape(f.name)}\b", text)]
        assert not missing, f"docs/cli.md's row of {e.name!r} does not name its fields {missing}"
        listed = set(_lead_fields(text))
        undeclared = listed - set(e.field_names)
        if e.name in ("stop", "continue"):  # one row for both: their shared fields lead it
            undeclared -= {"source", "at", "t", "attempt", "before"}
        assert not undeclared, f"docs/cli.md's row of {e.name!r} lists {sorted(undeclared)}, which it does not declare"


def test_the_docs_export_table_lists_every_declared_channel_and_where_it_comes_from():
    rows = _table("| topic | MCAP (JSON, with a JSON Schema) | rosbag2 (CDR) | from |")
    documented = {}
    for row in rows:
        for topic in re.findall(r"`(/[^`]+)`", row[0]):
            documented[topic] = row[-1]
    declared = {}
    for e in EVENT_TYPES:
        for channel in e.channels:
            declared.setdefault(channel, []).append(e.name)
    assert set(documented) == {"/events/<event>", *declared}
    for channel, emitters in declared.items():
        source = documented[channel]
        assert any(re.search(rf"\b{name}\b", source) for name in emitters), (channel, emitters, source)
