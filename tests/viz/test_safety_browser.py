"""The safety chain in a real browser, as a participant meets it (Debian's chromium through
Playwright, touch emulation): a link that stops forwarding, a page closed mid-run, a run nobody
opened, double taps, taps just after a new question appears, a restart of the server, a timed
question across a Stop. Every request goes to 127.0.0.1 (a proxy there stands in for the Wi-Fi)."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))  # ui_harness, beside this file

from ui_harness import (  # noqa: E402
    LAYOUT_CHECK,
    SafetyRun,
    StallingProxy,
    axe_violations,
    browser_mark,
    enabled,
    safety_runs,
    tablet_page,
    unlocked,
    wait_for,
)

pytestmark = [pytest.mark.browser, browser_mark()]

from empc_core.safety import LINK_LOST_REASON, NO_DEVICE_REASON  # noqa: E402


@pytest.fixture
def runs(tmp_path):
    yield from safety_runs(tmp_path)


def press_start(page) -> None:
    page.get_by_role("heading", name="Ready when you are").wait_for()
    enabled(page.get_by_role("button", name="Start", exact=True)).tap()  # no tap for its first second


def motions_after(run: SafetyRun, at: float) -> list[dict]:
    """The motions logged after wall-clock time ``at`` (time.time())."""
    return [m for m in run.events("motion") if m["logged_at"] > at]


@pytest.mark.parametrize("device", ["phone", "tablet"])
def test_a_link_that_stops_forwarding_holds_the_run_and_only_the_persons_go_on_resumes(runs, chromium, device):
    run = runs(steps=2000, start=False)
    proxy = StallingProxy(run.tablet.server.port)
    try:
        page = tablet_page(chromium, proxy.url(run.tablet.local_url), device)
        wait_for(lambda: run.tablet.connections == 1, what="the page to connect")
        run.thread.start()
        press_start(page)
        wait_for(lambda: len(run.events("motion")) >= 5, what="the run to move")
        assert page.evaluate(LAYOUT_CHECK)["problems"] == []
        proxy.stall()  # the Wi-Fi goes: nothing arrives either way, nothing closes
        stalled = time.time()
        wait_for(lambda: run.session.control.stopped_by == "watchdog", timeout=3, what="the watchdog's hold")
        assert run.session.control.reason == LINK_LOST_REASON
        stop = wait_for(lambda: [s for s in run.events("stop") if s.get("reason") == LINK_LOST_REASON],
                        what="the logged stop")[0]
        assert stop["source"] == "watchdog" and stop["at"] - stalled <= 3.0
        assert any("the robot is held" in line for line in run.said)  # the operator's terminal
        # the page says it plainly, and shows no Stop that looks active
        page.get_by_role("heading", name="Connection lost").wait_for(timeout=4000)
        assert "The robot has been held" in page.locator("#lost").inner_text()
        assert "call the experimenter" in page.locator("#lost").inner_text()
        stop_button = page.locator("#stop")
        assert stop_button.is_disabled() and "Not connected" in stop_button.inner_text()
        assert axe_violations(page) == []
        # at most the motion under way when the link was lost ends after the hold
        assert len([m for m in motions_after(run, stop["at"] + 0.2)]) == 0
        proxy.restore()  # the Wi-Fi comes back: the page reconnects and re-syncs by itself
        page.get_by_role("heading", name="The connection dropped").wait_for(timeout=5000)
        assert "lost its connection" in page.locator("#stopped").inner_text()
        assert "Press Go on" in page.locator("#stopped").inner_text()
        moved = len(run.events("motion"))
        page.wait_for_timeout(1500)  # no timer lets it go on
        assert len(run.events("motion")) == moved
        page.get_by_role("button", name="Go on", exact=True).tap()
        wait_for(lambda: len(run.events("motion")) > moved, what="the run to go on after Go on")
        assert run.events("continue")[-1]["source"] == "tablet"
    finally:
        proxy.close()


def test_the_page_closed_mid_run_holds_the_run(runs, chromium):
    run = runs(steps=2000)
    page = tablet_page(chromium, run.tablet.local_url, "phone")
    press_start(page)
    wait_for(lambda: len(run.events("motion")) >= 3, what="the run to move")
    page.close()
    wait_for(lambda: run.session.control.stopped_by == "watchdog", timeout=3, what="the hold")
    assert run.session.control.reason == NO_DEVICE_REASON
    stop = wait_for(lambda: [s for s in run.events("stop") if s.get("reason") == NO_DEVICE_REASON and s["t"] > 1],
                    what="the logged stop")[-1]
    time.sleep(1.0)
    assert motions_after(run, stop["at"] + 0.2) == []


def test_a_tablet_run_nobody_opened_does_not_move(runs, chromium):
    run = runs(steps=50)
    time.sleep(6.0)
    assert run.events("motion") == [] and run.events("decision") == []
    page = tablet_page(chromium, run.tablet.local_url, "tablet")
    page.get_by_text("Nothing will move until you press Start.").first.wait_for()
    assert page.evaluate(LAYOUT_CHECK)["problems"] == [] and axe_violations(page) == []
    press_start(page)
    wait_for(lambda: run.events("motion"), what="the first motion after Start")


def test_double_taps_never_change_the_engagement_level(runs, chromium):
    # g_des 0.9: a colour question at every step; each is answered by the first tap of a
    # double tap, whose second tap lands on whatever the screen shows next
    run = runs(steps=12, user={"g_des": 0.9}, tablet={"lock_ms": 1000})
    page = tablet_page(chromium, run.tablet.local_url, "phone")
    press_start(page)
    gaps = [100, 150, 200, 250, 300, 350, 400]
    for number, gap in enumerate(gaps, start=1):
        page.get_by_text(f"Question {number}").first.wait_for()
        unlocked(page)
        box = page.get_by_role("button", name="Green").bounding_box()
        x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
        page.touchscreen.tap(x, y)
        page.wait_for_timeout(gap)
        page.touchscreen.tap(x, y)
    # and on the involvement screen itself: a double tap on a level changes nothing
    wait_for(lambda: run.tablet.current is not None and run.tablet.current.number == len(gaps) + 1, what="next")
    page.locator("#involve-open").tap()
    level = page.get_by_role("button", name="Not at all", exact=True)
    box = level.bounding_box()
    for gap in (100, 250, 400):
        page.touchscreen.tap(box["x"] + 20, box["y"] + box["height"] / 2)
        page.wait_for_timeout(gap)
        page.touchscreen.tap(box["x"] + 20, box["y"] + box["height"] / 2)
    page.wait_for_timeout(300)
    assert run.events("g_des_change") == [] and run.tablet.g_des_requested is None
    answers = run.events("answer")
    assert len(answers) == len(gaps) and all(a["value"] == "green" for a in answers)


def test_taps_up_to_a_second_after_a_new_question_appears_never_answer_it(runs, chromium):
    from empc_core.tablet import TabletOptions

    run = runs(steps=14, user={"g_des": 0.9}, tablet={"lock_ms": TabletOptions().lock_ms})  # the default lock, 1 s
    page = tablet_page(chromium, run.tablet.local_url, "phone")
    press_start(page)
    delays = [0, 100, 250, 400, 550, 700, 850, 950]
    for number, delay in enumerate(delays, start=1):
        # the page itself taps `delay` ms after the question is on screen (no test latency)
        page.evaluate("""([number, delay]) => new Promise((done) => {
          const title = document.getElementById('q-title');
          const tapWhenShown = () => {
            if (!title.textContent.startsWith(`Question ${number}`)) { requestAnimationFrame(tapWhenShown); return; }
            setTimeout(() => {
              const button = [...document.querySelectorAll('#q-controls button')].find((b) => b.textContent === 'Green');
              button.click();
              done();
            }, delay);
          };
          tapWhenShown();
        })""", [number, delay])
        page.wait_for_timeout(300)
        assert len(run.events("answer")) == number - 1, f"a tap {delay} ms after question {number} appeared answered it"
        unlocked(page)
        page.get_by_role("button", name="Red").tap()  # a deliberate answer, after the lock
        wait_for(lambda: len(run.events("answer")) == number, what=f"the answer to question {number}")
    assert [a["value"] for a in run.events("answer")] == ["red"] * len(delays)


def test_a_question_under_a_finger_stays_locked_until_it_lifts(runs, chromium):
    run = runs(steps=3, user={"g_des": 0.9}, tablet={"lock_ms": 500})
    page = tablet_page(chromium, run.tablet.local_url, "phone")
    page.evaluate("() => document.dispatchEvent(new PointerEvent('pointerdown', {pointerId: 7, bubbles: true}))")
    press_start(page)  # the finger stays down while the question appears
    page.get_by_text("Question 1").first.wait_for()
    page.wait_for_timeout(1000)
    page.evaluate("() => [...document.querySelectorAll('#q-controls button')].find((b) => b.textContent === 'Red').click()")
    page.wait_for_timeout(200)
    assert run.events("answer") == []  # twice the lock, but the finger never lifted
    page.evaluate("() => document.dispatchEvent(new PointerEvent('pointerup', {pointerId: 7, bubbles: true}))")
    page.evaluate("() => [...document.querySelectorAll('#q-controls button')].find((b) => b.textContent === 'Red').click()")
    page.wait_for_timeout(200)
    assert run.events("answer") == []  # the lock counts from the lift
    page.wait_for_timeout(500)
    page.get_by_role("button", name="Red").tap()
    wait_for(lambda: run.events("answer"), what="the answer after the lock")


def test_the_open_page_recovers_after_the_server_restarts_with_the_kept_token(tmp_path, chromium):
    from empc_core.tablet import TabletOptions, TabletResponder

    token_file = tmp_path / "P01" / "tablet.token"
    token_file.parent.mkdir()
    first = TabletResponder(TabletOptions(port=0, token_file=str(token_file)))
    first.start()
    port = first.server.port
    page = tablet_page(chromium, first.local_url, "phone", shows="Waiting for the robot to start")
    first.say("Part 3 of 9: please wait")
    page.get_by_text("Part 3 of 9: please wait").first.wait_for()
    first.close()  # the study command stops (killed, or Ctrl-C)
    page.get_by_role("heading", name="Connection lost").wait_for(timeout=4000)
    second = TabletResponder(TabletOptions(port=port, token_file=str(token_file)))  # started again
    try:
        assert second.token == first.token
        second.start()
        restarted = time.monotonic()
        second.say("Part 4 of 9: please wait")
        page.get_by_text("Part 4 of 9: please wait").first.wait_for(timeout=5000)
        assert time.monotonic() - restarted <= 5.0
        assert not page.locator("#lost").is_visible() and page.locator("#stop").inner_text() != "Not connected"
    finally:
        second.close()


def test_a_timed_question_shows_its_time_paused_and_resumes_with_the_time_left(runs, chromium):
    run = runs(steps=3, user={"g_des": 0.9}, tablet={"on_timeout": "proceed", "timeout_s": 6.0})
    page = tablet_page(chromium, run.tablet.local_url, "tablet")
    press_start(page)
    page.get_by_text("Time left to answer").first.wait_for()
    page.wait_for_timeout(2000)
    page.get_by_role("button", name="Stop the robot").tap()
    page.get_by_role("heading", name="Stopped").wait_for()
    page.wait_for_timeout(7000)  # longer than the limit
    question = run.tablet.current
    assert question is not None and question.outcome == "" and 3.3 <= question.left_s <= 4.2, question.left_s
    page.wait_for_timeout(300)
    page.get_by_role("button", name="Continue").tap()
    text = page.locator("#q-countdown")
    text.wait_for()
    seconds = int(text.inner_text().split("Time left to answer: ")[1].split(" s")[0])
    assert 3 <= seconds <= 4, text.inner_text()
    resumed = time.monotonic()
    question.closed.wait(8)
    assert question.outcome == "lapsed" and time.monotonic() - resumed >= 3.0
