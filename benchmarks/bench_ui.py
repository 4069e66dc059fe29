"""Speed of the browser views, measured in headless Chromium (every request to 127.0.0.1).

* **Monitor redraws per second while events stream**: a simulated-user run of the test suite's
  picture domain (``tests/viz/ui_harness.py``, E-MPC, ``--steps`` steps with one retry each,
  paced at ``--speed`` steps/s, no log) streams events into the monitor while the browser shows
  the monitor and the tablet; reported are the monitor's redraws per second and the
  step-counter changes per second the browser actually rendered (a MutationObserver on the
  page). Measured in one run on the idle machine and loaded by each ``--load`` count of
  processes, each spinning a core in a Python busy loop.
* **Tablet latency** (the participant's tablet at phone size, touch): with Periodic at
  ``g_des = 1`` (a multiple-choice and a drawing question in turn), the time from a touch tap
  on an answer (or on "Send my drawing") to the session's ``answer`` event written and fsynced
  in the JSON Lines log; and the time from the session's decision to ask to the question being
  on the tablet's screen (a MutationObserver on the page, on the same clock).

Run from the repository root: ``python benchmarks/bench_ui.py [--json]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[1]
for _path in (_ROOT, _ROOT / "tests" / "viz"):
    if str(_path) not in sys.path:  # runnable from a checkout without installing
        sys.path.insert(0, str(_path))

from ui_harness import DEVICES, browser, open_view, picture, picture_domain, picture_session, wait_for  # noqa: E402

from empc_core.observers import JsonlLog, JsonlLogOptions  # noqa: E402
from empc_core.viz.app import UiApp  # noqa: E402

_COUNT_STEPS = """() => {
  window.__steps = [];
  let last = null;
  new MutationObserver(() => {
    const m = document.body.textContent.match(/Step (\\d+) \\/ \\d+/);
    if (m && m[1] !== last) { last = m[1]; window.__steps.push(performance.now()); }
  }).observe(document.body, {subtree: true, childList: true, characterData: true});
}"""

_QUESTION_SHOWN = """() => {
  window.__shown = {};
  const title = document.getElementById('q-title');
  new MutationObserver(() => {
    const m = title.textContent.match(/^Question (\\d+)/);
    if (m && !(m[1] in window.__shown) && !document.getElementById('question').hidden)
      window.__shown[m[1]] = performance.timeOrigin + performance.now();
  }).observe(document.body, {subtree: true, childList: true, characterData: true, attributes: true});
}"""


class TimedLog(JsonlLog):
    """The JSON Lines log, noting the wall-clock time [s] each event was on disk, by kind."""

    def __init__(self, path: Path):
        super().__init__(JsonlLogOptions(path=path))
        self.written: list[tuple[str, float]] = []
        self.asked: list[float] = []  # when each decision to ask was on disk, in order

    def on_event(self, event):
        super().on_event(event)
        now = time.time()
        self.written.append((event["event"], now))
        if event["event"] == "decision" and event.get("query"):
            self.asked.append(now)


def _spin() -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", "while True: pass"])


def monitor_rate(steps: int, speed: float, load: int, arm: bool = True) -> dict:
    burners = [_spin() for _ in range(load)]
    try:
        with picture_domain():
            session = picture_session(None, responder={"name": "simulated_user"},
                                      task={"steps": steps, "max_retries": 1},
                                      domain={"options": {"plan": ["look"]}})
            if not arm:
                session.domain.robot = None  # an instance attribute: the monitor draws no arm
            app = UiApp(session, host="127.0.0.1", port=0, speed=speed)
            app.tablet.start("127.0.0.1", 0)
            app.monitor.start(None, 0)
            try:
                with browser() as chromium:
                    page = open_view(chromium, app.monitor_url, "Waiting for the session")
                    tablet = chromium.new_context(**DEVICES["tablet"]).new_page()
                    tablet.goto(app.tablet_local_url)
                    page.evaluate(_COUNT_STEPS)
                    start_frames = app.monitor.frames
                    page_start = page.evaluate("() => performance.now()")
                    start = time.perf_counter()
                    app._thread.start()
                    app.join()
                    elapsed = time.perf_counter() - start
                    frames = app.monitor.frames - start_frames
                    page.wait_for_timeout(300)
                    stamps = page.evaluate("() => window.__steps")
            finally:
                app.close()
                for observer in session.observers:
                    observer.close()
    finally:
        for burner in burners:
            burner.kill()
            burner.wait()
    seen = [s for s in stamps if s >= page_start]
    window_s = (seen[-1] - seen[0]) / 1e3 if len(seen) > 1 else float("nan")
    return {"what": "monitor", "arm": arm, "busy_loop_processes": load, "steps": steps, "speed_steps_per_s": speed,
            "events": app.monitor.state.events, "run_s": round(elapsed, 2),
            "monitor_redraws_per_s": round(frames / elapsed, 1),
            "browser_updates_per_s": round((len(seen) - 1) / window_s, 1) if len(seen) > 1 else 0.0}


def tablet_latency(rounds: int) -> dict:
    taps: dict[str, list[float]] = {"choice": [], "drawing": []}
    shown: list[float] = []
    with tempfile.TemporaryDirectory() as tmp, picture_domain():
        session = picture_session(None, policy={"name": "periodic"},
                                  task={"steps": 2 * rounds}, user={"g_des": 1.0},
                                  domain={"options": {"plan": ["look", "poke"]}})
        log = TimedLog(Path(tmp) / "run.jsonl")
        session.observers.append(log)
        tablet = session.responder
        app = UiApp(session, host="127.0.0.1", port=0).start()
        try:
            with browser() as chromium:
                page = chromium.new_context(**DEVICES["phone"]).new_page()
                page.goto(app.tablet_local_url)
                page.get_by_text("What colour is the item?").first.wait_for()
                page.evaluate(_QUESTION_SHOWN)
                first = True
                for _ in range(2 * rounds):
                    question = wait_for(lambda: tablet.current, what="a question")
                    number = question.number
                    _, color, _ = picture(question.request.step.index)
                    if question.request.query.form == "choice":
                        button = page.get_by_role("button", name=color.capitalize())
                    else:
                        page.get_by_text("Tap the picture to place the point.").first.wait_for()
                        page.wait_for_timeout(650)  # the input lock
                        box = page.locator("#q-picture").bounding_box()
                        page.touchscreen.tap(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
                        button = page.get_by_role("button", name="Send my drawing")
                    wait_for(button.is_enabled, what="the answer to unlock")
                    button.scroll_into_view_if_needed()  # "Send my drawing" is below the picture on a phone
                    box = button.bounding_box()
                    kind = "choice" if question.request.query.form == "choice" else "drawing"
                    answers = sum(1 for k, _ in log.written if k.startswith("answer"))
                    t0 = time.time()
                    page.touchscreen.tap(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
                    wait_for(lambda: sum(1 for k, _ in log.written if k.startswith("answer")) > answers,
                             what="the answer in the log")
                    taps[kind].append([t for k, t in log.written if k.startswith("answer")][-1] - t0)
                    if not first:
                        decided = log.asked[number - 1]  # the tablet numbers the run's questions 1, 2, ...
                        on_screen = page.evaluate("(n) => window.__shown[n]", str(number))
                        if on_screen is not None:
                            shown.append(on_screen / 1e3 - decided)
                    first = False
                    wait_for(lambda: tablet.current is not question, what="the next question")
            app.join(timeout=30)
        finally:
            app.close()
            for observer in session.observers:
                observer.close()
    out = {"what": "tablet", "rounds": rounds}
    for name, values in taps.items():
        ms = sorted(1e3 * v for v in values)
        out[f"{name}_tap_to_log_ms_median"] = round(statistics.median(ms), 1)
        out[f"{name}_tap_to_log_ms_max"] = round(ms[-1], 1)
    ms = sorted(1e3 * v for v in shown)
    out["decision_to_question_on_screen_ms_median"] = round(statistics.median(ms), 1)
    out["decision_to_question_on_screen_ms_max"] = round(ms[-1], 1)
    out["questions_timed"] = len(ms)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000, help="steps of the streaming run")
    parser.add_argument("--speed", type=float, default=200.0, help="pace of the streaming run [steps/s]")
    parser.add_argument("--load", type=int, nargs="+", default=[1, 2],
                        help="busy-loop processes of each loaded measurement (an idle one is always made)")
    parser.add_argument("--rounds", type=int, default=15, help="multiple-choice + drawing question pairs")
    parser.add_argument("--no-arm", action="store_true", help="the monitor draws no arm (what the arm costs)")
    parser.add_argument("--no-tablet", action="store_true", help="skip the tablet's latency")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    rows = [monitor_rate(args.steps, args.speed, n, arm=not args.no_arm) for n in (0, *args.load)]
    if not args.no_tablet:
        rows.append(tablet_latency(args.rounds))
    if args.json:
        print(json.dumps(rows))
    else:
        for row in rows:
            print(row)
    return 0


if __name__ == "__main__":
    sys.exit(main())
