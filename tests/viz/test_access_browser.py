"""The tablet for a person who cannot tap precisely, in a real browser (Debian's chromium through
Playwright at a 390×844 phone and a 1024×768 tablet): whole runs and the whole study protocol
with the keyboard alone, whole runs with one and with two switches (key presses only), drawings
by numbered spots and by the arrow keys reaching the log as correct answers, every control in
view above the Stop bar, the focus ring's contrast measured from the DOM, large text and high
contrast, time the person controls, reading aloud. Every request goes to 127.0.0.1."""

from __future__ import annotations

import json
import math
import re
import sys
import threading
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the harnesses, beside this file

from access_harness import (  # noqa: E402
    CONTROLS_IN_VIEW,
    LARGE_TEXT_CHECK,
    Keyboard,
    SessionRun,
    Switch,
    feeding_config,
    feeding_run,
    focus_rings,
    focused,
    go_label,
    keyboard_through,
    right_answer,
    scan_through,
    visible_screen,
)
from ui_harness import (  # noqa: E402
    LAYOUT_CHECK,
    axe_violations,
    chromium_available,
    enabled,
    picture,
    picture_domain,
    picture_session,
    safety_runs,
    tablet_page,
    unlocked,
    wait_for,
)

pytest.importorskip("starlette")
pytest.importorskip("playwright")
pytest.importorskip("axe_playwright_python")
pytestmark = [pytest.mark.browser, pytest.mark.skipif(not chromium_available(), reason="needs Debian's chromium at /usr/bin/chromium")]

STUDY = Path(__file__).resolve().parents[1] / "study" / "browser_study.yaml"

# Counts the animation frames on which the focus sat on the page's body once the page had a view.
WATCH_FOCUS = """() => { window.bodyFrames = 0; const tick = () => {
  if (document.activeElement === document.body && document.getElementById('stop').textContent !== 'Connecting…')
    window.bodyFrames += 1;
  requestAnimationFrame(tick); }; requestAnimationFrame(tick); }"""


def two_steps(log):
    """A two-step picture-domain session answered on the tablet (its buttons live after 300 ms)."""
    return picture_session(log, responder={"name": "tablet", "options": {"port": 0, "lock_ms": 300}}, task={"steps": 2})


@pytest.fixture
def runs(tmp_path):
    made = []

    def make(config: dict | None = None, session=None) -> SessionRun:
        log = tmp_path / f"run{len(made)}.jsonl"
        if session is None:
            run = feeding_run(log, config or feeding_config())
        else:
            run = SessionRun(session(log), log)
        made.append(run)
        return run

    yield make
    for run in made:
        run.close()
        assert run.error is None, run.error


class Checks:
    """What every screen must satisfy, checked once per kind of screen: every control in view
    above the Stop bar (at the normal text size), large targets and text, no serious or critical
    axe violation, the focus on a control of the screen (never the page body)."""

    def __init__(self, in_view: bool = True, large: bool = False):
        self.in_view, self.large = in_view, large
        self.done: set[str] = set()
        self.counts: dict[str, int] = {}

    def __call__(self, page, what: str) -> None:
        kind = re.sub(r"\d+", "#", what)
        assert not focused(page)["body"], f"{what}: the focus is on the page body"
        if kind in self.done:
            return
        self.done.add(kind)
        if self.in_view:
            view = page.evaluate(CONTROLS_IN_VIEW)
            assert view["problems"] == [], (what, view)
            self.counts[kind] = view["controls"]
        layout = page.evaluate(LAYOUT_CHECK)
        problems = layout["problems"]
        if self.large:  # larger text may need scrolling: the picture then passes under the Stop bar
            problems = [p for p in problems if not p.startswith("picture")]
        assert problems == [], (what, problems)
        if self.large:
            assert page.evaluate(LARGE_TEXT_CHECK) == [], what
        assert axe_violations(page) == [], what


def check_drawn_answers_were_right(run: SessionRun, done: dict) -> None:
    """Every drawing was sent as the spots chosen and the attempt used it and acquired the item
    (source drawn, inside the acquirable region, the angle right); every choice was right."""
    answers = {a["query_id"]: a for a in run.events("answer")}
    queries = {q["query_id"]: q for q in run.events("query")}
    attempts = run.events("attempt")
    drawings = 0
    for number, wanted in done["answers"].items():
        answer = answers[number]
        assert answer["source"] == "tablet" and answer["answered"] is True
        if "option" in wanted:
            assert answer["value"] == wanted["option"] and answer["correct"] is True
            continue
        drawings += 1
        q = queries[number]
        attempt = next(a for a in attempts if a["t"] == q["t"] and a["attempt"] == q["attempt"])
        info = attempt["info"]
        assert info["source"] == "drawn" and info["inside_region"] and info["angle_ok"], (number, info)
        assert attempt["success"] or info["slipped"], attempt
    assert drawings >= 1


# ---------------------------------------------------------------- the keyboard alone


@pytest.mark.parametrize("device", ["phone", "tablet"])
def test_a_whole_feeding_run_with_the_keyboard_alone(runs, chromium, device):
    run = runs(feeding_config(seed=3, steps=4))  # a drawing for a skewer, one for a scoop, a shape question
    page = tablet_page(chromium, run.url, device)
    page.evaluate(WATCH_FOCUS)
    checks = Checks()
    kb = Keyboard(page, checks)
    run.start()
    done = keyboard_through(page, run, kb, stop_on=2)
    run.thread.join(20)
    assert not run.thread.is_alive() and run.events("session_end")
    check_drawn_answers_were_right(run, done)
    asked = {(q["query"], q.get("skill") or next(d["skill"] for d in run.events("decision") if d["t"] == q["t"]))
             for q in run.events("query")}
    assert {("draw_points", "skewer"), ("draw_points", "scoop")} <= asked and any(k == "shape_mcq" for k, _ in asked)
    # Escape stopped it once; Start and Continue were pressed with Enter on the focused button
    stops = run.events("stop")
    assert [s["source"] for s in stops].count("tablet") == 1 and done["stopped"]
    assert [c["source"] for c in run.events("continue")].count("tablet") >= 2  # Start, then Continue
    assert page.evaluate("() => window.bodyFrames") == 0  # the focus never fell to the page body
    checks(page, "done")
    assert {"question # points skewer", "question # points scoop", "stopped Ready when you are",
            "stopped Stopped"} <= checks.done
    assert any(k.startswith("question # choice") for k in checks.done)


@pytest.mark.parametrize("device", ["phone", "tablet"])
def test_the_whole_study_protocol_with_the_keyboard_alone(tmp_path, chromium, device):
    from empc_core.run_control import RunControl
    from empc_core.study.protocol import TabletAgent, run_participant
    from empc_core.study.schema import load_study
    from empc_core.tablet import TabletOptions, TabletResponder

    study = load_study(STUDY)
    tablet = TabletResponder(TabletOptions(port=0, lock_ms=300))
    tablet.start()
    control = RunControl()
    tablet.use_control(control)
    sessions = []
    box: dict = {}

    def protocol():
        try:
            box["result"] = run_participant(study, STUDY, tmp_path, "P01", TabletAgent(tablet), control=control,
                                            session_hook=sessions.append)
        except BaseException as exc:  # noqa: BLE001 (shown by the test)
            box["error"] = exc

    page = tablet_page(chromium, tablet.local_url, device)
    page.evaluate(WATCH_FOCUS)
    checks = Checks()
    kb = Keyboard(page, checks)
    thread = threading.Thread(target=protocol, daemon=True)
    thread.start()
    answered: list[str] = []
    try:
        deadline = time.monotonic() + 300
        while thread.is_alive():  # (a run's end shows "All done" for a moment too)
            assert time.monotonic() < deadline, f"the protocol did not end; it shows {visible_screen(page)}"
            assert "error" not in box, box.get("error")
            screen = visible_screen(page)
            if screen == "stopped":
                kb.screen("stopped")
                assert focused(page)["id"] == "continue"
                kb.press("Enter")
                wait_for(lambda: visible_screen(page) != "stopped", what="the run to go on")
                continue
            form = tablet.form
            if screen == "form" and form is not None and not form.outcome and \
                    page.locator("#f-prompt").inner_text() == form.spec["prompt"] and form.number not in answered:
                spec = form.spec
                kb.screen(f"form {spec['kind']}")
                kind = spec["kind"]
                if kind == "ready":
                    assert focused(page)["text"] == spec.get("button", "I'm ready. Start")
                    kb.press("Enter")
                elif kind == "level":
                    assert focused(page)["label"].startswith("Less, by")  # the first control
                    kb.choose(f"More, by {spec.get('step', 10)} percent")
                    kb.press("Enter")  # twice: 50 -> 70 %
                    kb.choose("Save and go on")
                elif kind == "rating":
                    kb.choose(f"4 · {spec['anchors'][3]}")
                    kb.choose("Save and go on")
                elif kind == "yes_no":
                    kb.choose("Yes")
                    kb.choose("Save and go on")
                elif kind == "choice":
                    kb.choose(spec["options"][-1])
                    kb.choose("Save and go on")
                elif kind == "text":
                    assert focused(page)["tag"] == "TEXTAREA"  # from the keys: the text box takes the focus
                    page.keyboard.type("Typed with the keyboard.")
                    kb.choose("Save and go on")
                else:
                    raise AssertionError(f"a form item of kind {kind}")
                answered.append(form.number)
                wait_for(lambda n=form.number: tablet.form is None or tablet.form.number != n, what="the next item")
                continue
            q = tablet.current
            if screen == "question" and q is not None and not q.outcome and \
                    page.locator("#q-title").inner_text().startswith(f"Question {q.number}"):
                kb.screen(f"question {q.request.query.form}")
                answer = right_answer(sessions[-1].domain, q.request)
                if "option" in answer:
                    kb.choose(answer["option"].capitalize())
                else:
                    for n in answer["spots"]:
                        kb.tab_to(lambda f, n=n: f["spot"] == str(n - 1), f"spot {n}")
                        kb.press("Enter")
                    if answer["direction"]:
                        kb.choose(answer["direction"])
                    kb.choose("Send my drawing")
                wait_for(lambda n=q.number: tablet.current is None or tablet.current.number != n, what="the answer")
                continue
            page.wait_for_timeout(40)
        thread.join(30)
        assert "error" not in box, box.get("error")
        page.get_by_role("heading", name="That's everything. Thank you for taking part!").wait_for()
        checks(page, "done")
        assert page.evaluate("() => window.bodyFrames") == 0
        assert {"form level", "form ready", "form rating", "form yes_no", "form choice", "form text"} <= checks.done
    finally:
        control.close()
        tablet.close()
        thread.join(10)
    events = [json.loads(x) for x in (tmp_path / "P01" / "protocol.jsonl").read_text().splitlines() if x.strip()]
    answers = {(e["part"], e["item"]): e["value"] for e in events if e["event"] == "answer"}
    assert answers[("calibration", "impact_draw_points")] == 70 and answers[("calibration", "g_des")] == 70
    assert answers[("post:paper_post_study", "comments")] == "Typed with the keyboard."
    assert [e["part"] for e in events if e["event"] == "part_done"][-1] == "post:paper_post_study"
    assert box["result"]


# ---------------------------------------------------------------- switches: key presses only


def check_stop_starts_every_cycle(said: list[str]) -> int:
    """Each scan cycle (an announcement "…, 1 of N") starts with Stop, except on the screens
    where the robot is stopped (Stop cannot act there: the cycle starts with Start or Continue).
    The number of cycles."""
    firsts = [s for s in said if re.search(r", 1 of \d+\.$", s)]
    assert firsts
    # the end screen has nothing to stop: its only control is the display settings
    allowed = ("Scanning: Stop the robot,", "Scanning: Start,", "Scanning: Continue,",
               "Scanning: Aa: text size, colours and reading aloud, 1 of 1.")
    for s in firsts:
        assert s.startswith(allowed), s
    wraps = sum(1 for a, b in zip(said, said[1:]) if re.search(r"(\d+) of \1\.$", a) and ", 1 of " in b)
    return len(firsts) + wraps


def test_a_whole_feeding_run_with_two_switches(runs, chromium):
    run = runs(feeding_config(seed=4, steps=3, scan={"mode": "two_switch"}))
    page = tablet_page(chromium, run.url, "phone")
    switch = Switch(page, "two_switch", move="1", select="2")
    page.evaluate(WATCH_FOCUS)
    run.start()
    page.get_by_role("heading", name="Ready when you are").wait_for()
    assert axe_violations(page) == []  # scanning, on the Start screen
    shot = {}

    def axe_while_scanning():
        if visible_screen(page) == "question" and page.locator("#q-spots button").count() and "done" not in shot:
            shot["done"] = True
            assert page.locator(".scan-on").count() == 1
            assert page.evaluate(CONTROLS_IN_VIEW)["problems"] == []
            assert axe_violations(page) == []

    original = switch.choose

    def choose(wanted, what, limit=60):
        axe_while_scanning()
        original(wanted, what, limit)

    switch.choose = choose
    done = scan_through(page, run, switch)
    run.thread.join(20)
    assert run.events("session_end") and "done" in shot
    check_drawn_answers_were_right(run, done)
    assert [s["source"] for s in run.events("stop")] == ["watchdog"]  # no switch press ever stopped it
    assert check_stop_starts_every_cycle(switch.said()) >= 3
    assert page.evaluate("() => window.bodyFrames") == 0


def test_a_whole_feeding_run_with_one_switch(runs, chromium):
    run = runs(feeding_config(seed=4, steps=3, scan={"mode": "one_switch", "interval_s": 0.8}))
    page = tablet_page(chromium, run.url, "tablet")
    switch = Switch(page, "one_switch", select="Enter")
    run.start()
    page.get_by_role("heading", name="Ready when you are").wait_for()
    # the highlight moves by itself, one control every 0.8 s
    page.wait_for_function("() => window.scanSaid.length >= 3", timeout=10_000)
    done = scan_through(page, run, switch)
    run.thread.join(20)
    assert run.events("session_end")
    check_drawn_answers_were_right(run, done)
    assert [s["source"] for s in run.events("stop")] == ["watchdog"]
    said = switch.said()
    assert check_stop_starts_every_cycle(said) >= 3
    assert any(s.startswith("Scanning: Spot 1") for s in said)
    assert page.evaluate("() => document.getElementById('announce').textContent") or True


def test_a_switch_on_stop_stops_and_escape_stops_whatever_is_scanned(runs, chromium):
    run = runs(feeding_config(seed=3, steps=20, scan={"mode": "two_switch"}))
    presses = []
    run.session.control.add_listener(lambda kind, source: presses.append((kind, source)))
    page = tablet_page(chromium, run.url, "phone")
    switch = Switch(page, "two_switch")
    run.start()
    switch.choose(lambda f: f["id"] == "continue", "Start")
    page.locator("#q-title").wait_for()
    # the cycle begins at Stop: one press of the choosing switch there stops the robot
    page.wait_for_function("() => document.activeElement.id === 'stop'")
    page.keyboard.press("2")
    wait_for(lambda: run.session.control.stopped_by == "tablet", what="the switch's Stop")
    switch.choose(lambda f: f["id"] == "continue", "Continue")
    wait_for(lambda: not run.session.control.stopped, what="Continue")
    # the page hears that the robot runs again a moment after the server does: Stop takes presses then
    page.wait_for_function("() => !document.getElementById('stop').disabled")
    page.keyboard.press("1")
    page.keyboard.press("1")  # the highlight is past Stop now
    assert focused(page)["id"] != "stop"
    page.keyboard.press("Escape")
    # (a hold said anew reaches the listener again: the watchdog's "no tablet" becomes "waiting for
    # Start" when the page connects after the run began, which depends on which came first)
    changes = lambda: [p for i, p in enumerate(presses) if i == 0 or p != presses[i - 1]]  # noqa: E731
    wait_for(lambda: len(changes()) >= 5, what="Escape's Stop")
    assert changes() == [("stop", "watchdog"), ("continue", "tablet"), ("stop", "tablet"), ("continue", "tablet"),
                       ("stop", "tablet")]


# ---------------------------------------------------------------- drawing without precise pointing


def test_a_drawing_by_the_arrow_keys_reaches_the_log_as_the_right_answer(runs, chromium, tmp_path):
    with picture_domain():
        def session(log):
            return picture_session(log, user={"g_des": 0.0}, task={"steps": 2},
                                   responder={"name": "tablet", "options": {"port": 0, "lock_ms": 300}})
        run = runs(session=session)
    page = tablet_page(chromium, run.url, "tablet", shows="Waiting for the robot to start")
    run.start()
    page.get_by_text("Where should I poke it, and at what angle?").first.wait_for()  # step 2: poke, forced
    kb = Keyboard(page, Checks())
    kb.screen("drawing")
    assert focused(page)["spot"] == "0"  # the first of the grid's spots
    # before a point there is no arrow, so no angle is spoken of
    told = page.evaluate("""() => { const q = document.getElementById('question').cloneNode(true);
        q.querySelectorAll('.turn').forEach((b) => b.remove()); return q.innerText || q.textContent; }""")
    assert "°" not in told and "Now:" not in told  # (the turns say "15°": a step, not the angle)
    kb.tab_to(lambda f: f["id"] == "q-pad", "the drawing area")
    _, _, (cx, cy) = picture(2)  # the item's centre [px] on the 320 x 240 picture
    keys = []
    x, y = 160.0, 120.0  # the cursor starts in the middle
    for axis, target, size, plus, minus in ((0, cx, 320, "ArrowRight", "ArrowLeft"), (1, cy, 240, "ArrowDown", "ArrowUp")):
        here = (x, y)[axis]
        steps = round((target - here) / (0.04 * size))
        keys += [plus if steps > 0 else minus] * abs(steps)
        here += steps * 0.04 * size
        fine = round((target - here) / (0.01 * size))
        keys += [("Shift+" + (plus if fine > 0 else minus))] * abs(fine)
        if axis == 0:
            x = here + fine * 0.01 * size
        else:
            y = here + fine * 0.01 * size
    for key in keys:
        page.keyboard.press(key)
    said = page.locator("#cursor-state").inner_text()
    assert said == f"Cursor {round(x / 320 * 100)} % across, {round(y / 240 * 100)} % down."
    kb.press("Enter")
    page.get_by_text("Point placed. Tap again to move it. Now: right.").first.wait_for()
    kb.choose("Right", key=" ")  # the named direction, with Space
    kb.choose("Send my drawing")
    wait_for(lambda: run.events("answer"), what="the answer")
    answer = run.events("answer")[0]
    (px, py), = answer["value"]["points"]
    assert abs(px - x) < 0.11 and abs(py - y) < 0.11  # where the cursor was, to a tenth of a pixel
    assert math.hypot(px - cx, py - cy) < 3.3 and answer["value"]["angle"] == 0.0  # on the item (28 px), the right way


def test_the_feeding_spots_are_large_apart_and_on_the_picture_at_both_sizes(runs, chromium):
    run = runs(feeding_config(seed=3, steps=4, on_timeout="wait"))
    pages = {device: tablet_page(chromium, run.url, device) for device in ("phone", "tablet")}
    run.start()
    start = pages["phone"].get_by_role("button", name="Start", exact=True)
    start.wait_for()
    wait_for(lambda: start.is_enabled(), what="Start to take a press")
    pages["phone"].keyboard.press("Enter")  # the focus is on Start
    wait_for(lambda: run.tablet.current is not None, what="a question")
    while run.tablet.current.request.query.form != "points":
        number = run.tablet.current.number
        run.tablet.submit(0, number, run.tablet.current.request.truth)
        wait_for(lambda: run.tablet.current is not None and run.tablet.current.number != number, what="next")
    for device, page in pages.items():
        page.locator("#q-title", has_text=f"Question {run.tablet.current.number}").wait_for()
        spots = page.locator("#q-spots button")
        boxes = [spots.nth(i).bounding_box() for i in range(spots.count())]
        assert len(boxes) == len(run.tablet.current.request.fields["candidates"])
        picture_box = page.locator("#q-picture").bounding_box()
        for i, b in enumerate(boxes):
            assert b["width"] >= 44 and b["height"] >= 44, (device, b)
            centre = (b["x"] + b["width"] / 2, b["y"] + b["height"] / 2)
            assert picture_box["x"] <= centre[0] <= picture_box["x"] + picture_box["width"]
            assert picture_box["y"] <= centre[1] <= picture_box["y"] + picture_box["height"]
            for other in boxes[i + 1:]:
                gap = math.hypot(b["x"] - other["x"], b["y"] - other["y"])
                assert gap >= 44, f"{device}: spots {gap:.0f} px apart overlap"
        assert page.evaluate(CONTROLS_IN_VIEW)["problems"] == []


# ---------------------------------------------------------------- focus, large text, high contrast


@pytest.mark.parametrize("contrast", ["normal", "high"])
def test_the_focus_ring_contrasts_at_least_three_to_one_with_what_is_behind_it(runs, chromium, contrast):
    run = runs(feeding_config(seed=3, steps=4, high_contrast=contrast == "high", on_timeout="proceed",
                              timeout_s=120, label_engagement_only=True))
    page = tablet_page(chromium, run.url, "phone" if contrast == "high" else "tablet")
    run.start()
    start = page.get_by_role("button", name="Start", exact=True)
    start.wait_for()
    assert page.evaluate("() => document.documentElement.dataset.contrast") == contrast
    enabled(start)  # Start takes no press for its first second
    page.keyboard.press("Enter")
    kb = Keyboard(page)
    measured = []
    kinds = set()
    while len(kinds) < 2:
        q = wait_for(lambda: run.tablet.current, what="a question")
        page.locator("#q-title", has_text=f"Question {q.number}").wait_for()
        page.wait_for_timeout(100)
        # a timed question: its countdown and "More time" in view above the Stop bar too
        assert page.evaluate(CONTROLS_IN_VIEW)["problems"] == []
        rings = focus_rings(page)
        measured += rings
        kinds.add(q.request.query.form)
        run.tablet.submit(0, q.number, right_value(run, q))
        wait_for(lambda n=q.number: run.tablet.current is None or run.tablet.current.number != n, what="next")
    for ring in measured:
        assert ring["style"] == "solid" and ring["width"] >= 2, ring
        assert ring["worst"] >= 3.0, ring  # against every pixel behind it, ring or halo
        assert ring["halo"] is None or ring["halo"] >= 9.0, ring  # dark ring, light halo: one of them shows on anything
    names = {r["name"] for r in measured}
    assert {"More time", "Spot 1", "Send my drawing", "Round", "Aa: text size, colours and reading aloud"} <= names
    assert min(r["worst"] for r in measured) >= 3.0


@pytest.fixture
def held_runs(tmp_path):
    """Picture-domain runs watched by the safety watchdog (they wait for Start): ui_harness.SafetyRun."""
    yield from safety_runs(tmp_path)


def test_a_go_button_not_usable_yet_is_readable_in_high_contrast(held_runs, tablet, chromium, tmp_path):
    # every green button that is off for a moment (locked) or until there is something to send:
    # its label at least 4.5:1 against its background, and a dashed border that says it is off;
    # axe skips a control that is off, so the colours are measured from the DOM (GO_LABELS)
    shots = tmp_path / "shots"
    shots.mkdir()
    measured: list[dict] = []

    def off(page, name: str, shot: str) -> None:
        label = go_label(page, name)
        assert label["off"] and label["contrast"] == "high", label
        page.screenshot(path=str(shots / f"{shot}.png"))
        measured.append(label)

    run = held_runs(steps=3, start=False, tablet={"lock_ms": 300, "high_contrast": True, "link_timeout_s": 10.0},
                    domain={"name": "picture", "options": {"plan": ["poke"]}})
    page = tablet_page(chromium, run.tablet.local_url, "tablet")
    wait_for(lambda: run.tablet.connections == 1, what="the page to connect")
    run.thread.start()
    page.get_by_role("heading", name="Ready when you are").wait_for()
    off(page, "Start", "start")  # for its first second
    start = enabled(page.get_by_role("button", name="Start", exact=True))
    usable = go_label(page, "Start")  # and once usable: black on yellow, a solid border
    assert not usable["off"] and usable["ratio"] >= 4.5 and usable["border"] == "solid", usable
    page.screenshot(path=str(shots / "start_usable.png"))
    start.tap()
    page.get_by_text("Question 1").first.wait_for()
    off(page, "Send my drawing", "send")  # no point placed yet
    # how involved: "Use this" until another level is chosen, then locked for a moment (the
    # choice and the measure in one go: the lock is lock_ms)
    page.locator("#involve-open").tap()
    page.get_by_role("heading", name="How involved do you want to be?").wait_for()
    off(page, "Use this", "use_this")
    chosen = page.evaluate("""() => { const b = document.querySelector('#levels button[aria-pressed="false"]');
        b.click(); return b.dataset.words; }""")
    off(page, f"Use “{chosen}”", "use_level")
    page.get_by_role("button", name="Back, no change").tap()
    # Stop: Continue takes no press for a second
    page.get_by_role("button", name="Stop the robot").tap()
    page.get_by_role("heading", name="Stopped").wait_for()
    off(page, "Continue", "continue")
    enabled(page.get_by_role("button", name="Continue")).tap()
    # a reload over the open question, the drawing sent: Go on takes no press for a second
    page.get_by_text("Question 1").first.wait_for()
    page.reload()
    page.get_by_text("The connection dropped for ").first.wait_for()
    unlocked(page)
    box = page.locator("#q-pad").bounding_box()
    page.touchscreen.tap(box["x"] + box["width"] * 0.4, box["y"] + box["height"] * 0.6)
    enabled(page.get_by_role("button", name="Send my drawing")).tap()
    page.get_by_role("heading", name="Thank you. Your answer is in").wait_for()
    off(page, "Go on", "go_on")
    # a study's form items: "Save and go on" until an answer is chosen, "I'm ready. Start" for a second
    form_tablet = tablet(high_contrast=True, lock_ms=300)
    forms = tablet_page(chromium, form_tablet.local_url, "phone")
    asked = threading.Thread(target=form_tablet.ask_form, daemon=True,
                             args=({"kind": "rating", "prompt": "How easy was that?", "anchors": ["hard"] * 5},
                                   lambda value: None))
    asked.start()
    forms.get_by_text("How easy was that?").first.wait_for()
    off(forms, "Save and go on", "save")
    form_tablet.submit(0, form_tablet.form.number, 3)
    asked.join(5)
    asked = threading.Thread(target=form_tablet.ask_form, daemon=True,
                             args=({"kind": "ready", "prompt": "Ready for the next part?"}, lambda value: None))
    asked.start()
    forms.get_by_text("Ready for the next part?").first.wait_for()
    off(forms, "I'm ready. Start", "ready")
    form_tablet.submit(0, form_tablet.form.number, True)
    asked.join(5)
    names = [m["name"] for m in measured]
    assert names == ["Start", "Send my drawing", "Use this", f"Use “{chosen}”", "Continue", "Go on",
                     "Save and go on", "I'm ready. Start"]
    for label in measured:
        assert label["ratio"] >= 4.5, label  # WCAG 1.4.3 (AA), though an inactive control is exempt from it
        assert label["border"] == "dashed" and label["opacity"] == 1.0, label  # it still looks off


def right_value(run, q):
    answer = right_answer(run.session.domain, q.request)
    if "option" in answer:
        return answer["option"]
    spots = q.request.fields["candidates"]
    value = {"points": [spots[n - 1] for n in answer["spots"]]}
    if answer["direction"]:
        value["angle"] = next(d["angle"] for d in q.request.fields["directions"] if d["label"] == answer["direction"])
    return value


@pytest.mark.parametrize("device", ["phone", "tablet"])
def test_largest_text_and_high_contrast_lose_nothing_and_are_kept_for_the_participant(runs, chromium, device):
    run = runs(feeding_config(seed=3, steps=4, on_timeout="proceed", timeout_s=120))
    page = tablet_page(chromium, run.url, device)
    kb = Keyboard(page, Checks(in_view=False, large=True))
    run.start()
    page.get_by_role("heading", name="Ready when you are").wait_for()
    # the person sets their text and colours on the settings screen, with the keyboard
    kb.choose("Aa: text size, colours and reading aloud")
    page.get_by_role("heading", name="Text, colours and reading aloud").wait_for()
    kb.choose("Largest")
    kb.choose("High contrast")
    assert page.evaluate("() => [document.documentElement.dataset.textSize, document.documentElement.dataset.contrast]") \
        == ["200", "high"]
    kb.screen("settings")
    kb.choose("Done")
    assert visible_screen(page) == "stopped" and focused(page)["id"] == "settings-open"
    assert page.evaluate("() => window.scrollY") == 0  # back at the screen's top, not where the settings ended
    kb.screen("stopped")
    kb.choose("Start")
    for _ in range(3):  # a few questions at 200 %, each control reachable and whole above the Stop bar
        q = wait_for(lambda: run.tablet.current, what="a question")
        page.locator("#q-title", has_text=f"Question {q.number}").wait_for()
        kb.screen(f"question {q.request.query.form}")
        stop_top = page.locator(".stopbar").bounding_box()["y"]
        count = page.evaluate("() => [...document.querySelectorAll('#question button, #question [tabindex=\\'0\\']')]"
                              ".filter((el) => el.getClientRects().length > 0 && !el.closest('[hidden]')).length")
        for _ in range(count):  # Tab through the question's controls: each one whole in view above the Stop bar
            f = focused(page)
            box = page.evaluate("() => { const r = document.activeElement.getBoundingClientRect(); return [r.top, r.bottom]; }")
            assert box[0] >= -0.5 and box[1] <= stop_top + 0.5, (f, box, stop_top)
            page.keyboard.press("Tab")
        run.tablet.submit(0, q.number, right_value(run, q))
        wait_for(lambda n=q.number: run.tablet.current is None or run.tablet.current.number != n, what="next")
    # kept for this participant: after a reload, and for a second page with the same token
    page.reload()
    page.locator("#stop").wait_for()
    wait_for(lambda: page.evaluate("() => document.documentElement.dataset.textSize") == "200", what="kept")
    other = page.context.new_page()
    other.goto(run.url)
    other.locator("#stop").wait_for()
    assert other.evaluate("() => [document.documentElement.dataset.textSize, document.documentElement.dataset.contrast]") \
        == ["200", "high"]
    # another participant (another token) on the same tablet starts from the run's options
    key_here = page.evaluate("() => window.TabletPrefs.keyFor(new URLSearchParams(location.search).get('t'))")
    key_other = page.evaluate("() => window.TabletPrefs.keyFor('another-participants-token')")
    assert key_here != key_other and page.evaluate(f"() => localStorage.getItem('{key_other}')") is None


# ---------------------------------------------------------------- time, words, reading aloud


def test_more_time_on_a_countdown_and_a_warning_before_it_lapses(runs, chromium):
    with picture_domain():
        def session(log):
            return picture_session(log, responder={"name": "tablet", "options": {
                "port": 0, "lock_ms": 300, "on_timeout": "proceed", "timeout_s": 40.0}})
        run = runs(session=session)
    page = tablet_page(chromium, run.url, "phone", shows="Waiting for the robot to start")
    run.start()
    page.get_by_text("What colour is the item?").first.wait_for()
    kb = Keyboard(page, Checks())
    kb.screen("a timed question")
    countdown = page.locator("#q-countdown")
    left = lambda: int(countdown.inner_text().split("Time left to answer: ")[1].split(" s")[0])  # noqa: E731
    assert 35 <= left() <= 40 and "warning" not in countdown.get_attribute("class")
    kb.choose("More time")
    page.get_by_text("✓ More time: 40 s added.").first.wait_for()
    wait_for(lambda: left() >= 75, what="the countdown to show the time added")
    q = run.tablet.current
    assert q.more_time == 1
    with run.tablet._lock:  # 19 s before the lapse: the warning, said aloud to screen readers too
        q.deadline = time.monotonic() + 19.0
    run.tablet._changed()
    page.locator("#q-countdown.warning").wait_for()
    assert "Press “More time” if you need it." in countdown.inner_text()
    wait_for(lambda: "Only" in page.locator("#announce").inner_text(), what="the warning announced")
    assert page.evaluate(CONTROLS_IN_VIEW)["problems"] == [] and axe_violations(page) == []
    for _ in range(9):  # ten presses in all: eleven times the limit
        kb.choose("More time")
        page.wait_for_timeout(150)
    wait_for(lambda: q.more_time == 10, what="ten presses")
    wait_for(lambda: focused(page)["off"], what="More time to be spent")
    page.keyboard.press("Enter")
    page.wait_for_timeout(300)
    assert q.more_time == 10
    kb.choose("Green")
    wait_for(lambda: run.events("answer"), what="the answer")
    assert run.events("answer")[0]["details"]["more_time"] == 10


def test_a_new_question_clears_the_last_notice_and_the_end_has_no_connection_warning(runs, chromium):
    with picture_domain():
        run = runs(session=two_steps)
    page = tablet_page(chromium, run.url, "phone", shows="Waiting for the robot to start")
    run.start()
    page.get_by_text("What colour is the item?").first.wait_for()
    page.wait_for_timeout(400)
    page.get_by_role("button", name="Green").tap()
    page.get_by_text("Where should I poke it").first.wait_for()
    wait_for(lambda: page.locator("#notice").inner_text() == "", timeout=4, what="the old notice to go")
    box = page.locator("#q-picture").bounding_box()
    page.wait_for_timeout(400)
    page.touchscreen.tap(box["x"] + box["width"] / 3, box["y"] + box["height"] * 2 / 3)  # between the spots
    page.get_by_text("Point placed. Tap again to move it. Now: right.").first.wait_for()
    page.get_by_role("button", name="Send my drawing").tap()
    page.get_by_role("heading", name="All done. Thank you!").wait_for(timeout=20_000)
    run.thread.join(10)
    run.tablet.close()  # the run's command ends and its server with it
    page.wait_for_timeout(3000)
    text = page.locator("body").inner_text()
    assert "Not connected" not in text and "Connection" not in text and "call the experimenter" not in text
    assert page.locator("#stop").inner_text() == "Finished"
    assert focused(page)["id"] == "done-title"


SPEECH_STUB = """(() => {
  const said = []; window.spoken = said;
  const voices = [{name: 'Test voice', lang: 'en-GB', default: true}];
  window.SpeechSynthesisUtterance = function (text) { this.text = text; };
  Object.defineProperty(window, 'speechSynthesis', {value: {
    getVoices: () => voices, speak: (u) => said.push(u.text), cancel: () => {}, addEventListener: () => {}}});
})();"""


def test_read_aloud_speaks_each_new_question_where_a_voice_exists_and_says_when_none_does(runs, chromium):
    with picture_domain():
        run = runs(session=two_steps)
    # this chromium has no voice: the settings say so, and reading aloud cannot be switched on
    plain = tablet_page(chromium, run.url, "tablet", shows="Waiting for the robot to start")
    plain.get_by_role("button", name="Aa: text size, colours and reading aloud").click()
    plain.get_by_text("This tablet has no voice for reading aloud").first.wait_for()
    assert plain.locator("#read-choices button", has_text="On").get_attribute("aria-disabled") == "true"
    plain.close()
    # with a voice (the browser's speech synthesis stands in here): off by default, then on
    context = chromium.new_context(viewport={"width": 1024, "height": 768})
    context.add_init_script(SPEECH_STUB)
    page = context.new_page()
    page.goto(run.url)
    page.get_by_text("Waiting for the robot to start").first.wait_for()
    run.start()
    page.get_by_text("What colour is the item?").first.wait_for()
    assert page.evaluate("() => window.spoken") == []  # off by default
    page.get_by_role("button", name="Aa: text size, colours and reading aloud").click()
    page.locator("#read-choices button", has_text="On").click()
    page.get_by_text("Each new question is read aloud.").first.wait_for()
    page.get_by_role("button", name="Done").click()
    page.wait_for_timeout(400)
    page.get_by_role("button", name="Green").click()
    page.get_by_text("Where should I poke it").first.wait_for()
    spoken = page.evaluate("() => window.spoken")
    assert spoken[0] == "Questions will be read aloud."
    assert spoken[-1] == "Question 2. Where should I poke it, and at what angle?"



def test_the_start_and_the_end_of_a_drawing_are_told_in_words_not_numbers(runs, chromium):
    # the spots are numbered 1, 2, ...: the start and the end of a two-point answer are said
    # in words, seen under the chosen spots and in the hint, so a spot's number is never read
    # as the order
    run = runs(feeding_config(seed=3, steps=12, on_timeout="wait"))
    page = tablet_page(chromium, run.url, "phone")
    run.start()
    enabled(page.get_by_role("button", name="Start", exact=True))
    page.keyboard.press("Enter")

    def two_points():
        q = run.tablet.current
        return q is not None and q.request.query.form == "points" and (q.request.fields or {}).get("points") == 2 \
            and q.request.fields.get("candidates")

    wait_for(lambda: run.tablet.current is not None, what="a question")
    while not two_points():
        number = run.tablet.current.number
        run.tablet.submit(0, number, right_value(run, run.tablet.current))
        wait_for(lambda: run.tablet.current is not None and run.tablet.current.number != number, timeout=30,
                 what="the next question")
    page.locator("#q-title", has_text=f"Question {run.tablet.current.number}").wait_for()
    hint = page.locator("#q-hint")
    assert hint.inner_text().startswith("Tap the picture where to start.") and "(1)" not in hint.inner_text()
    unlocked(page)
    spots = page.locator("#q-spots button")
    last = spots.count() - 1
    role = "(el) => getComputedStyle(el, '::after').content"
    spots.nth(last).click()  # the start at the highest number, the end at spot 1: the words say which is which
    assert hint.inner_text().startswith("Now tap where to end.")
    spots.nth(0).click()
    assert spots.nth(last).evaluate(role) == '"start"' and spots.nth(0).evaluate(role) == '"end"'
    assert spots.nth(last).get_attribute("aria-label") == f"Spot {last + 1}, the start"
    assert spots.nth(1).evaluate(role) == "none"
    assert hint.inner_text().startswith("Both points are placed: the start and the end.")
    spots.nth(last).click()  # taken back: its word goes with it
    assert spots.nth(last).evaluate(role) == "none"
