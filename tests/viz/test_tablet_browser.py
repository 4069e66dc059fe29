"""The participant's tablet in a real browser (Debian's chromium through Playwright, touch
emulation at a 390×844 phone and a 1024×768 tablet). Every request goes to 127.0.0.1."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))  # ui_harness, beside this file

from ui_harness import (  # noqa: E402
    LAYOUT_CHECK,
    SessionRun,
    axe_violations,
    chromium_available,
    enabled,
    open_view,
    picture_domain,
    picture_session,
    read_log,
    tablet_page,
    unlocked,
    wait_for,
)

pytest.importorskip("starlette")
pytest.importorskip("playwright")
pytest.importorskip("axe_playwright_python")
pytestmark = [pytest.mark.browser, pytest.mark.skipif(
    not chromium_available(),
    reason="needs Debian's chromium at /usr/bin/chromium (apt-get install -y chromium)",
)]


class Served(SessionRun):
    """A picture-domain session answered on the tablet, run in a thread; see :func:`served`."""

    def __init__(self, log: Path, options: dict, **sections):
        with picture_domain():
            session = picture_session(log, responder={"name": "tablet", "options": {"port": 0, **options}},
                                      **sections)
        super().__init__(session, log)


@pytest.fixture
def served(tmp_path):
    made = []

    def make(options: dict | None = None, **sections) -> Served:
        s = Served(tmp_path / f"run{len(made)}.jsonl", options or {}, **sections)
        made.append(s)
        return s

    yield make
    for s in made:
        s.close()


def choose_involvement(page, words: str) -> None:
    """Choose the involvement ``words`` on the tablet as a person does: open its screen from
    the header, pick the level, confirm with "Use …"; back where the page was."""
    page.locator("#involve-open").tap()
    page.get_by_role("button", name=words, exact=True).tap()
    page.get_by_role("button", name=f"Use “{words}”").tap()
    page.get_by_text(f"✓ Changed to “{words}”, from the next step.").first.wait_for()


def wait_for_question(s: Served, number: int):
    wait_for(lambda: s.tablet.current is not None and s.tablet.current.number == number,
             what=f"question {number} to open")


# ---------------------------------------------------------------- layout and accessibility


@pytest.mark.parametrize("device", ["phone", "tablet"])
def test_every_state_is_large_plain_uncovered_and_passes_axe(served, chromium, device, tmp_path):
    s = served({"label_engagement_only": True, "on_timeout": "proceed", "timeout_s": 300, "lock_ms": 50})
    page = tablet_page(chromium, s.url, device, shows="Waiting for the robot to start")
    states = {}

    def check(state: str):
        layout = page.evaluate(LAYOUT_CHECK)
        assert layout["problems"] == [], (state, layout["problems"])
        assert axe_violations(page) == [], state
        states[state] = layout

    check("before the run, between questions")
    s.start()
    page.get_by_text("What colour is the item?").first.wait_for()
    unlocked(page)  # the input lock
    check("choice, labelled, countdown")
    assert page.locator("#q-just").is_visible() and page.locator("#q-countdown").is_visible()
    assert page.get_by_role("img", name="Picture for: What colour is the item?").is_visible()
    page.get_by_role("button", name="Green").tap()
    page.get_by_text("Where should I poke it, and at what angle?").first.wait_for()
    assert "Answer received" not in page.locator("#notice").inner_text()  # no receipt over a new question
    unlocked(page)
    picture = page.locator("#q-picture").bounding_box()
    page.touchscreen.tap(picture["x"] + picture["width"] * 0.5, picture["y"] + picture["height"] * 0.5)
    page.get_by_text("Point placed. Tap again to move it.").first.wait_for()
    check("drawing")
    drawing = states["drawing"]["picture"]
    if device == "phone":  # as wide as the controls under it leave room for, most of the screen's width
        assert drawing["width"] >= 0.6 * (states["drawing"]["width"] - 32)
    else:  # beside its controls, and at least half the screen wide
        assert drawing["width"] >= 0.5 * states["drawing"]["width"]
    page.get_by_role("button", name="Stop the robot").tap()
    page.get_by_role("heading", name="Stopped").wait_for()
    check("stopped")
    enabled(page.get_by_role("button", name="Continue")).tap()  # Continue unlocks after a second
    page.get_by_role("heading", name="Stopped").wait_for(state="hidden")
    s.tablet.choose_g_des(0.0)  # no more questions after this one: the run goes to its end
    page.get_by_role("button", name="Send my drawing").tap()
    page.get_by_role("heading", name="All done. Thank you!").wait_for(timeout=20_000)
    check("done")
    stop = page.get_by_role("button", name="The robot has finished")
    assert stop.is_visible() and stop.is_disabled()
    page.screenshot(path=str(tmp_path / f"{device}_done.png"))


def test_the_status_screen_between_questions_is_plain_words(served, chromium):
    s = served({}, user={"g_des": 0.0}, task={"steps": 3})  # g_des 0: only forced questions
    s.tablet.options.lock_ms = 0
    page = tablet_page(chromium, s.url, "phone", shows="Waiting for the robot to start")
    assert page.evaluate(LAYOUT_CHECK)["problems"] == []
    assert axe_violations(page) == []
    assert "g_des" not in page.locator("body").inner_text()
    s.start()
    page.get_by_text("Where should I poke it").first.wait_for()  # step 2 is poke: forced
    assert "g_des" not in page.locator("body").inner_text()
    assert page.get_by_role("button", name="Change how involved you are. Now: Not at all").is_visible()


# ---------------------------------------------------------------- answers that cannot land on the wrong question


def test_a_double_tap_answers_only_one_question(served, chromium):
    s = served({}).start()
    page = tablet_page(chromium, s.url, "phone", shows="What colour is the item?")
    unlocked(page)  # the first tap once question 1 takes taps; the second lands in question 2's lock
    green = page.get_by_role("button", name="Green").bounding_box()
    x, y = green["x"] + green["width"] / 2, green["y"] + green["height"] / 2
    page.touchscreen.tap(x, y)
    page.wait_for_timeout(350)
    page.touchscreen.tap(x, y)  # where the next question's picture now is
    wait_for_question(s, 2)
    page.get_by_text("Where should I poke it").first.wait_for()
    page.wait_for_timeout(800)
    assert page.get_by_text("Tap the picture to place the point.").first.is_visible()  # the second tap placed nothing
    assert len(s.events("answer")) == 1 and s.tablet.current.number == 2 and not s.tablet.current.outcome


def test_a_new_question_locks_its_inputs_for_the_configured_time(served, chromium):
    s = served({"lock_ms": 1500})
    page = tablet_page(chromium, s.url, "tablet", shows="Waiting for the robot to start")
    # In the page: when question 1 is built (a MutationObserver runs right after the page builds
    # it, and the lock starts there) and when its first answer button is first seen enabled.
    page.evaluate("""() => {
        const title = document.getElementById('q-title');
        new MutationObserver(() => {
            if (window.appeared === undefined && title.textContent.startsWith('Question 1')) {
                window.appeared = performance.now();
                const first = document.querySelector('#q-controls button');
                window.lockedAtFirst = first.getAttribute('aria-disabled') === 'true';
                window.focusedAtFirst = document.activeElement === first;  // locked, yet it has the focus
            }
        }).observe(document.body, {subtree: true, childList: true, characterData: true});
        const tick = () => {
            const b = document.querySelector('#q-controls button');
            if (window.appeared !== undefined && b && b.getAttribute('aria-disabled') !== 'true') {
                window.unlocked = performance.now(); return;
            }
            requestAnimationFrame(tick);
        };
        requestAnimationFrame(tick);
    }""")
    s.start()
    page.wait_for_function("() => window.unlocked !== undefined", timeout=15_000)
    assert page.evaluate("() => window.lockedAtFirst") is True
    assert page.evaluate("() => window.focusedAtFirst") is True
    held = page.evaluate("() => window.unlocked - window.appeared")
    # ms: locked at least the configured 1500 ms from when the question appeared. The observer runs
    # at the end of the task that built the question; the page counts the lock again from the first
    # frame that shows it (later still), so a busy machine makes the hold longer, never shorter
    assert held >= 1500
    page.get_by_role("button", name="Green").tap()
    wait_for(lambda: len(s.events("answer")) == 1, what="the answer")


def test_an_answer_to_a_question_that_has_closed_is_refused_and_the_page_says_so(served, chromium):
    s = served({"on_timeout": "proceed", "timeout_s": 2.0, "lock_ms": 0})
    page = tablet_page(chromium, s.url, "phone")
    hold = {"on": False, "queued": []}

    def route(ws):
        server = ws.connect_to_server()
        ws.on_message(lambda message: server.send(message))

        def from_server(message):
            if hold["on"] and '"type": "view"' in message:  # views held back; heartbeats still answered
                hold["queued"].append(message)
            else:
                ws.send(message)

        server.on_message(from_server)
        hold["ws"] = ws

    page.route_web_socket("**/ws?*", route)
    page.goto(s.url)
    page.get_by_text("Waiting for the robot to start").first.wait_for()
    s.start()  # the page is there before the 2 s of question 1 start counting
    page.get_by_text("What colour is the item?").first.wait_for()
    hold["on"] = True  # the page hears nothing more: it still shows question 1 when it lapses
    # (waiting inside Playwright, whose sync API forwards the routed messages, heartbeats
    # included, only while it is called: a plain sleep would let the page's link time out)
    for _ in range(200):
        if s.tablet.timeouts >= 1:  # the next question may be open already
            break
        page.wait_for_timeout(50)
    assert s.tablet.timeouts >= 1, "question 1 did not lapse"
    page.get_by_role("button", name="Green").tap()
    # the server's reply is not a view, so it is not held back: the page says so while it still
    # shows question 1 (released first, the views held back would bring the next question, which
    # clears the notice, before the reply could be seen)
    page.get_by_text("That question had already closed. Nothing was changed.").first.wait_for()
    hold["on"] = False  # the views held back reach the page
    for message in hold["queued"]:
        hold["ws"].send(message)
    wait_for(lambda: len(s.events("answer")) >= 1, what="the lapse in the log")
    first = s.events("answer")[0]
    assert first["answered"] is False and first["reason"].startswith("timeout")
    assert all(a.get("value") != "green" for a in s.events("answer") if a["query_id"] == 1)


def test_the_countdown_shows_only_when_a_question_can_lapse(served, chromium):
    waits = served({"on_timeout": "wait"}).start()
    page = tablet_page(chromium, waits.url, "phone", shows="What colour is the item?")
    assert not page.locator("#q-countdown").is_visible()
    proceeds = served({"on_timeout": "proceed", "timeout_s": 30}).start()
    page = tablet_page(chromium, proceeds.url, "phone", shows="What colour is the item?")
    first = page.locator("#q-countdown").inner_text()
    page.wait_for_timeout(2200)
    second = page.locator("#q-countdown").inner_text()
    left = [int(t.split(": ")[1].split(" s")[0]) for t in (first, second)]
    assert 15 <= left[1] < left[0] <= 30  # counting down from 30 s (the page may open a few seconds in)


# ---------------------------------------------------------------- Stop and Continue


def test_stop_on_the_tablet_holds_the_run_until_continue(served, chromium):
    s = served({}, task={"steps": 4}).start()
    page = tablet_page(chromium, s.url, "phone", shows="What colour is the item?")
    page.get_by_role("button", name="Stop the robot").tap()
    page.get_by_role("heading", name="Stopped").wait_for()
    assert page.get_by_text("Stopped by you. The robot will not move until you press Continue.").first.is_visible()
    assert page.get_by_role("button", name="Continue").is_disabled()  # for a second: no double tap through
    wait_for(lambda: s.session.control.stopped_by == "tablet", what="the stop")
    s.tablet.submit(9, 1, "green")  # even an answer from elsewhere cannot move the robot
    page.wait_for_timeout(1100)
    assert s.events("motion") == [] and s.thread.is_alive()
    page.get_by_role("button", name="Continue").tap()
    page.get_by_role("heading", name="Stopped").wait_for(state="hidden")
    page.get_by_role("button", name="Green").tap()
    wait_for(lambda: s.events("motion"), what="the first motion after Continue")
    stop, cont = s.events("stop")[0], s.events("continue")[0]
    assert stop["source"] == cont["source"] == "tablet" and cont["held_s"] >= 1.0


def test_stop_on_the_tablet_shows_on_the_monitor_and_continue_there_resumes(tmp_path, chromium):
    from empc_core.viz.app import UiApp

    log = tmp_path / "run.jsonl"
    with picture_domain():
        session = picture_session(log, responder={"name": "simulated_user"}, task={"steps": 300})
    app = UiApp(session, host="127.0.0.1", port=0, speed=5.0).start()
    try:
        tablet = tablet_page(chromium, app.tablet_local_url, "tablet", shows="How involved?")
        monitor = open_view(chromium, app.monitor_url, "Last decision")
        tablet.get_by_role("button", name="Stop the robot").tap()
        monitor.get_by_text("stopped by the tablet").first.wait_for()
        wait_for(lambda: any(e["event"] == "stop" for e in read_log(log)), what="the stop in the log")
        held_at = app.monitor.state.t
        frozen = app.monitor._frozen
        assert frozen is not None  # the arm's playback froze at once
        monitor.get_by_role("button", name="Continue").click()
        tablet.get_by_role("button", name="Stop the robot").wait_for()
        wait_for(lambda: app.monitor.state.t > held_at, what="the run to go on")
        events = read_log(log)
        cont = next(e for e in events if e["event"] == "continue")
        assert cont["source"] == "monitor"
        assert app.tablet.connections == 1
        monitor.get_by_text("Tablet: 1 connected").first.wait_for()
    finally:
        app.close()
        for observer in session.observers:
            observer.close()


# ---------------------------------------------------------------- reload, a second tablet, the end, the engagement choice


def test_reload_and_a_second_tablet_see_the_open_question_and_one_answer_counts(served, chromium):
    s = served({"lock_ms": 0}).start()
    first = tablet_page(chromium, s.url, "phone", shows="What colour is the item?")
    second = tablet_page(chromium, s.url, "tablet", shows="What colour is the item?")
    first.reload()
    first.get_by_text("What colour is the item?").first.wait_for()
    second.get_by_role("button", name="Green").tap()
    for page in (first, second):  # the next question, with no receipt of the last one over it
        page.get_by_text("Where should I poke it").first.wait_for()
        page.wait_for_timeout(200)
        assert page.locator("#notice").inner_text() == ""
    answers = s.events("answer")
    assert len(answers) == 1 and answers[0]["value"] == "green"


def test_the_engagement_choice_on_the_tablet_wins_over_the_schedule(served, chromium):
    s = served({"lock_ms": 0}, user={"g_des_schedule": [{"step": 3, "g_des": 0.9}]}, task={"steps": 4}).start()
    page = tablet_page(chromium, s.url, "tablet", shows="What colour is the item?")
    choose_involvement(page, "Not at all")
    assert page.get_by_role("button", name="Change how involved you are. Now: As much as I can").is_visible()
    page.get_by_role("button", name="Green").tap()
    page.get_by_text("Where should I poke it").first.wait_for()  # forced: asked even at g_des 0
    box = page.locator("#q-picture").bounding_box()
    page.touchscreen.tap(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.get_by_role("button", name="Send my drawing").tap()
    page.get_by_role("heading", name="All done. Thank you!").wait_for(timeout=20_000)
    skipped = s.events("g_des_schedule_skipped")
    assert [(e["t"], e["g_des"], e["kept"]) for e in skipped] == [(3, 0.9, 0.0)]
    assert [e["g_des"] for e in s.events("step_end")] == [0.9, 0.0, 0.0, 0.0]
    assert not page.locator("#involve").is_visible() and not page.locator("#involve-open").is_visible()
