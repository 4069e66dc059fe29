"""What it takes a person who cannot tap precisely to answer on the tablet: key presses per
question with the keyboard alone and with two switches, seconds per question with one switch
(auto-scan), Tabs from a question to Stop, and the lowest contrast of the focus ring over every
control (normal colours and high contrast), measured from the DOM.

Each figure comes from a whole embodied feeding run (``configs/feeding.yaml``, the ``periodic``
policy at g_des 1: a question at every step) answered on the tablet in headless Chromium by a
scripted person who chooses what a person seeing the food well would (the harness of
``tests/viz/test_access_browser.py``): the right shape, the numbered spots whose bite acquires
the item, the nearest named direction. The keyboard person moves only by Tab / Shift-Tab and
presses Enter; the switch person presses only the switches.

Run from the repository root: ``python benchmarks/bench_access.py [--steps 6] [--seed 3]
[--interval 1.5] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[1]
for _path in (_ROOT, _ROOT / "tests" / "viz"):
    if str(_path) not in sys.path:  # runnable from a checkout without installing
        sys.path.insert(0, str(_path))

from access_harness import (  # noqa: E402
    FOCUS_CONTRAST,
    Keyboard,
    Switch,
    feeding_config,
    feeding_run,
    keyboard_through,
    scan_through,
)
from ui_harness import browser, tablet_page, wait_for  # noqa: E402


class Counted:
    """``page.keyboard.press`` that remembers when each key went down."""

    def __init__(self, page):
        self.times: list[float] = []
        press = page.keyboard.press

        def counted(key, *args, **kwargs):
            self.times.append(time.monotonic())
            return press(key, *args, **kwargs)

        page.keyboard.press = counted

    def within(self, start: float, end: float) -> int:
        return sum(1 for t in self.times if start <= t <= end)


def per_kind(done: dict, counted: Counted | None) -> dict[str, list[float]]:
    """Presses (or, without ``counted``, seconds) per question, by kind of question."""
    out: dict[str, list[float]] = {}
    for start, end, kind, skill in done["spans"].values():
        key = "shape question" if kind == "choice" else f"drawing ({skill})"
        out.setdefault(key, []).append(counted.within(start, end) if counted else round(end - start, 2))
    return out


def keyboard(chromium, tmp: Path, steps: int, seed: int) -> dict:
    run = feeding_run(tmp / "keys.jsonl", feeding_config(seed=seed, steps=steps))
    try:
        page = tablet_page(chromium, run.url, "phone")
        counted = Counted(page)
        run.start()
        done = keyboard_through(page, run, Keyboard(page))
        return per_kind(done, counted)
    finally:
        run.close()


def tabs_to_stop(chromium, tmp: Path, seed: int) -> dict[str, int]:
    """Shift-Tabs from each kind of question's first control to Stop."""
    run = feeding_run(tmp / "tabs.jsonl", feeding_config(seed=seed, steps=8, on_timeout="wait"))
    found: dict[str, int] = {}
    try:
        page = tablet_page(chromium, run.url, "phone")
        run.start()
        start = page.get_by_role("button", name="Start", exact=True)
        start.wait_for()
        wait_for(lambda: start.is_enabled(), what="Start")
        page.keyboard.press("Enter")
        while len(found) < 3 and run.thread.is_alive():
            q = wait_for(lambda: run.tablet.current, timeout=30, what="a question")
            page.locator("#q-title", has_text=f"Question {q.number}").wait_for()
            kind = "shape question" if q.request.query.form == "choice" else f"drawing ({q.request.step.skill})"
            if kind not in found:
                for n in range(1, 40):
                    page.keyboard.press("Shift+Tab")
                    if page.evaluate("() => document.activeElement.id") == "stop":
                        found[kind] = n
                        break
            run.tablet.submit(0, q.number, q.request.truth)
            wait_for(lambda n=q.number: run.tablet.current is None or run.tablet.current.number != n, what="next")
        return found
    finally:
        run.close()


def switches(chromium, tmp: Path, steps: int, seed: int, mode: str, interval: float) -> dict:
    scan = {"mode": mode} if mode == "two_switch" else {"mode": mode, "interval_s": interval}
    run = feeding_run(tmp / f"{mode}.jsonl", feeding_config(seed=seed, steps=steps, scan=scan))
    try:
        page = tablet_page(chromium, run.url, "phone")
        counted = Counted(page)
        switch = Switch(page, mode, select="2" if mode == "two_switch" else "Enter")
        run.start()
        done = scan_through(page, run, switch, timeout=900)
        return per_kind(done, counted if mode == "two_switch" else None)
    finally:
        run.close()


def focus_contrast(chromium, tmp: Path, seed: int, high: bool) -> dict:
    """The lowest contrast of the focus ring over every control of a shape question's screen,
    a drawing's and the Start screen."""
    run = feeding_run(tmp / f"ring{high}.jsonl", feeding_config(seed=seed, steps=8, high_contrast=high,
                                                               on_timeout="proceed", timeout_s=300))
    worst: dict[str, float] = {}
    try:
        page = tablet_page(chromium, run.url, "tablet")
        run.start()
        page.get_by_role("button", name="Start", exact=True).wait_for()

        def measure(screen: str):
            page.keyboard.press("Shift")
            count = page.evaluate("() => (window.focusables = [...document.querySelectorAll('button, [tabindex=\"0\"]')]"
                                  ".filter((el) => el.getClientRects().length > 0 && !el.closest('[hidden]') "
                                  "&& !el.disabled)).length")
            rings = []
            for i in range(count):
                page.evaluate("(i) => window.focusables[i].focus()", i)
                rings.append(page.evaluate(FOCUS_CONTRAST)["worst"])
            worst[screen] = round(min(rings), 2)

        measure("Start")
        page.wait_for_timeout(1100)
        page.evaluate("() => document.getElementById('continue').focus()")
        page.keyboard.press("Enter")
        while len(worst) < 3:
            q = wait_for(lambda: run.tablet.current, timeout=30, what="a question")
            page.locator("#q-title", has_text=f"Question {q.number}").wait_for()
            kind = "shape question" if q.request.query.form == "choice" else "drawing"
            if kind not in worst:
                measure(kind)
            run.tablet.submit(0, q.number, q.request.truth)
            wait_for(lambda n=q.number: run.tablet.current is None or run.tablet.current.number != n, what="next")
        return worst
    finally:
        run.close()


def summary(values: list[float]) -> str:
    return f"median {statistics.median(values):g}, {min(values):g}-{max(values):g} (n={len(values)})"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=6, help="steps of each feeding run")
    parser.add_argument("--seed", type=int, default=3, help="the runs' seed")
    parser.add_argument("--interval", type=float, default=1.5, help="one switch: seconds the highlight stays")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp, browser() as chromium:
        tmp = Path(tmp)
        figures = {
            "keyboard_presses": keyboard(chromium, tmp, args.steps, args.seed),
            "shift_tabs_to_stop": tabs_to_stop(chromium, tmp, args.seed),
            "two_switch_presses": switches(chromium, tmp, args.steps, args.seed, "two_switch", args.interval),
            "one_switch_seconds": switches(chromium, tmp, args.steps, args.seed, "one_switch", args.interval),
            "focus_ring_lowest_contrast": {"normal": focus_contrast(chromium, tmp, args.seed, False),
                                           "high contrast": focus_contrast(chromium, tmp, args.seed, True)},
        }
    figures["settings"] = {"steps": args.steps, "seed": args.seed, "one_switch_interval_s": args.interval}
    if args.json:
        print(json.dumps(figures, indent=2))
        return 0
    for name in ("keyboard_presses", "two_switch_presses", "one_switch_seconds"):
        print(name.replace("_", " ") + ":")
        for kind, values in sorted(figures[name].items()):
            print(f"  {kind}: {summary(values)}")
    print("Shift-Tabs from a question's first control to Stop:", figures["shift_tabs_to_stop"])
    print("lowest focus-ring contrast:", figures["focus_ring_lowest_contrast"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
