"""The tablet in a real browser follows a plan the person revised: after "Which one next?" the
page says what comes next and why (the feeding domain's transparent interactions)."""

from __future__ import annotations

import sys
import threading
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))  # ui_harness, beside this file

from ui_harness import LAYOUT_CHECK, axe_violations, browser, chromium_available, tablet_page, wait_for  # noqa: E402

pytest.importorskip("starlette")
pytest.importorskip("playwright")
pytest.importorskip("axe_playwright_python")
pytestmark = [pytest.mark.browser, pytest.mark.skipif(not chromium_available(),
                                reason="needs Debian's chromium at /usr/bin/chromium (apt-get install -y chromium)")]

ROOT = Path(__file__).resolve().parents[2]


class HoldAfterRevision:
    """An observer that holds the session right after its first ``plan_revision`` until released."""

    def __init__(self):
        self.revised = threading.Event()
        self.release = threading.Event()
        self.event = None

    def on_event(self, event):
        if event.get("event") == "plan_revision" and self.event is None:
            self.event = event
            self.revised.set()
            self.release.wait(30)

    def close(self):
        self.release.set()


@pytest.mark.parametrize("device", ["phone", "tablet"])  # 390x844 and 1024x768
def test_which_one_next_on_the_page_then_the_page_says_what_comes_next(device, tmp_path):
    from empc_core.config import load_run_config
    from empc_core.control.policy import Decision, Policy
    from empc_core.runner import build_session

    class AskWhichNext(Policy):
        name = "AskWhichNext"

        def decide(self, state):
            if state.forced:
                return Decision(state.task_assistive()[0], forced=True)
            return Decision(state.queries.get("which_next") if (state.t, state.attempt) == (2, 0) else None)

    cfg = load_run_config(ROOT / "configs" / "feeding_transparent.yaml")
    cfg = cfg.model_copy(update={
        "domain": cfg.domain.model_copy(update={"options": {**cfg.domain.options, "model": "abstract"}}),
        "responder": cfg.responder.model_copy(update={"name": "tablet", "options": {"port": 0, "lock_ms": 0}}),
        "safety": cfg.safety.model_copy(update={"require_stop_device": False})})
    hold = HoldAfterRevision()
    session = build_session(cfg)
    session.observers.append(hold)  # after the tablet: it hears the revision before the run is held
    session.policy = AskWhichNext()
    tablet = session.responder
    tablet.start()
    thread = threading.Thread(target=session.run, daemon=True)
    try:
        with browser() as chromium:
            page = tablet_page(chromium, tablet.local_url, device, shows="Waiting for the robot to start")
            thread.start()
            page.get_by_text("Which one next?").first.wait_for(timeout=15_000)
            options = tablet.current.request.options
            chosen = options[-1]
            page.get_by_role("button", name=chosen[:1].upper() + chosen[1:], exact=True).first.tap()  # (capitalised)
            wait_for(hold.revised.is_set, what="the plan's revision")
            line = f"Next: the {chosen} (you chose the {chosen} next)"
            page.get_by_text(line).first.wait_for(timeout=15_000)
            assert hold.event["targets"][2].rsplit("_", 1)[0].replace("_", " ") == chosen
            page.screenshot(path=str(tmp_path / f"next_{device}.png"))
            assert page.evaluate(LAYOUT_CHECK)["problems"] == []
            assert page.locator("#stop").is_visible()  # Stop stays in reach beside what comes next
            assert axe_violations(page) == []
            hold.release.set()
            thread.join(30)
            assert not thread.is_alive()
    finally:
        hold.release.set()
        session.control.close()
        tablet.close()
