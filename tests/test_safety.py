"""The safety watchdog (empc_core.safety) with the tablet's real server, driven by plain
WebSocket clients on 127.0.0.1: nothing moves before a tablet is connected and Start is
pressed, a closed or silent link holds the run, only a deliberate Continue resumes it."""

from __future__ import annotations

import os
import stat
import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "viz"))  # ui_harness

from ui_harness import HeartbeatClient as Page  # noqa: E402
from ui_harness import safety_runs, wait_for  # noqa: E402

pytest.importorskip("starlette")
pytest.importorskip("websockets")

from empc_core.errors import ConfigError  # noqa: E402
from empc_core.run_control import RunControl  # noqa: E402
from empc_core.safety import LINK_LOST_REASON, NO_DEVICE_REASON, START_REASON  # noqa: E402
from empc_core.tablet import TabletOptions, TabletResponder  # noqa: E402
from empc_core.tablet.access import load_or_make_token  # noqa: E402


@pytest.fixture
def runs(tmp_path):
    yield from safety_runs(tmp_path)


@pytest.mark.realtime
def test_nothing_moves_before_a_tablet_connects_and_start_is_pressed(runs):
    run = runs()
    time.sleep(1.5)  # nobody opened the tablet
    assert run.events("motion") == [] and run.events("decision") == []
    stop = run.events("stop")
    assert [(s["source"], s["reason"], s["before"], s["t"]) for s in stop] == [("watchdog", NO_DEVICE_REASON,
                                                                               "decision", 1)]
    assert run.session.control.resume("monitor") is False  # the operator cannot start it without a tablet
    assert "no tablet is connected" in run.session.control.refused
    page = Page(run.tablet)
    wait_for(lambda: page.view and page.view["phase"] == "stopped" and page.view["start"],
             what="the page to ask for Start")
    time.sleep(0.5)
    assert run.events("motion") == []  # a tablet connecting is not Start
    assert page.view["stopped_by"] == "watchdog" and page.view["watchdog"] is True
    assert page.view["stop_reason"] == START_REASON
    page.send({"type": "continue"})
    wait_for(lambda: run.events("motion"), what="the first motion after Start")
    assert run.events("continue")[0]["source"] == "tablet"
    page.close()


def test_a_tablet_already_open_holds_the_run_for_start(runs):
    run = runs(start=False)
    page = Page(run.tablet)  # open before the run starts
    wait_for(lambda: run.tablet.connections == 1, what="the page to connect")
    run.thread.start()
    wait_for(lambda: page.view and page.view["phase"] == "stopped" and page.view["start"], timeout=5,
             what="the start screen")
    assert page.view["stop_reason"] == START_REASON
    time.sleep(0.5)
    assert run.events("motion") == []
    page.send({"type": "continue"})
    wait_for(lambda: len(run.events("motion")) >= 3, what="the run to go")
    page.close()


@pytest.mark.realtime
def test_a_silent_link_holds_the_run_within_the_timeout_and_only_continue_resumes(runs):
    run = runs(steps=400, tablet={"link_timeout_s": 1.0, "heartbeat_s": 0.2})
    page = Page(run.tablet)
    wait_for(lambda: page.view and page.view["phase"] == "stopped", what="the start screen")
    page.send({"type": "continue"})
    wait_for(lambda: len(run.events("motion")) >= 3, what="the run to go")
    page.alive.clear()  # the link falls silent without closing
    went = time.monotonic()
    wait_for(lambda: run.session.control.stopped_by == "watchdog", timeout=3, what="the watchdog's hold")
    held_after = time.monotonic() - went
    assert 0.9 <= held_after <= 1.5, held_after  # link_timeout_s from the last ping (sent every 0.05 s), + a 0.1 s tick
    assert run.session.control.reason == LINK_LOST_REASON
    assert run.tablet.connections == 0 and run.tablet.lost_links == 1
    assert any("the robot is held" in line and LINK_LOST_REASON in line for line in run.said)  # the operator
    wait_for(lambda: [s for s in run.events("stop") if s.get("reason") == LINK_LOST_REASON], what="the logged stop")
    moved = len(run.events("motion"))
    time.sleep(1.5)  # no timer lets it go on
    assert len(run.events("motion")) == moved
    page.close()
    second = Page(run.tablet)  # the tablet comes back: still held until Continue
    wait_for(lambda: second.view and second.view["phase"] == "stopped", what="the hold on the new link")
    time.sleep(0.5)
    assert len(run.events("motion")) == moved
    second.send({"type": "continue"})
    wait_for(lambda: len(run.events("motion")) > moved, what="the run to go on after Continue")
    second.close()


def test_the_page_closed_mid_run_holds_it(runs):
    run = runs(steps=400)
    page = Page(run.tablet)
    wait_for(lambda: page.view and page.view["phase"] == "stopped", what="the start screen")
    page.send({"type": "continue"})
    wait_for(lambda: len(run.events("motion")) >= 3, what="the run to go")
    page.close()
    wait_for(lambda: run.session.control.stopped_by == "watchdog", timeout=2, what="the hold")
    assert run.session.control.reason == NO_DEVICE_REASON
    wait_for(lambda: [s for s in run.events("stop") if s.get("reason") == NO_DEVICE_REASON], what="the logged stop")
    moved = len(run.events("motion"))
    time.sleep(1.0)
    assert len(run.events("motion")) == moved


def test_the_watchdog_is_off_for_a_run_that_does_not_rely_on_the_tablet(tmp_path):
    from ui_harness import picture_domain, picture_session

    with picture_domain():
        session = picture_session(tmp_path / "r.jsonl", responder={"name": "simulated_user"})
    assert session.run().metrics is not None  # nobody needed: the simulated user answers


def test_require_stop_device_without_a_device_is_refused_at_the_start(tmp_path):
    from ui_harness import picture_domain, picture_session

    with picture_domain():
        session = picture_session(None, responder={"name": "simulated_user"}, safety={"require_stop_device": True})
    with pytest.raises(ConfigError, match="require_stop_device is true, and no stop device watches this run"):
        session.run()


@pytest.mark.realtime
def test_a_timed_question_pauses_while_stopped_and_resumes_with_the_time_left(runs):
    run = runs(steps=3, user={"g_des": 0.9},
               tablet={"on_timeout": "proceed", "timeout_s": 3.0})
    page = Page(run.tablet)
    wait_for(lambda: page.view and page.view["phase"] == "stopped", what="the start screen")
    page.send({"type": "continue"})
    wait_for(lambda: run.tablet.current is not None, what="the timed question")
    time.sleep(1.0)
    run.session.control.stop("tablet")
    time.sleep(4.0)  # longer than the whole limit: it must not lapse while stopped
    question = run.tablet.current
    assert question is not None and not question.outcome and question.left_s is not None
    assert 1.7 <= question.left_s <= 2.1, question.left_s
    assert page.view["question"] is None or page.view["phase"] == "stopped"
    resumed = time.monotonic()
    assert run.session.control.resume("tablet")
    question.closed.wait(5)
    lapsed_after = time.monotonic() - resumed
    assert question.outcome == "lapsed"
    assert 1.7 <= lapsed_after <= 2.5, lapsed_after  # the time left at the Stop, not a fresh limit nor none
    page.close()


def test_a_continue_refused_by_a_guard_says_why_and_keeps_the_run_stopped():
    control = RunControl()
    control.add_guard(lambda source: "no tablet is connected" if source == "monitor" else None)
    control.stop("watchdog", "the tablet's connection was lost")
    assert control.reason == "the tablet's connection was lost"
    assert control.resume("monitor") is False and control.stopped_by == "watchdog"
    assert control.refused == "no tablet is connected"
    assert control.resume("tablet") is True and control.stopped_by is None and control.reason == ""
    assert control.refused == ""


def test_the_token_file_is_owner_only_and_reused(tmp_path):
    path = tmp_path / "tablet.token"
    first = load_or_make_token(path)
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert load_or_make_token(path) == first
    assert TabletResponder(TabletOptions(port=0, token_file=str(path))).token == first
    os.chmod(path, 0o644)
    with pytest.raises(ConfigError, match=r"tablet.token: the tablet's token file may be read by others \(mode 644\)"):
        load_or_make_token(path)
    os.chmod(path, 0o600)
    path.write_text("not a token!\n")
    with pytest.raises(ConfigError, match="not a tablet token"):
        load_or_make_token(path)


def test_the_study_keeps_each_participants_token_in_their_folder(tmp_path, monkeypatch):
    from empc_core.study import runs as study_runs

    made = {}

    class Stop(Exception):
        pass

    def fake_participant(study, study_path, out, pid, agent, **kwargs):
        made["token"] = agent.tablet.token
        raise Stop

    monkeypatch.setattr(study_runs, "run_participant", fake_participant)
    from empc_core.study.schema import load_study

    study_file = Path(__file__).parent / "study" / "short_study.yaml"
    study = load_study(study_file)
    for attempt in range(2):  # the study command started twice
        with pytest.raises(Stop):
            study_runs.run_person(study, study_file, tmp_path, "P01", host="127.0.0.1", port=0, qr=False,
                                  out_stream=open(os.devnull, "w"))
        if attempt == 0:
            first = made["token"]
    token_file = tmp_path / "P01" / study_runs.TOKEN_FILE
    assert made["token"] == first == token_file.read_text().strip()
    assert stat.S_IMODE(token_file.stat().st_mode) == 0o600


def test_a_link_timeout_not_longer_than_the_heartbeat_is_refused():
    with pytest.raises(ValueError, match=r"link_timeout_s \(0.5 s\) must be longer than heartbeat_s \(0.5 s\)"):
        TabletResponder(TabletOptions(port=0, heartbeat_s=0.5, link_timeout_s=0.5))
