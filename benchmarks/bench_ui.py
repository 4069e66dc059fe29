"""Speed of the browser views, measured in headless Chromium.

* **Monitor updates per second while events stream**: a simulated-user run of the test suite's
  picture domain (``tests/viz/ui_harness.py``, E-MPC, ``--steps`` steps with one retry each,
  paced at ``--speed`` steps/s, no log) streams events into the monitor; reported are the
  monitor's redraws per second and the step-counter changes per second the browser actually
  rendered (a MutationObserver on the page), over the run.
* **Tablet latency**: with the tablet answering (Periodic policy at ``g_des = 1``: a
  multiple-choice and a drawing query in turn), the time from a Playwright mouse click on an
  answer button, on the picture, or on Submit, to the tablet responder receiving it.

Run from the repository root: ``python benchmarks/bench_ui.py [--json]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[1]
for _path in (_ROOT, _ROOT / "tests" / "viz"):
    if str(_path) not in sys.path:  # runnable from a checkout without installing
        sys.path.insert(0, str(_path))

from ui_harness import browser, image_point, open_view, picture, picture_domain, picture_session, wait_for  # noqa: E402

from empc_core.viz.app import UiApp  # noqa: E402
from empc_core.viz.tablet import TabletResponder  # noqa: E402

_COUNT_STEPS = """() => {
  window.__steps = [];
  let last = null;
  new MutationObserver(() => {
    const m = document.body.textContent.match(/Step (\\d+) \\/ \\d+/);
    if (m && m[1] !== last) { last = m[1]; window.__steps.push(performance.now()); }
  }).observe(document.body, {subtree: true, childList: true, characterData: true});
}"""


class TimedTablet(TabletResponder):
    """The tablet responder, noting when each answer reaches it (``time.perf_counter()`` [s])."""

    def __init__(self, options):
        super().__init__(options)
        self.received: list[float] = []

    def submit(self, client_id, serial, value):
        now = time.perf_counter()
        outcome = super().submit(client_id, serial, value)
        if outcome == "accepted":
            self.received.append(now)
        return outcome


def monitor_rate(steps: int, speed: float) -> dict:
    with picture_domain():
        session = picture_session(None, responder={"name": "simulated_user"},
                                  task={"steps": steps, "max_retries": 1}, domain={"options": {"plan": ["look"]}})
        app = UiApp(session, host="127.0.0.1", port=0, speed=speed)
        app.monitor.start(app.host, 0)
        try:
            with browser() as chromium:
                page = open_view(chromium, app.monitor_url, "Waiting for the session")
                page.evaluate(_COUNT_STEPS)
                start_frames = app.monitor.frames
                page_start = page.evaluate("performance.now()")
                start = time.perf_counter()
                app.start()
                app.join()
                elapsed = time.perf_counter() - start
                frames = app.monitor.frames - start_frames
                page.wait_for_timeout(300)
                stamps = page.evaluate("window.__steps")
        finally:
            app.close()
            for observer in session.observers:
                observer.close()
    seen = [s for s in stamps if s >= page_start]
    window_s = (seen[-1] - seen[0]) / 1e3 if len(seen) > 1 else float("nan")
    return {"steps": steps, "speed_steps_per_s": speed, "events": app.monitor.state.events, "run_s": round(elapsed, 2),
            "monitor_redraws_per_s": round(frames / elapsed, 1),
            "browser_updates_per_s": round((len(seen) - 1) / window_s, 1) if len(seen) > 1 else 0.0}


def tablet_latency(rounds: int) -> dict:
    clicks: dict[str, list[float]] = {"choice": [], "picture": [], "submit": []}
    with picture_domain():
        session = picture_session(None, policy={"name": "periodic"},
                                  task={"steps": 2 * rounds}, user={"g_des": 1.0},
                                  domain={"options": {"plan": ["look", "poke"]}})
        tablet = TimedTablet(session.responder.options)
        session.responder = tablet
        app = UiApp(session, host="127.0.0.1", port=0).start()
        try:
            with browser() as chromium:
                page = open_view(chromium, app.tablet_url, "What colour is the item?")
                for _ in range(2 * rounds):
                    pending = wait_for(lambda: tablet.pending, what="a question")
                    image, color, centre = picture(pending.request.step.index)
                    if pending.request.query.answer_kind == "choice":
                        button = page.get_by_role("button", name=color)
                        box = button.bounding_box()
                        clicks["choice"].append(_click(page, box, tablet))
                    else:
                        page.get_by_text("0 of 1 point placed").first.wait_for()
                        view = next(iter(tablet._views.values()))
                        where = image_point(page, *centre, image.shape)
                        t0 = time.perf_counter()
                        page.mouse.click(*where)
                        wait_for(lambda: view.points, what="the point")
                        clicks["picture"].append(time.perf_counter() - t0)
                        submit = page.get_by_role("button", name="Submit")
                        wait_for(submit.is_enabled, what="Submit to be enabled")
                        box = submit.bounding_box()
                        clicks["submit"].append(_click(page, box, tablet))
                    wait_for(lambda: tablet.pending is not pending, what="the next question")
            app.join(timeout=30)
        finally:
            app.close()
            for observer in session.observers:
                observer.close()
    out = {"rounds": rounds}
    for name, values in clicks.items():
        ms = sorted(1e3 * v for v in values)
        out[f"{name}_click_to_responder_ms_median"] = round(statistics.median(ms), 1)
        out[f"{name}_click_to_responder_ms_max"] = round(ms[-1], 1)
    return out


def _click(page, box, tablet: TimedTablet) -> float:
    """Click the centre of ``box``; seconds until the tablet responder received the answer."""
    before = len(tablet.received)
    t0 = time.perf_counter()
    page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    wait_for(lambda: len(tablet.received) > before, what="the answer")
    return tablet.received[-1] - t0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000, help="steps of the streaming run")
    parser.add_argument("--speed", type=float, default=200.0, help="pace of the streaming run [steps/s]")
    parser.add_argument("--rounds", type=int, default=15, help="multiple-choice + drawing query pairs")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    rows = [monitor_rate(args.steps, args.speed), tablet_latency(args.rounds)]
    if args.json:
        print(json.dumps(rows))
    else:
        for row in rows:
            print(row)
    return 0


if __name__ == "__main__":
    sys.exit(main())
