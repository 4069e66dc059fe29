"""Test tooling for a person who cannot tap precisely: checks measured in the page (every
control in view above the Stop bar, the focus ring's contrast, large text without loss), a
keyboard user and a switch user who work the tablet with key presses only, and a feeding run
answered on the tablet.

Used by ``tests/viz/test_access_browser.py``.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ui_harness import SessionRun, wait_for

ROOT = Path(__file__).resolve().parents[2]

# Every control of the screen on show (its section, the header's openers) inside the viewport and
# above the Stop bar, with the page not scrolled.
CONTROLS_IN_VIEW = """() => {
  const seen = (el) => el.getClientRects().length > 0 && !el.closest('[hidden]');
  const stop = document.querySelector('.stopbar').getBoundingClientRect();
  const section = [...document.querySelectorAll('main > section')].find((s) => !s.hidden);
  const controls = [...(section ? section.querySelectorAll('button, textarea, [tabindex="0"]') : []),
                    ...document.querySelectorAll('header button')].filter(seen);
  const problems = [];
  if (window.scrollY > 0.5) problems.push(`the page is scrolled by ${window.scrollY} px`);
  for (const c of controls) {
    const r = c.getBoundingClientRect();
    const name = (c.getAttribute('aria-label') || c.textContent || c.id).trim().slice(0, 40);
    if (r.top < -0.5 || r.left < -0.5 || r.right > innerWidth + 0.5) problems.push(`${name} is off the screen`);
    if (r.bottom > stop.top + 0.5) problems.push(`${name} (bottom ${Math.round(r.bottom)}) is under the Stop bar (${Math.round(stop.top)})`);
  }
  return {screen: section ? section.id : null, controls: controls.length, problems};
}"""

# The contrast of the focus ring around the focused control, measured from the DOM: the ring's
# colour against what lies behind it (its ancestors' backgrounds, or the picture's pixels for a
# control on the picture), and against its halo. Contrast as WCAG defines it.
FOCUS_CONTRAST = """() => {
  const el = document.activeElement;
  const parse = (c) => { const m = /rgba?\\(([^)]+)\\)/.exec(c || ''); if (!m) return null;
    const p = m[1].split(/[ ,\\/]+/).filter(Boolean).map(Number); return [p[0], p[1], p[2], p.length > 3 ? p[3] : 1]; };
  const lin = (v) => { v /= 255; return v <= 0.03928 ? v / 12.92 : Math.pow((v + 0.055) / 1.055, 2.4); };
  const lum = (c) => 0.2126 * lin(c[0]) + 0.7152 * lin(c[1]) + 0.0722 * lin(c[2]);
  const ratio = (a, b) => { const [x, y] = [lum(a), lum(b)].sort((p, q) => q - p); return (x + 0.05) / (y + 0.05); };
  const behind = (node) => {
    const layers = [];
    for (let n = node.parentElement; n; n = n.parentElement) {
      const c = parse(getComputedStyle(n).backgroundColor);
      if (c && c[3] > 0) { layers.push(c); if (c[3] >= 1) break; }
    }
    let color = [255, 255, 255];
    for (const c of layers.reverse()) color = color.map((v, i) => c[i] * c[3] + v * (1 - c[3]));
    return [color];
  };
  const onPicture = (node) => {
    // the picture's pixels where the ring is drawn: 24 samples around the control
    const img = document.getElementById('q-img');
    const canvas = document.createElement('canvas');
    canvas.width = img.naturalWidth; canvas.height = img.naturalHeight;
    const ctx = canvas.getContext('2d'); ctx.drawImage(img, 0, 0);
    const box = img.getBoundingClientRect(), r = node.getBoundingClientRect(), s = getComputedStyle(node);
    const out = parseFloat(s.outlineOffset) + parseFloat(s.outlineWidth) / 2;
    const inset = out < 0;
    const samples = [];
    for (let k = 0; k < 24; k++) {
      const a = 2 * Math.PI * k / 24;
      let x, y;
      if (inset) {  // an inset ring follows the control's edge inside it
        const t = k / 24, w = r.width + 2 * out, h = r.height + 2 * out;
        const per = 2 * (w + h), d = t * per;
        [x, y] = d < w ? [r.left - out + d, r.top - out] : d < w + h ? [r.right + out, r.top - out + (d - w)]
          : d < 2 * w + h ? [r.right + out - (d - w - h), r.bottom + out] : [r.left - out, r.bottom + out - (d - 2 * w - h)];
      } else {
        const rx = r.width / 2 + out, ry = r.height / 2 + out;
        x = r.left + r.width / 2 + rx * Math.cos(a); y = r.top + r.height / 2 + ry * Math.sin(a);
      }
      const px = Math.min(canvas.width - 1, Math.max(0, Math.floor((x - box.left) / box.width * canvas.width)));
      const py = Math.min(canvas.height - 1, Math.max(0, Math.floor((y - box.top) / box.height * canvas.height)));
      const d = ctx.getImageData(px, py, 1, 1).data;
      samples.push([d[0], d[1], d[2]]);
    }
    return samples;
  };
  const s = getComputedStyle(el);
  const ring = parse(s.outlineColor);
  const halo = parse((/rgba?\\([^)]+\\)/.exec(s.boxShadow) || [null])[0]);
  const backs = el.closest('#q-picture') ? onPicture(el) : behind(el);
  const worst = Math.min(...backs.map((b) => Math.max(ratio(ring, b), halo ? ratio(halo, b) : 0)));
  return {name: (el.getAttribute('aria-label') || el.textContent || el.id || el.tagName).trim().slice(0, 40),
          style: s.outlineStyle, width: parseFloat(s.outlineWidth), ring: ratio(ring, backs[0]),
          halo: halo ? ratio(ring, halo) : null, worst, body: el === document.body};
}"""

# The label of every green ("go") button on screen against its own background, measured from
# the DOM: its colour and its background as computed (the button's background over its
# ancestors'), their contrast as WCAG defines it, whether it is off (aria-disabled or disabled)
# and its border's style. axe skips a control that is off, so its label is measured here.
GO_LABELS = """() => {
  const parse = (c) => { const m = /rgba?\\(([^)]+)\\)/.exec(c || ''); if (!m) return null;
    const p = m[1].split(/[ ,\\/]+/).filter(Boolean).map(Number); return [p[0], p[1], p[2], p.length > 3 ? p[3] : 1]; };
  const lin = (v) => { v /= 255; return v <= 0.03928 ? v / 12.92 : Math.pow((v + 0.055) / 1.055, 2.4); };
  const lum = (c) => 0.2126 * lin(c[0]) + 0.7152 * lin(c[1]) + 0.0722 * lin(c[2]);
  const ratio = (a, b) => { const [x, y] = [lum(a), lum(b)].sort((p, q) => q - p); return (x + 0.05) / (y + 0.05); };
  const over = (top, under) => under.map((v, i) => top[i] * top[3] + v * (1 - top[3]));
  const seen = (el) => el.getClientRects().length > 0 && !el.closest('[hidden]');
  const behind = (node) => {
    const layers = [];
    for (let n = node; n; n = n.parentElement) {
      const c = parse(getComputedStyle(n).backgroundColor);
      if (c && c[3] > 0) { layers.push(c); if (c[3] >= 1) break; }
    }
    let color = [255, 255, 255];
    for (const c of layers.reverse()) color = over(c, color);
    return color;
  };
  return [...document.querySelectorAll('button.go')].filter(seen).map((b) => {
    const s = getComputedStyle(b), back = behind(b), ink = over(parse(s.color), back);
    return {name: b.textContent.trim(), off: b.getAttribute('aria-disabled') === 'true' || b.disabled,
            color: s.color, background: `rgb(${back.map(Math.round).join(', ')})`, ratio: ratio(ink, back),
            border: s.borderTopStyle, opacity: Number(s.opacity), contrast: document.documentElement.dataset.contrast};
  });
}"""


def go_label(page, name: str) -> dict:
    """The green button ``name`` on screen, measured (:data:`GO_LABELS`)."""
    found = [b for b in page.evaluate(GO_LABELS) if b["name"] == name]
    assert len(found) == 1, (name, page.evaluate(GO_LABELS))
    return found[0]


# Large text without loss of content or function: nothing wider than the screen, no text cut
# off in a box that hides what overflows, every control fits the space above the Stop bar (so
# scrolled to, it is whole there), the Stop bar's words inside it.
LARGE_TEXT_CHECK = """() => {
  const seen = (el) => el.getClientRects().length > 0 && !el.closest('[hidden]');
  const problems = [];
  if (document.documentElement.scrollWidth > innerWidth + 1) problems.push(`the page is ${document.documentElement.scrollWidth} px wide`);
  const stop = document.querySelector('.stopbar').getBoundingClientRect();
  for (const el of document.querySelectorAll('body *')) {
    if (!seen(el) || el.closest('.visually-hidden')) continue;
    const s = getComputedStyle(el);
    const hides = ['hidden', 'clip'].includes(s.overflowY) || ['hidden', 'clip'].includes(s.overflowX);
    if (hides && el.textContent.trim() && (el.scrollHeight > el.clientHeight + 1 || el.scrollWidth > el.clientWidth + 1))
      problems.push(`text cut off in ${el.id || el.className || el.tagName}`);
    if (el.matches('button, textarea') && el.getBoundingClientRect().height > stop.top)
      problems.push(`${el.textContent.trim().slice(0, 30)} is taller than the space above the Stop bar`);
    if (el.matches('button') && (el.scrollWidth > el.clientWidth + 1 || el.scrollHeight > el.clientHeight + 1))
      problems.push(`the words of ${el.textContent.trim().slice(0, 30)} overflow it`);
  }
  return problems;
}"""

FOCUSED = """() => { const a = document.activeElement; return {
  tag: a.tagName, id: a.id, text: (a.textContent || '').trim(), label: a.getAttribute('aria-label') || '',
  off: a.getAttribute('aria-disabled') === 'true', spot: a.dataset ? a.dataset.spot : undefined,
  body: a === document.body, scanning: a.classList.contains('scan-on')}; }"""


# Whether the focus is on the page's last control in Tab order (its first, going back).
AT_END = """(back) => {
  const all = [...document.querySelectorAll('button, textarea, [tabindex="0"]')].filter((el) =>
    el.getClientRects().length > 0 && !el.closest('[hidden]') && !el.disabled);
  return document.activeElement === (back ? all[0] : all[all.length - 1]);
}"""


def focus_rings(page) -> list[dict]:
    """Every control of the screen, focused from the keyboard's side, and its focus ring measured
    (:data:`FOCUS_CONTRAST`)."""
    page.keyboard.press("Shift")  # the last input is a key: a focus shows its ring
    count = page.evaluate("() => (window.focusables = [...document.querySelectorAll('button, [tabindex=\\'0\\']')]"
                          ".filter((el) => el.getClientRects().length > 0 && !el.closest('[hidden]') && !el.disabled))"
                          ".length")
    rings = []
    for i in range(count):
        page.evaluate("(i) => window.focusables[i].focus()", i)
        rings.append(page.evaluate(FOCUS_CONTRAST))
    return rings


def focused(page) -> dict:
    """What has the focus on ``page``: tag, id, text, aria-label, off (aria-disabled), spot."""
    return page.evaluate(FOCUSED)


def name_of(f: dict) -> str:
    return f["label"] or f["text"]


def visible_screen(page) -> str | None:
    return page.evaluate("() => { const s = [...document.querySelectorAll('main > section')].find((x) => !x.hidden);"
                         " return s ? s.id : null; }")


class Keyboard:
    """A person using the keyboard alone: Tab, Shift-Tab, Enter, Space and the arrow keys.
    ``checks(page, what)`` is called on every screen it meets (layout, contrast, axe)."""

    def __init__(self, page, checks: Callable[[Any, str], None] | None = None):
        self.page = page
        self.checks = checks
        self.seen: list[str] = []

    def tab_to(self, wanted: Callable[[dict], bool], what: str, limit: int = 40, back: bool = False) -> dict:
        """Tab until the focused control is ``wanted`` (Shift-Tab first when ``back``); at the
        page's last control (or first, going back) it turns round rather than leave the page.
        The focus never falls to the page body on the way."""
        for _ in range(limit):
            f = focused(self.page)
            assert not f["body"], f"the focus fell to the page while looking for {what}"
            if wanted(f):
                return f
            if self.page.evaluate(AT_END, back):
                back = not back
            self.page.keyboard.press("Shift+Tab" if back else "Tab")
        raise AssertionError(f"{limit} Tabs did not reach {what}; the focus is on {focused(self.page)}")

    def press(self, key: str = "Enter", timeout: float = 10.0) -> None:
        """``key`` on the focused control once it takes presses (its lock over)."""
        wait_for(lambda: not focused(self.page)["off"], timeout=timeout, what=f"{focused(self.page)} to unlock")
        self.page.keyboard.press(key)

    def choose(self, name: str, key: str = "Enter") -> None:
        self.tab_to(lambda f: name_of(f) == name, repr(name))
        self.press(key)

    def screen(self, what: str) -> None:
        if self.checks is not None:
            self.checks(self.page, what)
        self.seen.append(what)


class Switch:
    """A switch user (key presses only): ``two_switch`` presses ``move`` to step the highlight
    and ``select`` to choose; ``one_switch`` waits for the highlight and presses its switch.
    ``highlights`` collects every announcement of the scan (the live region)."""

    def __init__(self, page, mode: str, move: str = "1", select: str = "2"):
        self.page, self.mode, self.move, self.select = page, mode, move, select
        page.evaluate("""() => { window.scanSaid = []; new MutationObserver(() => {
            const t = document.getElementById('scan-state').textContent; if (t) window.scanSaid.push(t); })
            .observe(document.getElementById('scan-state'), {childList: true, characterData: true, subtree: true}); }""")

    def highlighted(self) -> dict:
        return focused(self.page)

    def choose(self, wanted: Callable[[dict], bool], what: str, limit: int = 60) -> None:
        """Bring the highlight to ``wanted`` and choose it (once it takes presses)."""
        if self.mode == "two_switch":
            for _ in range(limit):
                f = self.highlighted()
                if f["scanning"] and wanted(f):
                    break
                self.page.keyboard.press(self.move)
            else:
                raise AssertionError(f"{limit} moves did not reach {what}; highlighted: {self.highlighted()}")
            wait_for(lambda: not self.highlighted()["off"], what=f"{what} to unlock")
            self.page.keyboard.press(self.select)
            return
        # one switch: the highlight moves by itself; press while it is on the control (and unlocked)
        for _ in range(limit * 4):
            self.page.wait_for_function(
                "() => document.activeElement.classList.contains('scan-on')", timeout=15_000)
            f = self.highlighted()
            if wanted(f) and not f["off"]:
                self.page.keyboard.press(self.select)
                return
            self.page.wait_for_timeout(40)
        raise AssertionError(f"the highlight never came to {what}")

    def said(self) -> list[str]:
        return self.page.evaluate("() => window.scanSaid")


# ---------------------------------------------------------------- a feeding run on the tablet


def feeding_config(seed: int = 3, steps: int = 4, **tablet: Any) -> dict:
    """The embodied feeding run of ``configs/feeding.yaml`` answered on the tablet: ``periodic``
    at g_des 1 asks at every step (a shape question or a drawing, drawn by the seed)."""
    from empc_core.config import read_yaml

    data = read_yaml(ROOT / "configs" / "feeding.yaml")
    data.update({"policy": {"name": "periodic"}, "seed": seed,
                 "responder": {"name": "tablet", "options": {"port": 0, **tablet}},
                 "user": {"g_des": 1.0, "tau_w": 0.9}, "task": {"steps": steps, "max_retries": 1},
                 # a participant's run moves the simulated arm in real time: 20 times faster here
                 "driver": {"name": "simulated", "options": {"speed": 20}}})
    return data


def feeding_run(log: Path, config: dict) -> SessionRun:
    """The feeding session of ``config`` (see :func:`feeding_config`) logging to ``log``."""
    from empc_core.config import parse_run_config
    from empc_core.observers import JsonlLog, JsonlLogOptions
    from empc_core.runner import build_session

    return SessionRun(build_session(parse_run_config(config, "configs/feeding.yaml"),
                                    extra_observers=[JsonlLog(JsonlLogOptions(path=log))]), log)


def right_answer(domain, request) -> dict:
    """What a person who sees the food well chooses on the feeding domain's tablet: the true
    option; for a drawing the first numbered spots (and named direction) whose bite the domain's
    geometry judges acquired. Returns ``{"option": str}`` or ``{"spots": [numbers from 1],
    "direction": label or None}``."""
    import itertools

    from empc_feeding.acquisition import Action, judge

    if request.query.form == "choice":
        return {"option": request.truth}
    fields = request.fields
    item = domain.plate.item(request.step.info["item"])
    crop = domain.crops[item.name]
    skill = request.step.skill
    spots = fields["candidates"]
    needed = int(fields["points"])
    for chosen in itertools.permutations(range(len(spots)), needed):
        points = crop.from_px(np.asarray([spots[i] for i in chosen], dtype=float))
        for d in fields.get("directions") or [None]:
            action = Action.scoop(points[0], points[1]) if skill == "scoop" else \
                Action(points, crop.angle_from_image(d["angle"]))
            if judge(action, item, skill, domain.options.acquisition, domain.options.geometry).acquired:
                return {"spots": [i + 1 for i in chosen], "direction": None if d is None else d["label"]}
    raise AssertionError(f"no choice of spots acquires {item.name}: {spots}")


# ---------------------------------------------------------------- whole runs by keys and by switches


def wait_for_screen_change(page, run, number: int, timeout: float = 30.0) -> None:
    """Until the question ``number`` is no longer open (answered, or the run moved on)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        q = run.tablet.current
        if q is None or q.number != number:
            return
        page.wait_for_timeout(30)
    raise AssertionError(f"question {number} stayed open")


def screens(page, run, timeout: float):
    """The screen the page shows (:func:`visible_screen`), again on every turn, until the end
    screen; fails when the run raised or did not end within ``timeout`` [s]."""
    deadline = time.monotonic() + timeout
    while visible_screen(page) != "done":
        assert time.monotonic() < deadline, "the run did not end"
        assert run.error is None, run.error
        yield visible_screen(page)


def open_question(page, run, screen: str | None, answered: dict):
    """The tablet's open question when the page shows it (``screen`` is ``"question"`` and the
    title names its number) and it is not among ``answered`` yet; None otherwise, after 30 ms
    (for the page to move on)."""
    q = run.tablet.current
    if screen != "question" or q is None or q.outcome or q.number in answered or \
            not page.locator("#q-title").inner_text().startswith(f"Question {q.number}"):
        page.wait_for_timeout(30)
        return None
    return q


def keyboard_through(page, run, kb: Keyboard, stop_on: int | None = None, timeout: float = 240.0) -> dict:
    """Answer every question of ``run`` with the keyboard as a person who sees the food well,
    pressing Start / Continue as they come, until the end screen; Escape (Stop) once on question
    ``stop_on`` before answering it. What was done, for the test to check."""
    domain = run.session.domain
    done: dict = {"answers": {}, "stopped": False, "first": {}, "spans": {}}
    seen_stops = 0
    for screen in screens(page, run, timeout):
        if screen == "stopped":
            stops = len(run.events("stop"))
            f = focused(page)
            assert f["id"] == "continue", f"the stopped screen's focus is on {f}"
            kb.screen(f"stopped {page.locator('#stopped-title').inner_text()}")
            if stops != seen_stops:
                seen_stops = stops
            kb.press("Enter")
            wait_for(lambda: visible_screen(page) != "stopped", what="the run to go on")
            continue
        q = open_question(page, run, screen, done["answers"])
        if q is None:
            continue
        number = q.number
        first = focused(page)
        done["first"][number] = first
        kb.screen(f"question {number} {q.request.query.form} {q.request.step.skill}")
        if stop_on == number and not done["stopped"]:
            page.keyboard.press("Escape")  # Stop, from wherever the focus is
            wait_for(lambda: run.session.control.stopped_by == "tablet", what="the Stop")
            wait_for(lambda: visible_screen(page) == "stopped", what="the page to say it stopped")
            done["stopped"] = True
            continue
        shown_at = time.monotonic()
        answer = right_answer(domain, q.request)
        if "option" in answer:
            assert first["text"] == "Round", first  # the first answer has the focus
            kb.choose(answer["option"].capitalize())
        else:
            assert first["spot"] == "0", first  # the first numbered spot has the focus
            for n in answer["spots"]:
                at = focused(page)["spot"]
                kb.tab_to(lambda f, n=n: f["spot"] == str(n - 1), f"spot {n}", back=at is not None and n - 1 < int(at))
                kb.press("Enter")
            if answer["direction"]:
                kb.choose(answer["direction"])
            kb.choose("Send my drawing")
        done["answers"][number] = answer
        wait_for_screen_change(page, run, number)
        done["spans"][number] = (shown_at, time.monotonic(), q.request.query.form, q.request.step.skill)
        assert not focused(page)["body"], "the focus fell to the page body after an answer"
    return done


def scan_through(page, run, switch: Switch, timeout: float = 300.0) -> dict:
    """Answer every question of ``run`` with a switch, as :func:`keyboard_through` does with keys."""
    domain = run.session.domain
    done: dict = {"answers": {}, "spans": {}}
    for screen in screens(page, run, timeout):
        if screen == "stopped":
            switch.choose(lambda f: f["id"] == "continue", "Start / Continue")
            wait_for(lambda: visible_screen(page) != "stopped", what="the run to go on")
            continue
        q = open_question(page, run, screen, done["answers"])
        if q is None:
            continue
        shown_at = time.monotonic()
        answer = right_answer(domain, q.request)
        if "option" in answer:
            switch.choose(lambda f, o=answer["option"].capitalize(): f["text"] == o, answer["option"])
        else:
            for n in answer["spots"]:
                switch.choose(lambda f, n=n: f["spot"] == str(n - 1), f"spot {n}")
            if answer["direction"]:
                switch.choose(lambda f, d=answer["direction"]: f["label"] == d, answer["direction"])
            switch.choose(lambda f: f["text"] == "Send my drawing", "Send my drawing")
        done["answers"][q.number] = answer
        wait_for_screen_change(page, run, q.number)
        done["spans"][q.number] = (shown_at, time.monotonic(), q.request.query.form, q.request.step.skill)
    return done
