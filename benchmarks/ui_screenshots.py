"""Screenshots of the participant's tablet (every state, phone and tablet sizes) and of the
operator's monitor, in headless Chromium, for the documentation.

The tablet states come from the embodied feeding domain (``configs/feeding.yaml``): its real
questions (the item's crop, the plate with the item ringed) are put on the tablet one by one,
touched as a person would, and each state is saved as ``docs/tablet/<device>_<state>.png``.
The monitor is then shot during a feeding run whose questions are answered on the tablet
(``docs/monitor.png``).

Run from the repository root: ``python benchmarks/ui_screenshots.py [--out docs]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import threading
import time
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[1]
for _path in (_ROOT, _ROOT / "tests" / "viz"):
    if str(_path) not in sys.path:  # runnable from a checkout without installing
        sys.path.insert(0, str(_path))

from ui_harness import DEVICES, StallingProxy, browser, dismiss_notices, open_view, wait_for  # noqa: E402

from empc_core.config import parse_run_config, read_yaml  # noqa: E402
from empc_core.runner import build_session  # noqa: E402
from empc_core.tablet.switches import ScanOptions  # noqa: E402
from empc_core.viz.app import UiApp  # noqa: E402

STATES = ("start", "status", "choice", "warning", "drawing", "keyboard", "scan", "scoop", "answered", "involve",
          "settings", "large", "contrast", "stopped", "lost", "done")


def feeding_session(log: Path | None = None, **tablet_options):
    data = read_yaml(_ROOT / "configs" / "feeding.yaml")
    data["responder"] = {"name": "tablet", "options": {"port": 0, **tablet_options}}
    from empc_core.observers import JsonlLog, JsonlLogOptions

    extra = [] if log is None else [JsonlLog(JsonlLogOptions(path=log))]
    return build_session(parse_run_config(data, "configs/feeding.yaml"), extra_observers=extra)


def question(session, item: str, query: str):
    """The feeding domain's request for ``query`` on the first step that serves ``item``."""
    import numpy as np

    domain = session.domain
    plan = domain.task_plan(np.random.default_rng(0))
    step = next(s for s in plan if s.info["item"] == item)
    attempt = domain.prepare_attempt(step, 0, np.random.default_rng(1))
    return domain.query_request(domain.queries.get(query), attempt)


def shoot_tablet(out: Path) -> list[Path]:
    session = feeding_session(label_engagement_only=True, on_timeout="proceed", timeout_s=90)
    tablet = session.responder
    tablet.start()
    tablet.bind(session)
    written: list[Path] = []
    asking: list[threading.Thread] = []

    def ask(request):
        number = (tablet.last.number if tablet.last is not None else 0) + 1
        thread = threading.Thread(target=tablet.ask, args=(request,), daemon=True)
        thread.start()
        asking.append(thread)
        wait_for(lambda: tablet.current is not None and tablet.current.number >= number, what="the question")

    proxy = StallingProxy(tablet.server.port)  # the Wi-Fi, to show a lost link
    try:
        with browser() as chromium:
            pages = {}
            for device, spec in DEVICES.items():
                context = chromium.new_context(**{**spec, "device_scale_factor": 1})
                pages[device] = context.new_page()
                pages[device].goto(proxy.url(tablet.local_url))
            wait_for(lambda: tablet.connections == len(pages), what="both pages")

            def snap(state: str):
                for device, page in pages.items():
                    page.wait_for_timeout(700)
                    path = out / f"{device}_{state}.png"
                    page.screenshot(path=str(path))
                    written.append(path)

            tablet.on_event({"event": "session_start", "g_des": 0.5, "T": 10})  # the watchdog waits for Start
            for page in pages.values():
                page.get_by_role("heading", name="Ready when you are").wait_for()
                page.wait_for_timeout(500)  # Start takes a press after its first second
            snap("start")
            pages["tablet"].get_by_role("button", name="Start", exact=True).tap()
            tablet.on_event({"event": "motion", "t": 1, "attempt": 0, "skill": "skewer", "target": "turkey_1"})
            snap("status")
            ask(question(session, "noodles", "shape_mcq"))
            snap("choice")
            with tablet._lock:  # the same question 15 s before it lapses: the warning, "More time"
                tablet.current.deadline = time.monotonic() + 15.0
            tablet._changed()
            snap("warning")
            tablet.submit(1, tablet.current.number, "irregular")

            def draw(prompt: str, spots: list[str], direction: str | None = None):
                """On every page: choose the numbered ``spots`` and the ``direction``, by touch."""
                for page in pages.values():
                    page.get_by_text(prompt).first.wait_for()
                    page.wait_for_timeout(1100)  # the input lock
                    for spot in spots:
                        page.locator("#q-spots button", has_text=spot).tap()
                    if direction:
                        page.get_by_role("button", name=direction, exact=True).tap()
                    page.evaluate("() => window.scrollTo(0, 0)")

            ask(question(session, "turkey", "draw_points"))
            draw("Tap where the fork should go in", ["2"], "Up and down")
            snap("drawing")
            for page in pages.values():  # the arrow keys move a cursor over the picture
                page.locator("#q-pad").focus()
                for key in ("ArrowLeft", "ArrowLeft", "ArrowUp"):
                    page.keyboard.press(key)
            snap("keyboard")
            tablet.options.scan = ScanOptions(mode="two_switch")  # switch scanning: "1" moves, "2" chooses
            tablet._changed()
            for page in pages.values():
                page.wait_for_timeout(300)
                for _ in range(3):
                    page.keyboard.press("1")
            snap("scan")
            tablet.options.scan = ScanOptions()
            tablet._changed()
            number = tablet.current.number
            pages["tablet"].get_by_role("button", name="Send my drawing").tap()
            wait_for(lambda: tablet.last.number == number and tablet.last.outcome, what="the drawing")
            ask(question(session, "mashed_potato", "draw_points"))
            draw("Tap where the spoon should start", ["1", "5"])
            snap("scoop")
            number = tablet.current.number
            pages["phone"].get_by_role("button", name="Send my drawing").tap()
            wait_for(lambda: tablet.last.number == number and tablet.last.outcome, what="the scoop")
            tablet.on_event({"event": "decision", "t": 3, "attempt": 0, "target": "mashed_potato_3"})
            tablet.on_event({"event": "motion", "t": 3, "attempt": 0, "skill": "scoop", "target": "mashed_potato_3"})
            snap("answered")
            for page in pages.values():
                page.locator("#involve-open").tap()
                page.get_by_role("button", name="A lot", exact=True).tap()
            snap("involve")
            for page in pages.values():
                page.get_by_role("button", name="Back, no change").tap()
                page.get_by_role("button", name="Aa: text size, colours and reading aloud").tap()
                page.get_by_role("button", name="Largest").tap()
            snap("settings")
            for page in pages.values():
                page.get_by_role("button", name="Done").tap()
            ask(question(session, "carrots", "shape_mcq"))
            snap("large")
            for page in pages.values():
                page.get_by_role("button", name="Aa: text size, colours and reading aloud").tap()
                page.get_by_role("button", name="Normal", exact=True).tap()
                page.get_by_role("button", name="High contrast").tap()
                page.get_by_role("button", name="Done").tap()
            tablet.submit(1, tablet.current.number, "long")
            ask(question(session, "green_beans", "draw_points"))
            draw("Tap where the fork should go in", ["2"], "Slanting up to the left")
            snap("contrast")
            tablet.submit(1, tablet.current.number, {"points": [[80.0, 80.0]], "angle": 2.36})
            for page in pages.values():
                page.get_by_role("button", name="Aa: text size, colours and reading aloud").tap()
                page.get_by_role("button", name="Normal colours").tap()
                page.get_by_role("button", name="Done").tap()
            session.control.stop("tablet")
            pages["phone"].wait_for_timeout(1200)
            snap("stopped")
            session.control.resume("tablet")
            proxy.stall()  # the Wi-Fi goes: both sides give the link up after link_timeout_s
            for page in pages.values():
                page.get_by_role("heading", name="Connection lost").wait_for(timeout=6000)
            snap("lost")
            proxy.restore()
            for page in pages.values():
                page.get_by_role("heading", name="The connection dropped").wait_for(timeout=6000)
            session.control.resume("tablet")
            tablet.on_event({"event": "session_end", "metrics": {}})
            snap("done")
    finally:
        proxy.close()
        session.control.close()
        tablet.close()
    return written


def shoot_study(out: Path) -> Path:
    """The first calibration item of the browser test's study on a phone (its drawing question
    shown above it as an example): ``docs/tablet/study-calibration-phone.png``."""
    from empc_core.run_control import RunControl
    from empc_core.study.protocol import TabletAgent, run_participant
    from empc_core.study.schema import load_study
    from empc_core.tablet import TabletOptions, TabletResponder

    path = _ROOT / "tests" / "study" / "browser_study.yaml"
    tablet = TabletResponder(TabletOptions(port=0, lock_ms=300))
    tablet.start()
    control = RunControl()
    tablet.use_control(control)
    with tempfile.TemporaryDirectory() as tmp:
        thread = threading.Thread(target=lambda: _quietly(run_participant, load_study(path), path, Path(tmp), "P01",
                                                          TabletAgent(tablet), control=control), daemon=True)
        thread.start()
        try:
            with browser() as chromium:
                page = chromium.new_context(**{**DEVICES["phone"], "device_scale_factor": 1}).new_page()
                page.goto(tablet.local_url)
                page.get_by_text("Example question (nothing to answer here)").wait_for()
                page.locator("#f-demo-img").wait_for(state="visible")
                page.wait_for_timeout(700)
                shot = out / "study-calibration-phone.png"
                page.screenshot(path=str(shot))
        finally:
            control.close()
            tablet.close()
            thread.join(10)
    return shot


def _quietly(run, *args, **kwargs):
    from empc_core.errors import RunStopped

    try:
        run(*args, **kwargs)
    except RunStopped:
        pass


def shoot_monitor(out: Path) -> Path:
    with tempfile.TemporaryDirectory() as tmp:
        session = feeding_session(Path(tmp) / "run.jsonl")
        app = UiApp(session, host="127.0.0.1", port=0, speed=2.0).start()
        tablet = app.tablet
        try:
            with browser() as chromium:
                monitor = open_view(chromium, app.monitor_url, "Last decision", width=1400, height=1000)
                page = chromium.new_context(**DEVICES["tablet"]).new_page()
                page.goto(app.tablet_local_url)
                page.get_by_role("heading", name="Ready when you are").wait_for()
                page.wait_for_timeout(1100)
                page.get_by_role("button", name="Start", exact=True).tap()
                answered = 0
                while app.running and answered < 3:
                    q = tablet.current
                    if q is None or q.outcome:
                        page.wait_for_timeout(20)
                        continue
                    truth = q.request.truth
                    tablet.submit(0, q.number, truth if not isinstance(truth, dict) else
                                  {k: v for k, v in truth.items()})
                    answered += 1
                monitor.get_by_text("Tablet: 1 connected").first.wait_for()
                app.monitor.flush()
                dismiss_notices(monitor)
                monitor.wait_for_timeout(1500)
                path = out / "monitor.png"
                monitor.screenshot(path=str(path))
        finally:
            app.close()
            for observer in session.observers:
                observer.close()
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=_ROOT / "docs", help="directory for the pictures")
    parser.add_argument("--only", choices=("tablet", "monitor"), help="shoot only the tablet or only the monitor")
    args = parser.parse_args(argv)
    (args.out / "tablet").mkdir(parents=True, exist_ok=True)
    written = ([] if args.only == "monitor" else shoot_tablet(args.out / "tablet") + [shoot_study(args.out / "tablet")]) + \
        ([] if args.only == "tablet" else [shoot_monitor(args.out)])
    for path in written:
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
