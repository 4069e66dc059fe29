"""The monitor and the tablet in a real headless browser (Chromium through Playwright).

A session of a small picture domain runs with the tablet responder and the monitor on free
ports; the browser answers a multiple-choice and a drawing query, moves the desired-engagement
slider, and the JSON Lines log must show the answers (source "tablet") and the new ``g_des``
at the next decision.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))  # ui_harness, beside this file

from ui_harness import (  # noqa: E402
    browser,
    canvas_point,
    chromium_available,
    free_port,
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
pytestmark = pytest.mark.skipif(
    not chromium_available(),
    reason="needs Debian's chromium at /usr/bin/chromium (apt-get install -y chromium)",
)

from empc_core.viz.app import UiApp  # noqa: E402
from empc_core.viz.monitor import MonitorOptions  # noqa: E402


@pytest.fixture
def ui(tmp_path):
    """A picture-domain session served by the monitor and the tablet; yields (app, log path)."""
    log = tmp_path / "run.jsonl"
    with picture_domain():
        session = picture_session(log)
        app = UiApp(session, host="127.0.0.1", port=0).start()
        try:
            yield app, log
        finally:
            app.close()
            for observer in session.observers:
                observer.close()


def test_answers_and_desired_engagement_reach_the_session(ui):
    app, log = ui
    requests: list[str] = []
    with browser() as chromium:
        monitor = open_view(chromium, app.monitor_url, "Step 1 / 4", requests=requests)
        tablet = open_view(chromium, app.tablet_url, "What colour is the item?", requests=requests)

        # The monitor follows the run: the step counter and the chart's data grow.
        samples = len(app.monitor.state.curves)
        tablet.get_by_role("button", name="green").click()  # step 1 shows a green item
        tablet.get_by_text("Answer received for “What colour is the item?”: green").first.wait_for()
        tablet.get_by_text("Where should I poke it, and at what angle?").first.wait_for()
        monitor.get_by_text("Step 2 / 4").first.wait_for()
        wait_for(lambda: len(app.monitor.state.curves) > samples, what="the chart to grow")
        monitor.get_by_text("forced").first.wait_for()

        # Drawing: a click at the centre of the view lands at the image centre.
        submit = tablet.get_by_role("button", name="Submit")
        assert submit.is_disabled()
        tablet.mouse.click(*canvas_point(tablet, 0.5, 0.5))
        tablet.get_by_text("1 of 1 point placed").first.wait_for()
        set_slider(tablet, "Angle [deg]", 30)
        set_slider(tablet, "Desired engagement", 0)
        tablet.get_by_text("applies at the next decision").first.wait_for()
        wait_for(lambda: submit.is_enabled(), what="Submit to be enabled")
        submit.click()
        tablet.get_by_text("1 point, angle 30°").first.wait_for()
        monitor.get_by_text("finished").first.wait_for(timeout=20_000)
    assert app.join(timeout=10) is not None
    served = (app.monitor_url, app.tablet_url, app.monitor_url.replace("http", "ws"),
              app.tablet_url.replace("http", "ws"))
    assert requests and all(url.startswith(served + ("data:", "blob:")) for url in requests), requests

    events = read_log(log)
    answers = [e for e in events if e["event"] == "answer"]
    assert [a["query"] for a in answers] == ["color_mcq", "draw_point"]
    assert all(a["answered"] and a["source"] == "tablet" for a in answers)
    assert answers[0]["value"] == "green" and answers[0]["correct"] is True
    image, _, _ = picture(2)
    (x, y), = answers[1]["value"]["points"]
    assert abs(x - image.shape[1] / 2) < 4 and abs(y - image.shape[0] / 2) < 4
    assert answers[1]["value"]["angle"] == pytest.approx(math.radians(30))
    change = next(e for e in events if e["event"] == "g_des_change")
    assert change["source"] == "user" and change["g_des"] == 0.0 and change["t"] == 3
    decisions = {e["t"]: e for e in events if e["event"] == "decision"}
    assert decisions[2]["g_des"] == 0.9 and decisions[3]["g_des"] == 0.0
    assert decisions[3]["query"] is None  # nothing to gain from asking at g_des = 0


def test_clicks_map_to_image_pixels(ui):
    """Off-centre clicks land right and below the centre in image pixels; Clear empties."""
    app, _ = ui
    with browser() as chromium:
        tablet = open_view(chromium, app.tablet_url, "What colour is the item?")
        tablet.get_by_role("button", name="green").click()
        tablet.get_by_text("Where should I poke it").first.wait_for()
        tablet.mouse.click(*canvas_point(tablet, 0.7, 0.7))
        tablet.get_by_text("1 of 1 point placed").first.wait_for()
        view = next(iter(app.tablet._views.values()))
        (x, y), = view.points
        assert x > 160 + 20 and y > 120 + 20
        tablet.get_by_role("button", name="Clear").click()
        tablet.get_by_text("0 of 1 point placed").first.wait_for()
        assert view.points == []


def test_reload_and_second_tablet_see_the_pending_query(ui):
    app, log = ui
    with browser() as chromium:
        first = open_view(chromium, app.tablet_url, "What colour is the item?")
        second = open_view(chromium, app.tablet_url, "What colour is the item?")
        first.reload()
        first.get_by_text("What colour is the item?").first.wait_for()
        set_slider(first, "Desired engagement", 0)  # no questions after the forced drawing one
        second.get_by_text("applies at the next decision").first.wait_for()
        second.get_by_role("button", name="green").click()
        second.get_by_text("Answer received").first.wait_for()
        first.get_by_text("Where should I poke it").first.wait_for()
        # A late answer to the question already answered is refused as answered.
        assert app.tablet.submit(0, app.tablet.last.serial - 1, "red") == "answered"
        # Both tablets show the drawing query; the first to submit wins.
        second.get_by_text("Where should I poke it").first.wait_for()
        first.mouse.click(*canvas_point(first, 0.5, 0.5))
        first.get_by_text("1 of 1 point placed").first.wait_for()
        first.get_by_role("button", name="Submit").click()
        first.get_by_text("Answer received").first.wait_for()
        second.get_by_text("Another tablet answered “Where should I poke it").first.wait_for()
    assert app.join(timeout=10) is not None
    answers = [e for e in read_log(log) if e["event"] == "answer"]
    assert len(answers) == 2 and all(a["source"] == "tablet" for a in answers)


def test_pause_holds_the_run_and_resume_releases_it(tmp_path):
    log = tmp_path / "run.jsonl"
    with picture_domain():
        session = picture_session(log, responder={"name": "simulated_user"}, task={"steps": 40})
        port = free_port()
        app = UiApp(session, host="127.0.0.1", port=port, speed=20.0)
        app.monitor.start(app.host, port)
        try:
            assert app.monitor.server.get_port() == port  # the port asked for, read back
            with browser() as chromium:
                monitor = open_view(chromium, app.monitor_url, "Waiting for the session")
                monitor.get_by_role("button", name="Pause").click()
                wait_for(lambda: app.monitor.pacer.paused, what="the pause to arrive")
                app.start()
                monitor.get_by_text("paused").first.wait_for()
                time.sleep(0.5)
                assert app.monitor.state.t == 1 and app.running  # held at the first decision
                monitor.get_by_role("button", name="Resume").click()
                monitor.get_by_text("finished").first.wait_for(timeout=20_000)
            assert app.join(timeout=10) is not None
        finally:
            app.close()
            for observer in session.observers:
                observer.close()
    assert sum(e["event"] == "step_end" for e in read_log(log)) == 40


def test_replay_slider_shows_the_session_at_each_step(tmp_path):
    from empc_core.viz.replay import ReplayMonitor, read_sessions

    log = tmp_path / "run.jsonl"
    with picture_domain():
        session = picture_session(log, responder={"name": "simulated_user"})
        session.run()
        for observer in session.observers:
            observer.close()
    (events,) = read_sessions(log)
    monitor = ReplayMonitor(events, MonitorOptions(port=0))
    monitor.start()
    try:
        with browser() as chromium:
            page = open_view(chromium, monitor.url, "Step 4 / 4")
            page.get_by_text("finished").first.wait_for()
            set_slider(page, "Replay up to step", 2)
            page.get_by_text("Step 2 / 4").first.wait_for()
            page.get_by_text("replay").first.wait_for()
            wait_for(lambda: monitor.state.t == 2 and not monitor.state.finished, what="step 2 drawn")
            assert len(monitor.state.curves) == 4  # two decisions and two step ends
            set_slider(page, "Replay up to step", 0)
            page.get_by_text("No decision yet.").first.wait_for()
    finally:
        monitor.close()
