"""A tablet that drops and comes back, without a browser: the watchdog holds and restates its
hold, the tablet measures and notes each drop (``link_drop``), shows the open question again
and takes its answer while held for the drop, and only the person's Go on (a Continue) lets
the run go on. Plus the pieces: RunControl's notes and what a closed run still logs, the
event's schema, and the plan line said to the person."""

from __future__ import annotations

import sys
import threading
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "viz"))  # ui_harness

pytest.importorskip("starlette")

from ui_harness import picture_domain, picture_session, wait_for  # noqa: E402

from empc_core.errors import RunStopped  # noqa: E402
from empc_core.export.schemas import EVENT_FIELDS, event_schema  # noqa: E402
from empc_core.run_control import RunControl  # noqa: E402
from empc_core.safety import NO_DEVICE_REASON, RECONNECTED_REASON, START_REASON  # noqa: E402
from empc_core.tablet.words import to_the_person  # noqa: E402


@pytest.fixture
def bound(tmp_path):
    """A picture-domain session whose tablet is its responder (watchdog on), not run: the test
    plays the server (``connections_changed``) and the session (``ask``, checkpoints)."""
    with picture_domain():
        session = picture_session(None, responder={"name": "tablet", "options": {"port": 0, "lock_ms": 0}},
                                  safety={"require_stop_device": None})
    tablet = session.responder
    tablet.watchdog._say = lambda text: None
    yield session, tablet
    tablet.close()


def logged(control: RunControl) -> list[dict]:
    out: list[dict] = []
    control.checkpoint("decision", 1, 0, out.append, hold=False)
    return out


def open_question(session, tablet):
    """Question 1 (the drawing of step 1) open on the tablet, asked in a thread of its own."""
    step = session.domain.task_plan(None).steps[1]  # a poke step
    from empc_core.domain import Attempt

    request = session.domain.query_request(session.domain.queries.get("draw_point"), Attempt(step, 0))
    replies: list = []
    asker = threading.Thread(target=lambda: replies.append(tablet.ask(request)), daemon=True)
    asker.start()
    wait_for(lambda: tablet.current is not None, what="the question")
    return asker, replies


def test_a_drop_during_a_question_is_held_measured_and_released_only_by_go_on(bound):
    session, tablet = bound
    control = session.control
    tablet.connections_changed(1)
    tablet.on_event({"event": "session_start", "g_des": 0.9, "T": 4, "targets": []})
    assert control.reason == START_REASON
    assert tablet.press_continue() == "continued"  # Start
    asker, replies = open_question(session, tablet)
    number = tablet.current.number
    tablet.connections_changed(0)  # the page reloads: its connection closes
    assert control.stopped_by == "watchdog" and control.reason == NO_DEVICE_REASON
    assert tablet.submit(1, number, {"points": [[10.0, 10.0]], "angle": 0.0}) == "stopped"
    time.sleep(0.3)
    tablet.connections_changed(1)  # and connects again
    assert control.stopped_by == "watchdog" and control.reason == RECONNECTED_REASON
    [drop] = tablet.drops
    assert drop["event"] == "link_drop" and drop["how"] == "closed" and drop["question"] == number
    assert 0.3 <= drop["duration_s"] < 1.0 and abs(drop["at"] - (time.time() - drop["duration_s"])) < 0.2
    view = tablet.view()
    # the same open question, one line saying what happened; nothing says "Stopped"
    assert view["phase"] == "question" and view["question"]["number"] == number
    assert view["back"]["question"] == number
    assert view["back"]["line"] == f"The connection dropped for {drop['duration_s']:.1f}\u00a0s; the robot waited."
    assert view["status"]["text"] == "The robot is waiting for you" and view["continue_label"] == "Go on"
    # the person answers (taken while held for the drop), once
    value = {"points": [[12.5, 20.0]], "angle": 0.5}
    assert tablet.submit(1, number, value) == "accepted"
    assert tablet.submit(1, number, value) == "stale"
    asker.join(5)
    assert replies[0].value == value
    view = tablet.view()
    assert view["phase"] == "stopped" and view["stop_title"] == "Thank you. Your answer is in"
    assert view["stop_text"].endswith("It moves again when you press Go on.")
    assert control.stopped  # still held: the answer is not the Go on
    assert tablet.press_continue() == "continued"
    events = logged(control)
    assert [e["event"] for e in events] == ["stop", "continue", "stop", "link_drop", "continue"]
    assert events[3] == {**drop, "t": 1, "attempt": 0, "before": "decision"}
    assert [e["source"] for e in events if e["event"] in ("stop", "continue")] == ["watchdog", "tablet",
                                                                                   "watchdog", "tablet"]


def test_a_lost_link_counts_from_the_last_message_heard_and_nothing_open_says_go_on(bound):
    session, tablet = bound
    control = session.control
    tablet.connections_changed(1)
    tablet.on_event({"event": "session_start", "g_des": 0.9, "T": 4, "targets": []})
    tablet.press_continue()
    tablet.connections_changed(0, lost=True, silent_s=1.5)
    time.sleep(0.2)
    tablet.connections_changed(1)
    [drop] = tablet.drops
    assert drop["how"] == "lost" and drop["question"] is None and 1.7 <= drop["duration_s"] < 2.2
    view = tablet.view()
    assert view["phase"] == "stopped" and view["stop_title"] == "The connection dropped"
    assert view["stop_text"] == (f"This tablet lost its connection for {drop['duration_s']:.1f}\u00a0s, so the robot "
                                 "waited. Nothing moved. Press Go on when you are ready for it to carry on.")
    # it drops again before Go on: the hold says so again, and Go on is refused without a tablet
    tablet.connections_changed(0)
    assert control.reason == NO_DEVICE_REASON
    assert tablet.press_continue().startswith("refused: ")
    tablet.connections_changed(1)
    assert control.reason == RECONNECTED_REASON and len(tablet.drops) == 2
    assert tablet.press_continue() == "continued"


def test_the_start_screen_says_nothing_moves_until_start_and_what_stop_does_then(bound):
    session, tablet = bound
    tablet.connections_changed(1)
    tablet.on_event({"event": "session_start", "g_des": 0.9, "T": 4, "targets": []})
    view = tablet.view()
    assert view["start"] and view["stop_title"] == "Ready when you are" and view["continue_label"] == "Start"
    assert view["status"]["text"] == "Not started yet"
    assert view["stop_text"] == ("Nothing will move until you press Start. Once it has started, the Stop button at "
                                 "the bottom of the screen stops the robot at any time.")


def test_a_run_closed_from_outside_logs_what_was_pressed_first():
    control = RunControl()
    control.stop("operator", "Ctrl-C in the terminal")
    control.note({"event": "link_drop", "at": 1.0, "duration_s": 0.5, "how": "closed", "question": None})
    control.close()
    out: list[dict] = []
    with pytest.raises(RunStopped):
        control.checkpoint("motion", 3, 1, out.append)
    assert [(e["event"], e["t"], e["attempt"], e["before"]) for e in out] == [("stop", 3, 1, "motion"),
                                                                              ("link_drop", 3, 1, "motion")]
    assert out[0]["reason"] == "Ctrl-C in the terminal"
    other = RunControl()
    other.stop("operator", "Ctrl-C in the terminal")
    later: list[dict] = []
    other.log_pending("end", 7, 0, later.append)
    other.log_pending("end", 7, 0, later.append)  # once
    assert [(e["event"], e["source"], e["before"]) for e in later] == [("stop", "operator", "end")]


def test_link_drop_has_a_schema_of_its_own_and_a_row_in_the_docs():
    name, schema = event_schema("link_drop")
    assert name == "empc.link_drop"
    assert {"at", "duration_s", "how"} <= set(schema["required"])
    assert schema["properties"]["how"]["enum"] == ["closed", "lost"]
    docs = (Path(__file__).resolve().parents[1] / "docs" / "cli.md").read_text(encoding="utf-8")
    row = next(line for line in docs.splitlines() if line.startswith("| `link_drop` |"))
    for field in EVENT_FIELDS["link_drop"][1]:
        assert field in row, field


@pytest.mark.parametrize("said, to_them", [
    ("the person chose the mashed potato next", "you chose the mashed potato next"),
    ("The person asked for a smaller bite", "You asked for a smaller bite"),
    ("the person's choice", "your choice"),
    ("a personal best", "a personal best"),
])
def test_the_plan_line_is_said_to_the_person(said, to_them):
    assert to_the_person(said) == to_them


def test_the_monitor_lists_each_drop_and_its_length():
    pytest.importorskip("viser")
    from empc_core.viz.monitor import drops_line

    assert drops_line([]) == ""
    one = [{"duration_s": 0.4, "question": 3}]
    assert drops_line(one) == "\n\n1 connection drop, lasting: 0.4 s (question 3 open)"
    five = [{"duration_s": d, "question": None} for d in (0.3, 1.0, 2.94, 0.5, 12.0)]
    assert drops_line(five) == "\n\n5 connection drops, the last three: 2.9 s, 0.5 s, 12.0 s"
