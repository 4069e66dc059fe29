"""The participant's tablet without a browser: its answering rules, Stop and Continue, the
g_des rule, the plain words, and the web server's access control (every request to loopback)."""

from __future__ import annotations

import contextlib
import json
import sys
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

# ui_harness (the picture domain) lives with the browser tests; these tests need no browser, so
# they sit here, where `make mutate` runs them against the session's Stop and tablet paths
sys.path.insert(0, str(Path(__file__).resolve().parent / "viz"))

from ui_harness import picture_domain, picture_session, read_log, wait_for  # noqa: E402

pytest.importorskip("starlette")
pytest.importorskip("uvicorn")

from empc_core.domain import InteractionType, NoAnswer, QueryRequest, TaskStep  # noqa: E402
from empc_core.errors import RunStopped  # noqa: E402
from empc_core.run_control import RunControl  # noqa: E402
from empc_core.tablet import TabletOptions, TabletResponder  # noqa: E402
from empc_core.tablet.access import exposure_warning, is_loopback, origin_ok, qr_matrix, token_ok  # noqa: E402
from empc_core.tablet.question import check_value  # noqa: E402
from empc_core.tablet.words import StatusWords, engagement_words, plain_name  # noqa: E402
from empc_core.testing import EventRecorder as Recorder  # noqa: E402


def request(kind="choice", assists=frozenset(), truth="red", fields=None, skill="poke"):
    query = InteractionType("q", 1, 1, 0.5, assists, kind)
    return QueryRequest(query, TaskStep(1, skill, "carrot_2"), 0, "Which?", options=["red", "blue"], truth=truth,
                        fields=fields or {}, subject="carrot")


def ask_in_thread(tablet, req):
    box = {}

    def run():
        try:
            box["answer"] = tablet.ask(req)
        except BaseException as exc:  # noqa: BLE001 - handed to the test
            box["error"] = exc

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    wait_for(lambda: tablet.current is not None, what="the question to open")
    return thread, box


def answer_until_done(tab, thread, timeout=30.0):
    """Answer every question of the picture domain until the run's thread ends."""
    deadline = time.monotonic() + timeout
    while thread.is_alive():
        assert time.monotonic() < deadline, "the run did not finish"
        question = tab.current
        if question is not None and not question.outcome:
            kind = question.request.query.form
            tab.submit(1, question.number, "green" if kind == "choice" else {"points": [[5.0, 5.0]], "angle": 0.0})
        time.sleep(0.01)


# ---------------------------------------------------------------- answering rules


def test_the_first_answer_counts_and_any_other_number_is_stale(tablet):
    t = tablet()
    thread, box = ask_in_thread(t, request())
    number = t.current.number
    assert t.submit(1, number + 1, "red") == "stale"  # a question not (or no longer) on screen
    assert t.submit(1, number, "purple") == "invalid: not one of the options ['red', 'blue']"
    assert t.submit(1, number, "red") == "accepted"
    assert t.submit(2, number, "blue") == "stale"  # a double tap or a second tablet
    thread.join(5)
    answer = box["answer"]
    assert answer.value == "red" and answer.source == "tablet" and answer.correct is True
    assert answer.details == {"tablet_question": number}
    assert t.last.answered_by == 1 and t.current is None


@pytest.mark.parametrize("value, problem", [
    ({"points": []}, "needs 1 point(s), got 0"),
    ({"points": [[1, 2], [3, 4]]}, "needs 1 point(s), got 2"),
    ({"points": [[1, float("nan")]]}, "each point is [x, y] in image pixels"),
    ({"points": [[1, 2]]}, "this drawing needs an angle [rad]"),
    ([1, 2], 'a drawing answer is {"points": [[x, y], ...]}'),
])
def test_a_drawing_answer_is_checked_before_it_reaches_the_session(value, problem):
    req = request("points", frozenset({"poke"}), truth=None, fields={"points": 1, "angle": True})
    assert check_value(req, value) == problem
    assert check_value(req, {"points": [[1.5, 2.0]], "angle": 0.3}) is None


def test_an_answer_the_domain_cannot_use_is_asked_again_with_its_reason(tablet, caplog):
    reason = "The camera could not tell how far away the spot you tapped is. Please tap again."
    req = request("points", frozenset({"poke"}), truth=None, fields={"points": 1})
    req.check = lambda value: reason if value["points"][0][0] < 10 else None
    t = tablet()
    thread, box = ask_in_thread(t, req)
    number = t.current.number
    assert t.view()["question"]["again"] is None
    assert t.submit(1, number, {"points": [[3.0, 4.0]]}) == f"again: {reason}"
    # still open, on every page, saying why; a malformed answer is still refused as before
    assert t.current is not None and t.current.number == number and not t.current.outcome and thread.is_alive()
    assert t.view()["question"]["again"] == reason
    assert t.submit(1, number, {"points": []}).startswith("invalid: ")
    assert t.submit(2, number, {"points": [[12.0, 4.0]]}) == "accepted"
    thread.join(5)
    answer = box["answer"]
    assert answer.value == {"points": [[12.0, 4.0]]}
    assert answer.details["asked_again"] == [{"reason": reason, "value": {"points": [[3.0, 4.0]]}}]
    # a check that fails does not keep the person from answering (its answer is taken, and said)
    req2 = request("points", frozenset({"poke"}), truth=None, fields={"points": 1})
    req2.check = lambda value: 1 / 0
    thread, box = ask_in_thread(t, req2)
    with caplog.at_level("ERROR"):
        assert t.submit(1, t.current.number, {"points": [[3.0, 4.0]]}) == "accepted"
    thread.join(5)
    assert "asked_again" not in box["answer"].details and "check of an answer" in caplog.text


def test_an_answer_sent_again_with_its_key_lands_once_whatever_the_connection(tablet):
    # a page that lost its link just after sending an answer sends it again with the same key
    # (tests/viz/test_reconnect_browser.py): the first that arrives counts, a copy changes nothing
    reason = "Please tap nearer the middle."
    req = request("points", frozenset({"poke"}), truth=None, fields={"points": 1})
    req.check = lambda value: reason if value["points"][0][0] < 10 else None
    t = tablet()
    thread, box = ask_in_thread(t, req)
    number = t.current.number
    near, far = {"points": [[3.0, 4.0]]}, {"points": [[12.0, 4.0]]}
    # a copy of an answer asked again is not asked again twice
    assert t.submit(1, number, near, key="1.1.a") == f"again: {reason}"
    assert t.submit(2, number, near, key="1.1.a") == f"again: {reason}"
    assert len(t.current.again) == 1 and not t.current.outcome
    # a copy of the answer taken: the same result, on any connection, and nothing else changes
    assert t.submit(1, number, far, key="1.2.a") == "accepted"
    assert t.submit(2, number, far, key="1.2.a") == "accepted"
    assert t.submit(2, number, far, key="2.1.b") == "stale"  # another answer (a second tablet): stale as before
    assert t.submit(2, number, far) == "stale"
    thread.join(5)
    assert box["answer"].value == far and t.last.answered_by == 1
    assert box["answer"].details["asked_again"] == [{"reason": reason, "value": near}]
    # a refused answer's key is not kept: the same answer, sent again, is judged afresh
    thread, box = ask_in_thread(t, request())
    number = t.current.number
    assert t.submit(1, number, "purple", key="1.3.a").startswith("invalid: ")
    assert t.submit(1, number, "red", key="1.3.a") == "accepted"
    thread.join(5)
    assert box["answer"].value == "red"
    # a key that is not a short string is no key
    thread, box = ask_in_thread(t, request())
    number = t.current.number
    assert t.submit(1, number, "red", key=["1"]) == "accepted"
    assert t.submit(1, number, "red", key=["1"]) == "stale"
    thread.join(5)


def test_an_engagement_only_question_lapses_with_proceed_and_shows_the_time_left(tablet, caplog):
    t = tablet(on_timeout="proceed", timeout_s=0.6)
    thread, box = ask_in_thread(t, request())
    view = t.view()
    assert view["phase"] == "question" and 0 < view["question"]["remaining_s"] <= 0.6
    with caplog.at_level("WARNING"):
        thread.join(10)
    assert box["answer"] == NoAnswer("timeout: no answer within 0.6 s (on_timeout: proceed)",
                                     {"tablet_question": 1})
    assert t.timeouts == 1 and t.last.outcome == "lapsed" and "lapsed after 0.6 s" in caplog.text
    assert t.submit(1, 1, "red") == "stale"


def test_without_proceed_there_is_no_countdown_and_task_assistive_questions_never_lapse(tablet):
    t = tablet(on_timeout="proceed", timeout_s=0.05)
    thread, box = ask_in_thread(t, request("points", frozenset({"poke"}), truth=None, fields={"points": 1}))
    assert t.view()["question"]["remaining_s"] is None
    time.sleep(0.2)  # four timeouts' worth: it must still be open
    assert t.current is not None and t.submit(3, t.current.number, {"points": [[1.0, 2.0]]}) == "accepted"
    thread.join(5)
    assert box["answer"].value == {"points": [[1.0, 2.0]]} and t.timeouts == 0
    assert tablet(on_timeout="wait").options.on_timeout == "wait"


def test_closing_the_tablet_ends_a_waiting_run(tablet):
    t = tablet()
    thread, box = ask_in_thread(t, request())
    t.close()
    thread.join(5)
    assert isinstance(box["error"], RunStopped)
    with pytest.raises(RunStopped):
        t.ask(request())


def test_engagement_only_questions_are_labelled_when_asked_and_the_log_says_so(tmp_path):
    log = tmp_path / "run.jsonl"
    with picture_domain():
        session = picture_session(log, responder={"name": "tablet", "options": {"port": 0,
                                                                                "label_engagement_only": True}})
        tab = session.responder
        thread = threading.Thread(target=session.run, daemon=True)
        thread.start()
        try:
            wait_for(lambda: tab.current is not None, what="the first question")
            first = tab.view()["question"]
            assert first["just_for_you"] is True and first["form"] == "choice"  # color_mcq assists nothing
            tab.submit(1, first["number"], "green")
            wait_for(lambda: tab.current is not None and tab.current.number == 2, what="the drawing question")
            second = tab.view()["question"]
            assert second["just_for_you"] is False  # draw_point assists poke
            tab.submit(1, 2, {"points": [[10.0, 10.0]], "angle": 0.0})
            answer_until_done(tab, thread)
        finally:
            tab.close()
            for obs in session.observers:
                obs.close()
    answers = [e for e in read_log(log) if e["event"] == "answer"]
    assert [a.get("details", {}).get("labelled_engagement_only", False) for a in answers][:2] == [True, False]
    queries = [e for e in read_log(log) if e["event"] == "query"]
    assert [q["query_id"] for q in queries] == list(range(1, len(queries) + 1))
    assert [a["query_id"] for a in answers] == [q["query_id"] for q in queries]
    assert [q["task_assistive"] for q in queries][:2] == [False, True]


# ---------------------------------------------------------------- Stop and Continue


class SlowArm:
    """Wraps a domain so that ``execute`` waits for ``release`` and ``on_stop`` is recorded."""

    def __init__(self, domain):
        self.domain = domain
        self.moving = threading.Event()
        self.release = threading.Event()
        self.stops: list[tuple[str, bool]] = []

    def __getattr__(self, name):
        return getattr(self.domain, name)

    def execute(self, attempt, answer, rng):
        self.moving.set()
        self.release.wait(10)
        return self.domain.execute(attempt, answer, rng)

    def on_stop(self, source):
        self.stops.append((source, self.moving.is_set() and not self.release.is_set()))


def simulated(tmp_path, **sections):
    return picture_session(None, responder={"name": "simulated_user"}, **sections)


def test_stop_holds_the_session_before_its_next_decision_until_continue():
    rec = Recorder()
    with picture_domain():
        session = simulated(None)
    session.observers.append(rec)
    assert session.control.stop("tablet")
    assert not session.control.stop("monitor")  # already stopped: one stop, by its first source
    thread = threading.Thread(target=session.run, daemon=True)
    thread.start()
    wait_for(lambda: "stop" in rec.kinds(), what="the stop to be logged")
    assert rec.kinds() == ["session_start", "stop"]  # held before the very first decision
    stop = rec.events[1]
    assert (stop["source"], stop["t"], stop["attempt"], stop["before"]) == ("tablet", 1, 0, "decision")
    assert session.control.resume("monitor")
    thread.join(10)
    kinds = rec.kinds()
    assert kinds[2] == "continue" and kinds[3] == "decision" and kinds[-1] == "session_end"
    assert rec.events[2]["source"] == "monitor" and rec.events[2]["held_s"] >= 0
    assert not session.control.resume("monitor")  # not stopped any more


def test_stop_during_a_motion_reaches_the_domain_at_once_and_holds_before_the_next_one():
    rec = Recorder()
    with picture_domain():
        session = simulated(None)
    arm = SlowArm(session.domain)
    session.domain = arm
    session.observers.append(rec)
    thread = threading.Thread(target=session.run, daemon=True)
    thread.start()
    arm.moving.wait(10)
    session.control.stop("tablet")
    assert arm.stops == [("tablet", True)]  # told while execute was still running
    arm.release.set()
    wait_for(lambda: "stop" in rec.kinds(), what="the stop to be logged")
    after_stop = rec.kinds()[rec.kinds().index("stop"):]
    assert after_stop == ["stop"]  # nothing decided or moved after it
    stop = rec.events[rec.kinds().index("stop")]
    assert stop["before"] == "decision" and stop["t"] == 2  # step 1's motion finished, step 2 held
    assert rec.kinds()[-3:-1] == ["attempt", "step_end"]
    session.control.resume("tablet")
    thread.join(10)
    assert rec.kinds()[-1] == "session_end"


def test_a_stop_withdrawn_while_a_question_was_open_is_still_logged(tablet):
    rec = Recorder()
    with picture_domain():
        session = picture_session(None, responder={"name": "tablet", "options": {"port": 0}})
    tab = session.responder
    session.observers.append(rec)
    thread = threading.Thread(target=session.run, daemon=True)
    thread.start()
    try:
        wait_for(lambda: tab.current is not None, what="the first question")
        assert tab.press_stop() == "stopped"
        assert tab.view()["phase"] == "stopped"
        assert tab.submit(1, tab.current.number, "green") == "stopped"  # no answers while stopped
        assert tab.press_continue() == "continued"
        assert tab.submit(1, tab.current.number, "green") == "accepted"
        wait_for(lambda: "stop" in rec.kinds(), what="the presses to be logged")
        i = rec.kinds().index("stop")
        assert rec.kinds()[i:i + 2] == ["stop", "continue"] and rec.kinds()[i - 1] == "answer"
        assert rec.events[i]["before"] == "motion" and rec.events[i]["at"] <= rec.events[i + 1]["at"]
        answer_until_done(tab, thread)
    finally:
        tab.close()


def test_closing_a_stopped_run_ends_it():
    control = RunControl()
    control.stop("tablet")
    errors = []

    def held():
        try:
            control.checkpoint("decision", 1, 0)
        except RunStopped as exc:
            errors.append(exc)

    thread = threading.Thread(target=held)
    thread.start()
    control.close()
    thread.join(5)
    assert len(errors) == 1 and not thread.is_alive()


def test_a_listener_that_fails_does_not_keep_the_others_from_hearing():
    control = RunControl()
    heard = []
    control.add_listener(lambda kind, source: 1 / 0)
    control.add_listener(lambda kind, source: heard.append((kind, source)))
    control.stop("monitor")
    control.resume("tablet")
    assert heard == [("stop", "monitor"), ("continue", "tablet")]


# ---------------------------------------------------------------- the user's g_des against the schedule


@pytest.mark.parametrize("overrides, expected", [
    (False, [0.9, 0.9, 0.7, 0.7, 0.7, 0.7]),  # the user chose 0.7 after step 2: the schedule's 0.2 is skipped
    (True, [0.9, 0.9, 0.7, 0.2, 0.2, 0.2]),  # the schedule overrides the user from step 4
])
def test_the_users_choice_wins_over_the_schedule_unless_configured(overrides, expected):
    rec = Recorder()
    with picture_domain():
        session = picture_session(None, responder={"name": "simulated_user"}, task={"steps": 6},
                                  user={"g_des_schedule": [{"step": 4, "g_des": 0.2}],
                                        "schedule_overrides_user": overrides})

    class Slider:
        def on_event(self, event):
            if event["event"] == "step_end" and event["t"] == 2:
                session.request_g_des(0.7)

        def close(self):
            pass

    session.observers += [Slider(), rec]
    steps = session.run().steps
    assert [s.g_des for s in steps] == expected
    skipped = [e for e in rec.events if e["event"] == "g_des_schedule_skipped"]
    changes = [(e["t"], e["g_des"], e["source"]) for e in rec.events if e["event"] == "g_des_change"]
    if overrides:
        assert not skipped and changes == [(3, 0.7, "user"), (4, 0.2, "schedule")]
    else:
        assert changes == [(3, 0.7, "user")]
        assert [(e["t"], e["g_des"], e["kept"]) for e in skipped] == [(4, 0.2, 0.7)]
        assert "schedule_overrides_user: false" in skipped[0]["reason"]


def test_without_a_user_choice_the_schedule_applies():
    with picture_domain():
        session = picture_session(None, responder={"name": "simulated_user"}, task={"steps": 5},
                                  user={"g_des_schedule": [{"step": 3, "g_des": 0.2}]})
    assert [s.g_des for s in session.run().steps] == [0.9, 0.9, 0.2, 0.2, 0.2]


def test_the_engagement_choice_is_shown_as_requested_then_in_effect(tablet):
    with picture_domain():
        session = picture_session(None, responder={"name": "simulated_user"})
    t = tablet()
    t.bind(session)
    assert t.view()["engagement"]["value"] == 0.9 and t.view()["engagement"]["words"] == "As much as I can"
    assert t.choose_g_des("a lot") == "invalid: a number in [0, 1]"
    assert t.choose_g_des(1.5) == "invalid: a number in [0, 1]"
    assert t.choose_g_des(0.25) == "accepted"
    assert t.view()["engagement"]["requested"] == 0.25 and t.view()["engagement"]["value"] == 0.9
    session.run()
    engagement = t.view()["engagement"]
    assert engagement["value"] == 0.25 and engagement["requested"] is None and engagement["words"] == "A little"
    assert t.view()["phase"] == "done" and t.view()["status"]["text"] == "All done. Thank you!"


# ---------------------------------------------------------------- words


def test_plain_words_for_people():
    assert plain_name("mashed_potato_2") == "mashed potato" and plain_name("green-beans") == "green beans"
    assert [engagement_words(g) for g in (0.0, 0.3, 0.5, 0.74, 1.0)] == [
        "Not at all", "A little", "Some", "A lot", "As much as I can"]
    words = StatusWords({"skewer": "Picking up the {target}", "thinking": "Looking at the plate"})
    assert words.for_event({"event": "motion", "skill": "skewer", "target": "turkey_1"}) == (
        "moving", "Picking up the turkey")
    assert words.for_event({"event": "motion", "skill": "scoop", "target": "rice"}) == ("moving", "Working on the rice")
    assert words.for_event({"event": "decision", "target": ""}) == ("thinking", "Looking at the plate")
    assert words.for_event({"event": "attempt", "success": False, "target": "rice"}, retries_left=True)[0] == "retrying"
    assert words.for_event({"event": "attempt", "success": False, "target": "rice"}, retries_left=False) is None
    assert StatusWords({"moving": "Busy with {nothing}"}).say("moving", "x") == "Busy with {nothing}"


# ---------------------------------------------------------------- access


def test_token_origin_and_loopback_rules():
    assert token_ok("abc", "abc") and not token_ok("abd", "abc") and not token_ok(None, "abc")
    assert origin_ok("http://127.0.0.1:8081", "127.0.0.1:8081")
    assert not origin_ok("http://evil.example", "127.0.0.1:8081") and not origin_ok(None, "127.0.0.1:8081")
    assert is_loopback("127.0.0.1") and is_loopback("::1") and is_loopback("localhost")
    assert not is_loopback("0.0.0.0") and not is_loopback("192.168.1.20")
    assert exposure_warning("tablet", "127.0.0.1") is None
    warning = exposure_warning("tablet", "0.0.0.0")
    assert "any device on every network this machine is on can reach it" in warning and "token" in warning
    assert "the monitor has no token" in exposure_warning("monitor", "192.168.1.20")


def test_the_qr_code_has_its_finder_patterns_and_quiet_zone():
    rows = qr_matrix("http://192.168.1.20:8081/?t=" + "x" * 22)
    n = len(rows)
    assert all(len(r) == n for r in rows) and (n - 8 - 17) % 4 == 0  # 4 quiet modules a side, version size
    assert all(v == 0 for v in rows[0]) and all(r[0] == 0 for r in rows)
    finder = [r[4:11] for r in rows[4:11]]
    assert finder[0] == [1] * 7 and finder[3] == [1, 0, 1, 1, 1, 0, 1] and finder[1] == [1, 0, 0, 0, 0, 0, 1]


def _get(url, headers=None):
    try:
        with urllib.request.urlopen(urllib.request.Request(url, headers=headers or {}), timeout=10) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read()


def _ws_status(url, origin):
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    try:
        with connect(url, origin=origin, open_timeout=10) as ws:
            hello = json.loads(ws.recv(timeout=10))
            view = json.loads(ws.recv(timeout=10))
            return 101, (hello, view)
    except InvalidStatus as exc:
        return exc.response.status_code, None


@pytest.mark.parametrize("bind", ["127.0.0.1", "0.0.0.0"])
def test_every_request_without_the_token_is_refused(tablet, bind):
    """Bound to loopback or to every interface, and always reached through 127.0.0.1."""
    t = TabletResponder(TabletOptions(host=bind, port=0))
    t.start()
    try:
        base = f"http://127.0.0.1:{t.server.port}"
        good = f"?t={t.token}"
        for path in ("/", "/static/tablet.js", "/static/tablet.css", "/image/1/image.png"):
            assert _get(base + path)[0] == 403
            assert _get(base + path + "?t=wrong")[0] == 403
        status, body = _get(base + "/" + good)
        assert status == 200 and f"static/tablet.js?t={t.token}".encode() in body
        assert _get(base + "/static/tablet.js" + good)[0] == 200
        assert _get(base + "/static/other.js" + good)[0] == 404
        ws = f"ws://127.0.0.1:{t.server.port}/ws"
        assert _ws_status(ws, base)[0] == 403
        assert _ws_status(ws + "?t=wrong", base)[0] == 403
        assert _ws_status(ws + good, "http://evil.example")[0] == 403  # another site's page
        status, (hello, view) = _ws_status(ws + good, base)
        assert status == 101 and hello["type"] == "hello" and view["type"] == "view"
        assert view["phase"] == "status" and view["can_stop"] is False  # no session bound
        assert _get(base + "/" + good, {"Origin": "http://evil.example"})[0] == 403
    finally:
        t.close()


def test_the_page_loads_nothing_from_outside():
    from importlib import resources

    static = resources.files("empc_core.tablet").joinpath("static")
    names = sorted(f.name for f in static.iterdir())
    assert names == ["prefs.js", "scan.js", "tablet.css", "tablet.html", "tablet.js"]
    for name in names:
        # SVG's namespace is a name, not an address anything is loaded from
        text = static.joinpath(name).read_text(encoding="utf-8").replace('"http://www.w3.org/2000/svg"', "")
        assert "https://" not in text and "http://" not in text and "//cdn" not in text, name


def test_a_busy_port_is_an_error_not_a_silent_move(tablet):
    from empc_core.errors import ConfigError

    first = tablet()
    second = TabletResponder(TabletOptions(port=first.server.port))
    with pytest.raises(ConfigError, match=f"tablet: cannot listen on 127.0.0.1:{first.server.port}"):
        second.start()


def test_the_tablet_is_registered_as_the_responder_named_tablet():
    from empc_core.plugins import get_registry

    entry = get_registry().get("responder", "tablet")
    assert entry.options_model is TabletOptions
    assert TabletOptions().lock_ms == 1000 and TabletOptions().host == "127.0.0.1"


def test_the_last_screen_reaches_the_page_before_the_tablet_stops_serving():
    """A study's end says "That's everything" and stops serving at once: the page must get that
    screen before its link closes (else the person ends on "Not connected"). A few times, each
    with the server's loop held up as on a loaded machine, since what it guards against is a race
    between the last view and the shutdown (seen once in a whole-suite run)."""
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    for _ in range(4):
        t = TabletResponder(TabletOptions(port=0))
        t.start()
        port = t.server.port
        try:
            with connect(f"ws://127.0.0.1:{port}/ws?t={t.token}", origin=f"http://127.0.0.1:{port}",
                         open_timeout=10) as ws:
                assert json.loads(ws.recv(timeout=10))["type"] == "hello"
                assert json.loads(ws.recv(timeout=10))["type"] == "view"
                # the server's loop busy for a moment (as on a loaded machine), so that the last view
                # and the shutdown are both waiting for it when it runs again
                t.server._loop.call_soon_threadsafe(time.sleep, 0.2)
                t.say("That's everything. Thank you!", ended=True)
                t.close()
                views = []
                try:
                    while True:
                        message = json.loads(ws.recv(timeout=10))
                        if message["type"] == "view":
                            views.append(message)
                except ConnectionClosed:
                    pass
        finally:
            t.close()
        assert views and views[-1]["phase"] == "done"
        assert views[-1]["status"]["text"] == "That's everything. Thank you!"


@contextlib.contextmanager
def bound_tablet():
    """A picture session answered on the tablet, its tablet bound to it (not serving a run);
    (session, tablet), closed afterwards."""
    with picture_domain():
        session = picture_session(None, responder={"name": "tablet", "options": {"port": 0}})
    tab = session.responder
    tab.bind(session)
    try:
        yield session, tab
    finally:
        tab.close()


def test_the_tablet_offers_no_continue_over_the_stop_of_a_run_that_ended_early():
    # the session's own stop at Ctrl-C, SIGTERM or an error is final: the page hides Continue
    # (tablet.js) and a Continue sent anyway changes nothing
    with bound_tablet() as (session, tab):
        assert tab.view()["can_continue"] is True
        session.control.stop("error", "an error: RuntimeError: the plate camera stopped", final=True)
        view = tab.view()
        assert view["phase"] == "stopped" and view["can_continue"] is False
        assert view["stop_text"] == ("The run stopped because of an error. The robot stays where it is and will not "
                                     "move by itself. Please tell the experimenter.")
        tab.press_continue()
        assert session.control.stopped_by == "error"


def test_the_tablet_says_who_ended_the_run_a_person_at_ctrl_c_the_computer_at_sigterm():
    # SIGTERM comes from the system (a shutdown, a service manager, a kill): nobody may have
    # pressed anything, so the person is not told that the experimenter did
    from empc_core.operator_signals import REASONS
    import signal

    words = {}
    for signum in (signal.SIGINT, signal.SIGTERM):
        with bound_tablet() as (session, tab):
            session.control.stop("operator", REASONS[signum], final=True)
            words[signum] = tab.view()["stop_text"]
    assert words[signal.SIGINT] == "The experimenter ended the run. The robot stays where it is and will not move by itself."
    assert words[signal.SIGTERM] == ("The computer running the robot ended the run. The robot stays where it is and will "
                                     "not move by itself. Please tell the experimenter.")


def test_a_stop_from_the_monitor_is_the_experimenters_as_everywhere_else_on_the_page():
    # the page calls the person at the other computer "the experimenter" ("call the
    # experimenter", "Please tell the experimenter"): a Stop from their monitor says so too
    with bound_tablet() as (_, tab):
        assert tab.press_stop("monitor") == "stopped"
        view = tab.view()
        assert view["phase"] == "stopped" and view["stopped_by"] == "monitor"
        assert view["stop_text"] == "Stopped by the experimenter. The robot will not move until you press Continue."
        assert "operator" not in view["stop_text"]
