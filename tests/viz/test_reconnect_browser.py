"""Coming back to the tablet, as a participant meets it (Debian's chromium through Playwright,
touch emulation, 390x844 and 1024x768, every request to 127.0.0.1): a reload, a page hidden and
shown again (a locked screen: the visibility API) and a link that freezes for two seconds (a
proxy on 127.0.0.1 that stops forwarding), each in the middle of a drawing with one point
placed. The same question comes back with the point, the robot stays held until the person
answers and presses Go on, the answer lands once, and the log shows the drop and its length.
And a drawing sent just as the browser goes offline: the page sends it again by itself once the
link is back, and it lands once.

With ``EMPC_TABLET_SHOTS=docs/tablet`` the screens are saved there (``<device>_reconnect.png``,
``<device>_go_on.png``, ``<device>_start.png``, ``<device>_turn.png``); else in the test's
temporary folder."""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))  # ui_harness, beside this file

from ui_harness import (  # noqa: E402
    LAYOUT_CHECK,
    StallingProxy,
    axe_violations,
    browser_mark,
    enabled,
    safety_runs,
    tablet_page,
    wait_for,
)

pytestmark = [browser_mark(), pytest.mark.browser, pytest.mark.realtime, pytest.mark.slow]

from empc_core.safety import RECONNECTED_REASON  # noqa: E402

LOCK_MS = 300


@pytest.fixture
def runs(tmp_path):
    yield from safety_runs(tmp_path)


@pytest.fixture
def shots(tmp_path) -> Path:
    folder = Path(os.environ.get("EMPC_TABLET_SHOTS") or tmp_path / "shots")
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def drawing_run(runs, link_timeout_s: float = 1.5):
    """Three ``poke`` steps: each forced to ask for the drawing (a point and an angle)."""
    return runs(steps=3, start=False, tablet={"lock_ms": LOCK_MS, "link_timeout_s": link_timeout_s},
                domain={"name": "picture", "options": {"plan": ["poke"]}})


def draft(page) -> dict | None:
    """The drawing the page keeps on the device (localStorage), of the question on screen."""
    text = page.evaluate("""() => { for (let i = 0; i < localStorage.length; i++) {
        const k = localStorage.key(i); if (k.startsWith('empc-draft:')) return localStorage.getItem(k); }
        return null; }""")
    return None if text is None else json.loads(text)


def hide(page, hidden: bool) -> None:
    """The page hidden (a locked screen, another app in front) or shown again, as the browser
    tells a page: ``document.hidden`` and a ``visibilitychange`` event."""
    page.evaluate("""(hidden) => {
        Object.defineProperty(document, 'hidden', {configurable: true, get: () => hidden});
        Object.defineProperty(document, 'visibilityState', {configurable: true,
                                                            get: () => hidden ? 'hidden' : 'visible'});
        document.dispatchEvent(new Event('visibilitychange'));
    }""", hidden)


def start(page, shots: Path, device: str, axe: bool = True) -> None:
    page.get_by_role("heading", name="Ready when you are").wait_for()
    text = page.locator("#stopped").inner_text()
    bar = page.locator("#stop")
    # the Start screen and its Stop bar agree: nothing moves yet, and what Stop does once started
    assert "Nothing will move until you press Start" in text and "Stop button" in text
    assert bar.inner_text() == "Not started" and bar.is_disabled()
    assert "You can press Stop at any time" not in text
    page.wait_for_timeout(1100)  # Start takes no tap for its first second
    if axe:
        page.screenshot(path=str(shots / f"{device}_start.png"))
        assert axe_violations(page) == []
    page.get_by_role("button", name="Start", exact=True).tap()


def place_point(page) -> None:
    page.get_by_text("Question 1").first.wait_for()
    page.wait_for_timeout(LOCK_MS + 200)
    pad = page.locator("#q-pad")
    box = pad.bounding_box()
    page.touchscreen.tap(box["x"] + box["width"] * 0.4, box["y"] + box["height"] * 0.6)
    page.get_by_text("Point placed. Tap again to move it.").first.wait_for()


def a_point_placed(runs, chromium, shots: Path, device: str, link_timeout_s: float = 1.5):
    """A drawing run started on a ``device`` page, the first question's point placed: (run,
    page, the drawing the page keeps)."""
    run = drawing_run(runs, link_timeout_s=link_timeout_s)
    page = tablet_page(chromium, run.tablet.local_url, device)
    wait_for(lambda: run.tablet.connections == 1, what="the page to connect")
    run.thread.start()
    start(page, shots, device, axe=False)
    place_point(page)
    kept = draft(page)
    assert kept is not None and len(kept["marks"]) == 1
    return run, page, kept


@pytest.mark.parametrize("how", ["reload", "hidden", "freeze"])
@pytest.mark.parametrize("device", ["phone", "tablet"])
def test_the_person_finds_their_question_again_and_the_robot_waits_for_their_go_on(runs, chromium, shots,
                                                                                   device, how):
    # axe busies the page for a second or more (no heartbeat then): it runs only where a
    # silent link does not matter, the reload (a closed connection), with a longer link timeout
    shoot = how == "reload"
    run = drawing_run(runs, link_timeout_s=5.0 if shoot else 1.5)
    proxy = StallingProxy(run.tablet.server.port) if how == "freeze" else None
    try:
        url = proxy.url(run.tablet.local_url) if proxy else run.tablet.local_url
        page = tablet_page(chromium, url, device)
        wait_for(lambda: run.tablet.connections == 1, what="the page to connect")
        run.thread.start()
        start(page, shots, device, axe=shoot)
        place_point(page)
        kept = draft(page)
        assert kept is not None and len(kept["marks"]) == 1
        # the turn buttons say what they do in words a person sees
        turns = page.locator("#q-controls .turn")
        assert [" ".join(t.inner_text().split()) for t in turns.all()] == ["Turn left ⟲ 15°", "Turn right ⟳ 15°"]
        assert page.evaluate(LAYOUT_CHECK)["problems"] == []
        if shoot:  # the person's own turn-button screen, the first time round
            page.screenshot(path=str(shots / f"{device}_turn.png"))
            assert axe_violations(page) == []
        before = len(run.events("motion"))
        assert before == 0 and run.events("answer") == []
        began = time.time()
        if how == "reload":
            page.reload()
        elif how == "hidden":
            hide(page, True)
            wait_for(lambda: run.session.control.stopped_by == "watchdog", timeout=3, what="the hold")
            time.sleep(1.0)
            hide(page, False)
        else:
            proxy.stall()  # nothing arrives either way, nothing closes
            time.sleep(2.0)
            proxy.restore()
        # the same question, at once, with the point and one line saying what happened
        page.get_by_text("The connection dropped for ").first.wait_for(timeout=8000)
        back = page.locator("#notice").inner_text()
        assert back.startswith("The connection dropped for ") and back.endswith("\u00a0s; the robot waited.")
        assert page.locator("#q-title").inner_text().startswith("Question 1")
        page.get_by_text("Point placed. Tap again to move it.").first.wait_for()
        assert draft(page) == kept
        assert not page.locator("#stopped").is_visible() and not page.locator("#lost").is_visible()
        control = run.session.control
        assert control.stopped_by == "watchdog" and control.reason == RECONNECTED_REASON
        assert page.evaluate(LAYOUT_CHECK)["problems"] == []
        page.wait_for_timeout(LOCK_MS + 100)
        if shoot:
            page.screenshot(path=str(shots / f"{device}_reconnect.png"))
            assert axe_violations(page) == []
        # the person answers: it lands once; the robot still waits
        page.get_by_role("button", name="Send my drawing").tap()
        page.get_by_role("heading", name="Thank you. Your answer is in").wait_for()
        assert page.get_by_role("button", name="Go on").is_visible()
        assert "It moves again when you press Go on" in page.locator("#stopped").inner_text()
        assert page.locator("#status").inner_text() == "The robot is waiting for you"
        assert page.locator("#stop").inner_text() == "Waiting"
        if shoot:
            page.wait_for_timeout(1100)
            page.screenshot(path=str(shots / f"{device}_go_on.png"))
            assert axe_violations(page) == []
        page.wait_for_timeout(1500)  # no timer lets it go on
        assert len(run.events("motion")) == before and control.stopped_by == "watchdog"
        page.get_by_role("button", name="Go on").tap()
        wait_for(lambda: len(run.events("motion")) > before, what="the motion after Go on")
        answers = wait_for(lambda: run.events("answer"), what="the logged answer")
        assert len(answers) == 1 and answers[0]["query_id"] == 1 and answers[0]["answered"]
        assert answers[0]["value"]["points"] == kept["marks"]
        # the log: the hold, the drop and its length, the person's own Go on, in that order
        page.get_by_text("Question 2").first.wait_for()  # (the presses are logged at the next checkpoint)
        events = run.events()
        drops = [e for e in events if e["event"] == "link_drop" and e["at"] >= began - 1.0]
        assert len(drops) == 1, drops
        drop = drops[0]
        assert drop["question"] == 1 and drop["how"] == ("lost" if how == "freeze" else "closed")
        assert began - 1.0 <= drop["at"] <= began + 2.5  # (a lost link: from the last message heard)
        low, high = {"reload": (0.0, 3.0), "hidden": (0.9, 3.0), "freeze": (1.5, 6.0)}[how]
        assert low < drop["duration_s"] < high, drop
        presses = [e for e in events if e["event"] in ("stop", "link_drop", "continue") and e["at"] >= began - 1.0
                   and e.get("reason") != "waiting for the person to press Start on the tablet"]
        presses = presses[next(i for i, e in enumerate(presses) if e["event"] == "stop"):]
        assert [e["event"] for e in presses] == ["stop", "link_drop", "continue"], presses
        assert [presses[0]["source"], presses[2]["source"]] == ["watchdog", "tablet"]
        # the operator's monitor shows each drop and its length (the tablet's record of them)
        assert run.tablet.drops[-1] == {k: drop[k] for k in ("event", "at", "duration_s", "how", "question")}
    finally:
        if proxy is not None:
            proxy.close()


def test_a_tab_closed_and_opened_again_brings_back_the_drawing(runs, chromium, shots):
    # the drawing is kept on the device, not in the tab: a person who closed the tab (or whose
    # browser dropped it) and opens the tablet's address again finds their point where they put it
    run, page, kept = a_point_placed(runs, chromium, shots, "phone", link_timeout_s=5.0)
    context = page.context
    page.close()
    page = context.new_page()
    page.goto(run.tablet.local_url)
    page.get_by_text("The connection dropped for ").first.wait_for(timeout=8000)
    assert page.locator("#q-title").inner_text().startswith("Question 1")
    page.get_by_text("Point placed. Tap again to move it.").first.wait_for()
    assert draft(page) == kept
    page.wait_for_timeout(LOCK_MS + 100)
    page.get_by_role("button", name="Send my drawing").tap()
    page.get_by_role("heading", name="Thank you. Your answer is in").wait_for()
    page.get_by_role("button", name="Go on").tap()
    answers = wait_for(lambda: run.events("answer"), what="the logged answer")
    assert len(answers) == 1 and answers[0]["value"]["points"] == kept["marks"]


@pytest.mark.parametrize("device", ["phone", "tablet"])
def test_a_reload_with_nothing_open_says_what_happened_and_what_to_press(runs, chromium, shots, device):
    run = runs(steps=2000, start=False, tablet={"link_timeout_s": 5.0})  # look steps: nothing asked (axe: see above)
    page = tablet_page(chromium, run.tablet.local_url, device)
    wait_for(lambda: run.tablet.connections == 1, what="the page to connect")
    run.thread.start()
    start(page, shots, device)
    wait_for(lambda: len(run.events("motion")) >= 3, what="the run to move")
    page.reload()
    page.get_by_role("heading", name="The connection dropped").wait_for(timeout=5000)
    text = page.locator("#stopped").inner_text()
    assert "so the robot waited. Nothing moved. Press Go on" in text, text
    moved = len(run.events("motion"))
    page.wait_for_timeout(1500)
    assert len(run.events("motion")) <= moved + 1  # at most the motion under way
    moved = len(run.events("motion"))
    assert axe_violations(page) == []
    page.get_by_role("button", name="Go on").tap()
    wait_for(lambda: len(run.events("motion")) > moved, what="the run to go on after Go on")
    assert run.events("continue")[-1]["source"] == "tablet"
    assert len(run.tablet.drops) == 1 and run.tablet.drops[0]["question"] is None


def test_a_drawing_sent_just_as_the_link_drops_is_sent_again_and_lands_once(runs, chromium, shots):
    # the browser goes offline, then the person sends their drawing: the page still thinks the
    # link is up (nothing has been missed yet), so the answer goes into a link that carries
    # nothing; the page finds the link lost, reconnects when the network is back, sees the
    # question still open and sends the same answer again, without a second tap
    run, page, kept = a_point_placed(runs, chromium, shots, "tablet")
    page.context.set_offline(True)
    page.wait_for_timeout(200)
    page.get_by_role("button", name="Send my drawing").tap()
    time.sleep(2.8)
    assert run.events("answer") == [] and run.tablet.current is not None and not run.tablet.current.outcome
    page.context.set_offline(False)
    # back: the question's answer is in, without another tap, and the robot waits for Go on
    page.get_by_role("heading", name="Thank you. Your answer is in").wait_for(timeout=8000)
    assert run.tablet.last.number == 1 and run.tablet.last.outcome == "answered"
    assert run.tablet.last.answer.value["points"] == kept["marks"]
    assert len(run.tablet.drops) == 1 and run.tablet.drops[0]["question"] == 1
    enabled(page.get_by_role("button", name="Go on")).tap()
    page.get_by_text("Question 2").first.wait_for()
    answers = [e for e in run.events("answer") if e["query_id"] == 1]
    assert len(answers) == 1 and answers[0]["answered"] and answers[0]["value"]["points"] == kept["marks"]
