"""A participant's study session on the tablet in a real browser (Debian's chromium through
Playwright, touch emulation at 390×844 and 1024×768): the calibration, a run, its
questionnaire. Every request goes to 127.0.0.1."""

from __future__ import annotations

import json
import sys
import threading
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from ui_harness import LAYOUT_CHECK, axe_violations, browser, chromium_available, tablet_page, wait_for  # noqa: E402

pytest.importorskip("starlette")
pytest.importorskip("playwright")
pytest.importorskip("axe_playwright_python")
pytestmark = [pytest.mark.browser, pytest.mark.skipif(not chromium_available(), reason="needs Debian's chromium at /usr/bin/chromium")]

STUDY = Path(__file__).resolve().parents[1] / "study" / "browser_study.yaml"


class Protocol:
    def __init__(self, out: Path):
        from empc_core.run_control import RunControl
        from empc_core.study.protocol import TabletAgent, run_participant
        from empc_core.study.schema import load_study
        from empc_core.tablet import TabletOptions, TabletResponder

        self.study = load_study(STUDY)
        self.tablet = TabletResponder(TabletOptions(port=0, lock_ms=300))
        self.tablet.start()
        self.control = RunControl()
        self.tablet.use_control(self.control)
        self.out = out
        self.error = None

        def run():
            from empc_core.errors import RunStopped

            try:
                run_participant(self.study, STUDY, out, "P01", TabletAgent(self.tablet), control=self.control)
            except RunStopped:
                pass
            except BaseException as exc:  # shown by the test
                self.error = exc

        self.thread = threading.Thread(target=run, daemon=True)
        self.thread.start()

    def events(self):
        path = self.out / "P01" / "protocol.jsonl"
        return [json.loads(x) for x in path.read_text().splitlines() if x.strip()] if path.exists() else []

    def close(self):
        self.control.close()
        self.tablet.close()
        self.thread.join(10)


@pytest.fixture
def protocol(tmp_path):
    p = Protocol(tmp_path)
    yield p
    p.close()
    assert p.error is None, p.error


def _layout_ok(page):
    result = page.evaluate(LAYOUT_CHECK)
    assert result["problems"] == [], result["problems"]
    stop = page.get_by_role("button", name="Stop the robot")
    box = stop.bounding_box()
    assert box and box["y"] + box["height"] <= page.viewport_size["height"] + 0.5  # always in view


def _save(page):
    save = page.get_by_role("button", name="Save and go on")
    save.wait_for()
    wait_for(lambda: save.is_enabled(), what="the save button unlocked")
    save.click()


def test_calibration_a_run_and_its_questionnaire_on_a_phone_and_a_tablet(protocol, tmp_path):
    shots = tmp_path / "shots"
    with browser() as chromium:
        page = tablet_page(chromium, protocol.tablet.local_url, "phone", shows="Example question (nothing to answer here)")
        # 1. the first calibration item, with the drawing question shown as an example
        page.get_by_text("Example question (nothing to answer here)").wait_for()
        page.locator("#f-demo-img").wait_for(state="visible")
        assert page.locator("#f-level").inner_text() == "50 %"
        _layout_ok(page)
        assert axe_violations(page) == []
        page.screenshot(path=str(shots / "phone-calibration.png"), full_page=False)
        more = page.get_by_role("button", name="More, by 10 percent")
        wait_for(lambda: more.is_enabled(), what="unlocked")
        more.click()
        more.click()
        more.click()
        assert page.locator("#f-level").inner_text() == "80 %"
        _save(page)
        page.locator("#f-prompt", has_text="How engaged do you want to be in this task?").wait_for()
        # Stop is always there: while stopped, nothing can be saved
        page.get_by_role("button", name="Stop the robot").click()
        page.get_by_role("button", name="Continue").wait_for()
        wait_for(lambda: protocol.control.stopped, what="stopped")
        assert page.locator("#form").is_hidden()
        continue_button = page.get_by_role("button", name="Continue")
        wait_for(lambda: continue_button.is_enabled(), what="Continue unlocked after 1 s")
        continue_button.click()
        page.locator("#f-prompt", has_text="How engaged do you want to be in this task?").wait_for()
        less = page.get_by_role("button", name="Less, by 10 percent")
        wait_for(lambda: less.is_enabled(), what="unlocked")
        less.click()
        _save(page)
        # 2. the "ready?" screen before the first method
        ready = page.get_by_role("button", name="I'm ready. Start")
        ready.wait_for()
        page.screenshot(path=str(shots / "phone-ready.png"))
        _layout_ok(page)
        wait_for(lambda: ready.is_enabled(), what="ready unlocked")
        ready.click()
        # 3. the run (no questions with this method), then the paper's questions about it
        page.locator("#f-prompt", has_text="For the last method, how successful was it").wait_for(timeout=30_000)
        assert page.locator("#f-progress").inner_text().startswith("About Method 1")
        _layout_ok(page)
        assert axe_violations(page) == []
        page.screenshot(path=str(shots / "phone-question.png"))
        save = page.get_by_role("button", name="Save and go on")
        assert save.is_disabled()  # nothing chosen yet: nothing can be sent
        stop_top = page.locator(".stopbar").bounding_box()["y"]
        box = save.bounding_box()
        assert box["y"] + box["height"] <= stop_top  # the five answers and the save button in one screen
        page.get_by_role("button", name="4 · Very successful").click()
        assert page.get_by_role("button", name="4 · Very successful").get_attribute("aria-pressed") == "true"
        assert not any(e["event"] == "answer" and e["item"] == "engagement_tracking" for e in protocol.events())
        page.get_by_role("button", name="2 · Slightly successful").click()  # a change of mind
        _save(page)
        page.locator("#f-prompt", has_text="is the workload you felt during the task acceptable?").wait_for()
        page.get_by_role("button", name="Yes").click()
        _save(page)
        page.close()
        # the rest on a tablet held sideways
        page = tablet_page(chromium, protocol.tablet.local_url, "tablet", shows="how satisfied are you with how successfully")
        _layout_ok(page)
        page.screenshot(path=str(shots / "tablet-question.png"))
        for label in ("5 · Extremely satisfied", "3 · Moderately satisfied", "4 · Very satisfied"):
            button = page.get_by_role("button", name=label)
            button.wait_for()
            wait_for(lambda: button.is_enabled(), what="unlocked")
            button.click()
            _save(page)
        page.get_by_role("button", name="I'm ready. Start").wait_for(timeout=15_000)  # method 2's ready screen
    events = protocol.events()
    answers = {(e["part"], e["item"]): e["value"] for e in events if e["event"] == "answer"}
    assert answers[("calibration", "impact_draw_points")] == 80 and answers[("calibration", "g_des")] == 40
    after = "after:1:Autonomous:paper_post_method"
    assert [answers[(after, i)] for i in ("engagement_tracking", "workload_acceptable", "task_success",
                                          "interaction_satisfaction", "agency_satisfaction")] == [2, True, 5, 3, 4]
    assert [e["part"] for e in events if e["event"] == "part_done"] == ["calibration", "ready:1", "run:1:Autonomous", after]
    assert [e["event"] for e in events if e["event"] in ("stop", "continue")] == ["stop", "continue"]
    cal = json.loads((tmp_path / "P01" / "calibration.json").read_text())
    assert cal["mapped"] == {"impacts.draw_points": 0.8, "g_des": 0.4}
    q = json.loads((tmp_path / "P01" / "questionnaire-1-Autonomous-paper_post_method.json").read_text())
    assert q["answers"]["engagement_tracking"] == 2
    start = next(json.loads(x) for x in (tmp_path / "P01" / "run-1-Autonomous.jsonl").read_text().splitlines()
                 if '"session_start"' in x)
    assert start["g_des"] == 0.4
