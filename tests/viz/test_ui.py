"""The monitor and the tablet in a real headless browser (Chromium through Playwright).

A session of a small picture domain runs with the tablet responder and the monitor on free
ports; the browser answers a multiple-choice and a drawing query on the tablet, chooses the
engagement, stops and continues from the monitor, and the JSON Lines log must show the answers
(source "tablet"), the new ``g_des`` at the next decision, and the stop.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))  # ui_harness, beside this file

from ui_harness import (  # noqa: E402
    DEVICES,
    browser,
    unlocked,
    chromium_available,
    free_port,
    logged_run,
    open_view,
    picture,
    picture_domain,
    picture_session,
    read_log,
    set_slider,
    wait_for,
)

pytest.importorskip("viser")
pytest.importorskip("playwright")
pytestmark = [pytest.mark.browser, pytest.mark.skipif(
    not chromium_available(),
    reason="needs Debian's chromium at /usr/bin/chromium (apt-get install -y chromium)",
)]

from empc_core.viz.app import UiApp  # noqa: E402
from empc_core.viz.monitor import MonitorOptions  # noqa: E402


@pytest.fixture
def ui(tmp_path):
    """A picture-domain session served by the monitor and the tablet; yields (app, log path)."""
    log = tmp_path / "run.jsonl"
    with picture_domain():
        # a short input lock: these tests are not about it (tests/viz/test_tablet_browser.py is)
        session = picture_session(log, responder={"name": "tablet", "options": {"port": 0, "lock_ms": 50,
                                                                                   "link_timeout_s": 10.0}})
        app = UiApp(session, host="127.0.0.1", port=0).start()
        try:
            yield app, log
        finally:
            app.close()
            for observer in session.observers:
                observer.close()


def test_a_run_answered_on_the_tablet_with_the_monitor_following(ui):
    app, log = ui
    requests: list[str] = []
    with browser() as chromium:
        monitor = open_view(chromium, app.monitor_url, "Last decision", requests=requests)
        context = chromium.new_context(**DEVICES["tablet"])
        tablet = context.new_page()
        tablet.on("request", lambda request: requests.append(request.url))
        tablet.goto(app.tablet_local_url)
        tablet.get_by_text("What colour is the item?").first.wait_for()
        monitor.get_by_text("Tablet: 1 connected").first.wait_for()
        monitor.get_by_text("waiting for the answer").first.wait_for()

        # The monitor follows the run: the step counter and the chart's data grow.
        samples = len(app.monitor.state.curves)
        unlocked(tablet)
        tablet.get_by_role("button", name="Green").tap()  # step 1 shows a green item
        tablet.get_by_text("Where should I poke it, and at what angle?").first.wait_for()
        assert "Answer received" not in tablet.locator("#notice").inner_text()  # no receipt over a new question
        monitor.get_by_text("Step 2 / 4").first.wait_for()
        wait_for(lambda: len(app.monitor.state.curves) > samples, what="the chart to grow")
        monitor.get_by_text("forced").first.wait_for()
        monitor.get_by_text("question 1 (color_mcq): green").first.wait_for()

        # Drawing: a tap at the centre of the picture lands at the image centre; two turns left
        # make the angle 30°; "Not at all" sets g_des 0 from the next decision.
        send = tablet.get_by_role("button", name="Send my drawing")
        unlocked(tablet)
        assert send.is_disabled()
        box = tablet.locator("#q-picture").bounding_box()
        tablet.touchscreen.tap(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
        tablet.get_by_text("Point placed. Tap again to move it.").first.wait_for()
        for _ in range(2):
            tablet.get_by_role("button", name="Turn left by 15 degrees").tap()
        tablet.get_by_text("Now: 30°, near up and to the right.").first.wait_for()
        # the involvement screen opens over the drawing and goes back to it, marks kept
        tablet.locator("#involve-open").tap()
        tablet.get_by_role("button", name="Not at all", exact=True).tap()
        tablet.get_by_role("button", name="Use “Not at all”").tap()
        tablet.get_by_text("✓ Changed to “Not at all”").first.wait_for()
        # the drawing's inputs lock again when it comes back, for lock_ms from when it is shown
        tablet.locator("#question:not(.locked)").wait_for(timeout=5000)
        send.tap()
        # what the log says, not the page's "✓ Answer received" line: the run's last steps ask
        # nothing, so the page may already have gone on to "All done" when it is looked at
        wait_for(lambda: [e["query"] for e in read_log(log) if e["event"] == "answer"] == ["color_mcq", "draw_point"],
                 what="the drawing's answer in the log")
        monitor.get_by_text("finished").first.wait_for(timeout=20_000)
        monitor.get_by_text("question 2 (draw_point): 1 point, angle 30°").first.wait_for()
    assert app.join(timeout=10) is not None
    tablet_base = app.tablet_local_url.split("?")[0]
    served = (app.monitor_url, tablet_base, app.monitor_url.replace("http", "ws"), tablet_base.replace("http", "ws"))
    assert requests and all(url.startswith(served + ("data:", "blob:")) for url in requests), requests

    events = read_log(log)
    answers = [e for e in events if e["event"] == "answer"]
    assert [a["query"] for a in answers] == ["color_mcq", "draw_point"]
    assert [a["query_id"] for a in answers] == [1, 2]
    assert all(a["answered"] and a["source"] == "tablet" for a in answers)
    assert answers[0]["value"] == "green" and answers[0]["correct"] is True
    image, _, _ = picture(2)
    (x, y), = answers[1]["value"]["points"]
    assert abs(x - image.shape[1] / 2) < 3 and abs(y - image.shape[0] / 2) < 3
    assert answers[1]["value"]["angle"] == pytest.approx(math.radians(30))
    change = next(e for e in events if e["event"] == "g_des_change")
    assert change["source"] == "user" and change["g_des"] == 0.0 and change["t"] == 3
    decisions = {e["t"]: e for e in events if e["event"] == "decision"}
    assert decisions[2]["g_des"] == 0.9 and decisions[3]["g_des"] == 0.0
    assert decisions[3]["query"] is None  # nothing to gain from asking at g_des = 0


def test_taps_off_centre_map_to_image_pixels_and_undo_removes_the_last(ui):
    """Taps right of and below the centre land right of and below the centre in image pixels."""
    app, log = ui
    with browser() as chromium:
        context = chromium.new_context(**DEVICES["phone"])
        tablet = context.new_page()
        tablet.goto(app.tablet_local_url)
        tablet.get_by_text("What colour is the item?").first.wait_for()
        unlocked(tablet)
        tablet.get_by_role("button", name="Green").tap()
        tablet.get_by_text("Where should I poke it").first.wait_for()
        unlocked(tablet)
        box = tablet.locator("#q-picture").bounding_box()
        tablet.touchscreen.tap(box["x"] + 0.75 * box["width"], box["y"] + 0.75 * box["height"])
        tablet.get_by_text("Point placed. Tap again to move it.").first.wait_for()
        tablet.get_by_role("button", name="Undo").tap()
        tablet.get_by_text("Tap the picture to place the point.").first.wait_for()
        tablet.evaluate("() => window.scrollTo(0, 0)")  # back up to the picture, as a person would
        box = tablet.locator("#q-picture").bounding_box()
        tablet.touchscreen.tap(box["x"] + 0.25 * box["width"], box["y"] + 0.75 * box["height"])
        tablet.get_by_role("button", name="Send my drawing").tap()
        wait_for(lambda: len([e for e in read_log(log) if e["event"] == "answer"]) == 2, what="the drawing")
    (x, y), = [e for e in read_log(log) if e["event"] == "answer"][1]["value"]["points"]
    assert x == pytest.approx(0.25 * 320, abs=3) and y == pytest.approx(0.75 * 240, abs=3)


def test_stop_on_the_monitor_holds_the_run_and_continue_releases_it(tmp_path):
    log = tmp_path / "run.jsonl"
    with picture_domain():
        session = picture_session(log, responder={"name": "simulated_user"}, task={"steps": 40})
        port = free_port()
        app = UiApp(session, host="127.0.0.1", port=port, speed=20.0)
        app.monitor.start(None, port)
        try:
            assert app.monitor.server.get_port() == port  # the port asked for, read back
            with browser() as chromium:
                monitor = open_view(chromium, app.monitor_url, "Waiting for the session")
                monitor.get_by_role("button", name="Stop").click()
                wait_for(lambda: session.control.stopped_by == "monitor", what="the stop to arrive")
                app.start()
                monitor.get_by_text("stopped by the monitor").first.wait_for()
                wait_for(lambda: any(e["event"] == "stop" for e in read_log(log)), what="the stop in the log")
                kinds = [e["event"] for e in read_log(log)]
                assert kinds == ["session_start", "stop"] and app.running  # held before the first decision
                monitor.get_by_role("button", name="Continue").click()
                monitor.get_by_text("finished").first.wait_for(timeout=20_000)
            assert app.join(timeout=10) is not None
        finally:
            app.close()
            for observer in session.observers:
                observer.close()
    events = read_log(log)
    assert sum(e["event"] == "step_end" for e in events) == 40
    assert [(e["event"], e["source"]) for e in events if e["event"] in ("stop", "continue")] == [
        ("stop", "monitor"), ("continue", "monitor")]


def test_replay_slider_shows_the_session_at_each_step(tmp_path):
    from empc_core.viz.replay import ReplayMonitor, read_sessions

    log = tmp_path / "run.jsonl"
    logged_run(log)
    (events,) = read_sessions(log)
    monitor = ReplayMonitor(events, MonitorOptions(port=0))
    monitor.start()
    try:
        with browser() as chromium:
            page = open_view(chromium, monitor.url, "Step 4 / 4")
            page.get_by_text("finished").first.wait_for()
            assert monitor._arm is not None and monitor._arm.chain.dof == 7  # the log names the robot
            last = [e for e in events if e["event"] == "answer"][-1]
            page.get_by_text(f"query {last['query_id']} (").first.wait_for()
            drawn = [a for q, a in monitor.state.answered if isinstance(a.get("value"), dict)]
            assert drawn and monitor.state.answered[-1][0]["image_size"] == [320, 240]
            set_slider(page, "Replay up to step", 2)
            page.get_by_text("Step 2 / 4").first.wait_for()
            page.get_by_text("replay").first.wait_for()
            wait_for(lambda: monitor.state.t == 2 and not monitor.state.finished, what="step 2 drawn")
            assert len(monitor.state.curves) == 4  # two decisions and two step ends
            set_slider(page, "Replay up to step", 0)
            page.get_by_text("No decision yet.").first.wait_for()
    finally:
        monitor.close()
