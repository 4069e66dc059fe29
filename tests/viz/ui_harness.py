"""Test tooling for the browser views: a small domain with pictures, free ports, headless
Chromium, and a session served by :class:`empc_core.viz.app.UiApp` in a worker thread.

Used by ``tests/viz/test_ui.py`` and by ``benchmarks/bench_ui.py`` and
``benchmarks/ui_screenshots.py``.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import shutil
import socket
import threading
import time
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np

from empc_core.config import parse_run_config
from empc_core.defaults import deep_merge
from empc_core.domain import (Answer, Attempt, AttemptResult, ConfidenceModel, Domain, DomainContext,
                              InteractionType, QueryRequest, QuerySet, Skill, SkillLibrary, TaskPlan, TaskStep,
                              content)
from empc_core.observers import JsonlLog, JsonlLogOptions
from empc_core.plugins import get_registry, reset_registry
from empc_core.runner import build_session
from empc_core.testing import SessionThread

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run"]
COLORS = {"red": (214, 48, 49), "green": (39, 174, 96), "blue": (41, 98, 255)}
HOME = [0.0, 0.26, 3.14, -2.27, 0.0, 0.96, 1.57]  # Kinova Gen3 home [rad]
REACH = [0.3, 0.6, 3.14, -1.9, 0.0, 1.2, 1.57]  # a pose above the table [rad]


def picture(t: int, height: int = 240, width: int = 320) -> tuple[np.ndarray, str, tuple[float, float]]:
    """The item image of step ``t``: a coloured disc on a plate; its colour and centre [px]."""
    color = list(COLORS)[t % len(COLORS)]
    yy, xx = np.mgrid[0:height, 0:width] + 0.5
    image = np.empty((height, width, 3), dtype=np.uint8)
    image[:] = (196, 164, 120)
    image[np.hypot(xx - width / 2, yy - height / 2) < 0.45 * height] = (245, 245, 240)
    centre = (width / 2 + 40.0 * np.cos(t), height / 2 + 30.0 * np.sin(t))
    image[np.hypot(xx - centre[0], yy - centre[1]) < 28] = COLORS[color]
    return image, color, (float(centre[0]), float(centre[1]))


class ByName(ConfidenceModel):
    """``look`` is sure of itself (1), ``poke`` never is (0)."""

    def confidence(self, attempt: Attempt, rng: np.random.Generator) -> float:
        return 1.0 if attempt.step.skill == "look" else 0.0

    def floor(self, skill: str) -> float | None:
        """``look`` never needs help: no query assists it."""
        return 1.0 if skill == "look" else 0.0


class PictureDomain(Domain):
    """Two skills and two queries: ``color_mcq`` (choice, engagement-only) and ``draw_point``
    (a point and an angle on the item image, task-assistive for ``poke``). Options: ``plan``,
    the skill of each step in turn (cycled over ``T`` steps)."""

    name = "picture"
    robot = "kinova_gen3"
    robot_home = HOME

    def __init__(self, options: dict, context: DomainContext):
        self.plan = list(options.get("plan", ["look", "poke", "look"]))
        self.steps = context.steps
        self.skills = SkillLibrary([Skill("look", "look at the item"), Skill("poke", "poke the item")])
        self.queries = QuerySet([
            InteractionType("color_mcq", 1, 1, 0.5, frozenset(), "choice"),
            InteractionType("draw_point", 2, 2, 1.0, frozenset({"poke"}), "points"),
        ], self.skills)
        self.confidence_model = ByName()

    def task_plan(self, rng: np.random.Generator) -> TaskPlan:
        steps = [TaskStep(t, self.plan[(t - 1) % len(self.plan)], f"item_{t}") for t in range(1, self.steps + 1)]
        return TaskPlan(steps, self.skills)

    def prepare_attempt(self, step: TaskStep, index: int, rng: np.random.Generator) -> Attempt:
        return Attempt(step, index)

    @content("color_mcq")
    def _colour(self, query: InteractionType, attempt: Attempt) -> QueryRequest:
        image, color, _ = picture(attempt.step.index)
        return QueryRequest(query, attempt.step, attempt.index, "What colour is the item?",
                            options=list(COLORS), image=image, truth=color)

    @content("draw_point")
    def _point(self, query: InteractionType, attempt: Attempt) -> QueryRequest:
        image, _, centre = picture(attempt.step.index)
        return QueryRequest(query, attempt.step, attempt.index, "Where should I poke it, and at what angle?",
                            image=image, fields={"points": 1, "angle": True},
                            truth={"points": [list(centre)], "angle": 0.0})

    def execute(self, attempt: Attempt, answer: Answer | None, rng: np.random.Generator) -> AttemptResult:
        ok = attempt.step.skill == "look" or answer is not None
        trajectory = {"times": [0.0, 0.6, 1.2], "positions": [HOME, REACH, HOME]}
        return AttemptResult(ok, used_answer=answer is not None, reason="" if ok else "no point given",
                             info={"trajectory": trajectory})


@contextlib.contextmanager
def picture_domain() -> Iterator[None]:
    """Register :class:`PictureDomain` as domain ``picture`` for the duration."""
    get_registry().add("domain", "picture", PictureDomain, "tests.viz")
    try:
        yield
    finally:
        reset_registry()


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def picture_session(log: Path | None, responder: dict | None = None, **sections: Any):
    """A session of the picture domain logging to ``log`` (None: no log); the tablet answers
    unless ``responder`` says otherwise. Four steps, look / poke / look / look, no retries.

    The safety watchdog is off unless ``safety`` says otherwise: these sessions test other
    things, often with no page open; ``tests/viz/test_safety_browser.py`` and
    ``tests/test_safety.py`` run with it on, as a participant's run does by default."""
    base = {"domain": {"name": "picture"}, "responder": responder or {"name": "tablet", "options": {"port": 0}},
            "task": {"steps": 4, "max_retries": 0}, "user": {"g_des": 0.9}, "seed": 0,
            "safety": {"require_stop_device": False}}
    cfg = parse_run_config(deep_merge(base, sections))
    return build_session(cfg, extra_observers=[] if log is None else [JsonlLog(JsonlLogOptions(path=log))])


def logged_run(log: Path, **sections: Any) -> None:
    """A :func:`picture_session` answered by the simulated user, run to its end, logging to
    ``log`` (appended to: a log may hold several sessions)."""
    with picture_domain():
        session = picture_session(log, responder={"name": "simulated_user"}, **sections)
        session.run()
        for observer in session.observers:
            observer.close()


def read_log(path: Path) -> list[dict[str, Any]]:
    """The events of a log that may still be written: its complete lines (a line longer than
    the writer's buffer reaches the file in pieces, so the last one may not have its end yet)."""
    lines = path.read_bytes().split(b"\n")[:-1]  # (what follows the last newline is not complete)
    return [json.loads(line) for line in lines if line.strip()]


def chromium_available() -> bool:
    return shutil.which(CHROMIUM) is not None


class SharedBrowser:
    """One headless Chromium for a whole test process, launched the first time it is asked for
    (:meth:`get`) and again if it has gone; :meth:`close` ends it. ``tests/viz/conftest.py``
    installs one as :data:`SHARED` for the session, so that every browser test of an xdist
    worker uses the same chromium, each in contexts of its own."""

    def __init__(self) -> None:
        self._playwright: Any = None
        self._browser: Any = None

    def get(self) -> Any:
        if self._browser is None or not self._browser.is_connected():
            self.close()
            from playwright.sync_api import sync_playwright

            self._playwright = sync_playwright().start()
            self._browser = self._playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        return self._browser

    def close(self) -> None:
        browser, playwright = self._browser, self._playwright
        self._browser = self._playwright = None
        try:
            if browser is not None:
                browser.close()
        finally:
            if playwright is not None:
                playwright.stop()


SHARED: SharedBrowser | None = None
"""The process's shared chromium while a test session runs (None: :func:`browser` launches one)."""


@contextlib.contextmanager
def browser() -> Iterator[Any]:
    """A headless Chromium (the system one) driven by Playwright: the shared one when
    :data:`SHARED` is set (the contexts and pages opened in it are closed on leaving, the
    browser stays), otherwise one launched for the duration."""
    if SHARED is not None:
        chromium = SHARED.get()
        try:
            yield chromium
        finally:
            for context in list(chromium.contexts):
                context.close()
        return
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        chromium = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            yield chromium
        finally:
            chromium.close()


def open_view(chromium: Any, url: str, shows: str, width: int = 1280, height: int = 800,
              requests: list[str] | None = None) -> Any:
    """A page showing ``url`` once the text ``shows`` is visible on it; the address of every
    request it makes is appended to ``requests`` when given."""
    page = chromium.new_page(viewport={"width": width, "height": height})
    if requests is not None:
        page.on("request", lambda request: requests.append(request.url))
    page.goto(url)
    page.get_by_text(shows).first.wait_for(timeout=30_000)  # a deadline: the monitor's first draw, loaded
    return page


def wait_for(predicate: Callable[[], Any], timeout: float = 10.0, what: str = "condition") -> Any:
    """Poll ``predicate`` until it is truthy (its value) or fail after ``timeout`` [s]."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.02)


def slider_input(page: Any, label: str) -> Any:
    """The number box beside the viser slider labelled ``label``."""
    slider_id = page.locator("label", has_text=label).first.get_attribute("for")
    return page.locator(f"[id='{slider_id}'] ~ div input.mantine-NumberInput-input").first


def set_slider(page: Any, label: str, value: float) -> None:
    """Type ``value`` into the slider labelled ``label``, as a user would."""
    box = slider_input(page, label)
    box.fill(str(value))
    box.press("Enter")


def dismiss_notices(page: Any, text: str = "Software WebGL rendering") -> None:
    """Close the notifications containing ``text`` (headless Chromium renders WebGL in
    software, and viser says so)."""
    notices = page.locator(".mantine-Notification-root", has_text=text)
    for i in range(notices.count()):
        notices.nth(i).locator("button").first.click()


# ---------------------------------------------------------------- a session answered on the tablet


STEADY_LINK_S = 10.0
"""The tablet's link timeout [s] in the browser tests that are not about the link: on a loaded
machine the page's heartbeat can come later than the real 1.5 s, and a link lost by chance
changes what such a test sees. The link's own tests (``test_safety_browser.py``,
``tests/test_safety.py``) keep the real value."""


class SessionRun(SessionThread):
    """A built session answered on its tablet (``session.responder``, started here; ``url`` its
    address), logging to ``log``, run in a thread once started (:meth:`start`); the safety
    watchdog as the session has it (on for a tablet run, so it waits for Start). Unless
    ``steady_link`` is False or the run's tablet options name one, the link times out after
    :data:`STEADY_LINK_S`."""

    def __init__(self, session: Any, log: Path, steady_link: bool = True):
        super().__init__(session)
        self.tablet = session.responder
        if steady_link and "link_timeout_s" not in self.tablet.options.model_fields_set:
            self.tablet.options.link_timeout_s = STEADY_LINK_S
        self.tablet.start()
        self.url = self.tablet.local_url
        self.log = log

    def events(self, kind: str | None = None) -> list[dict]:
        events = read_log(self.log) if self.log.exists() else []
        return [e for e in events if kind is None or e["event"] == kind]

    def close(self) -> None:
        self.session.control.close()
        self.tablet.close()
        self.thread.join(10)
        for observer in self.session.observers:
            close = getattr(observer, "close", None)
            if close is not None:
                close()


# ---------------------------------------------------------------- the safety watchdog


class SafetyRun(SessionRun):
    """A picture-domain session of ``look`` steps answered by the tablet (watchdog on by
    default, g_des 0: nothing asked unless ``user`` says otherwise), in a thread;
    every motion takes ``motion_s`` (an observer sleeps on it), so a run lasts long enough to
    be watched."""

    def __init__(self, log: Path, steps: int = 40, motion_s: float = 0.05, tablet: dict | None = None,
                 start: bool = True, **sections):
        with picture_domain():
            session = picture_session(log, responder={"name": "tablet", "options": {"port": 0, "lock_ms": 0,
                                                                                   **(tablet or {})}},
                                      **{"task": {"steps": steps, "max_retries": 0}, "user": {"g_des": 0.0},
                                         "safety": {"require_stop_device": None},
                                         "domain": {"name": "picture", "options": {"plan": ["look"]}},
                                         **sections})
        self.said: list[str] = []
        session.responder.watchdog._say = self.said.append
        session.observers.append(SlowMotion(motion_s))
        super().__init__(session, log, steady_link=False)  # the link is what these runs are about
        if start:
            self.start()


def safety_runs(folder: Path):
    """Make :class:`SafetyRun` s logging into ``folder`` (``make(**kwargs)``); closes them all
    when the generator is closed. The body of the ``runs`` fixtures of the safety tests."""
    made: list[SafetyRun] = []

    def make(**kwargs: Any) -> SafetyRun:
        run = SafetyRun(folder / f"run{len(made)}.jsonl", **kwargs)
        made.append(run)
        return run

    yield make
    for run in made:
        run.close()


BROWSER_NEEDS = ("starlette", "playwright", "axe_playwright_python")
"""The packages a browser test needs (``pytest.importorskip`` each)."""


def browser_mark() -> Any:
    """The ``pytestmark`` of a browser test module: skipped without Debian's chromium."""
    import pytest

    for name in BROWSER_NEEDS:
        pytest.importorskip(name)
    return pytest.mark.skipif(not chromium_available(),
                              reason="needs Debian's chromium at /usr/bin/chromium (apt-get install -y chromium)")


class SlowMotion:
    """An observer that makes every motion take ``seconds`` of wall time."""

    def __init__(self, seconds: float):
        self.seconds = seconds

    def on_event(self, event):
        if event["event"] == "motion":
            time.sleep(self.seconds)

    def close(self):
        pass



class HeartbeatClient:
    """A stand-in for the tablet's page (``websockets``): a WebSocket client in a thread of its own that pings
    every ``heartbeat_s`` while ``alive`` (clear it and the link falls silent, as when the
    Wi-Fi goes), keeps the latest view and sends what it is told to."""

    def __init__(self, tablet: Any):
        self.url = f"ws://127.0.0.1:{tablet.server.port}/ws?t={tablet.token}"
        self.origin = f"http://127.0.0.1:{tablet.server.port}"
        self.heartbeat = tablet.options.heartbeat_s
        self.alive = threading.Event()
        self.alive.set()
        self.view: dict | None = None
        self.acks: list[dict] = []
        self.closed = threading.Event()
        self._outbox: list[dict] = []
        self._quit = False
        self._thread = threading.Thread(target=lambda: asyncio.run(self._main()), daemon=True)
        self._thread.start()

    async def _main(self):
        import websockets

        async with websockets.connect(self.url, origin=self.origin) as ws:
            async def receive():
                async for text in ws:
                    message = json.loads(text)
                    if message["type"] == "view":
                        self.view = message
                    elif message["type"] == "ack":
                        self.acks.append(message)

            reader = asyncio.create_task(receive())
            try:
                while not self._quit and not reader.done():
                    while self._outbox:
                        await ws.send(json.dumps(self._outbox.pop(0)))
                    if self.alive.is_set():
                        await ws.send('{"type":"ping"}')
                    await asyncio.sleep(min(0.05, self.heartbeat))
            finally:
                reader.cancel()
        self.closed.set()

    def send(self, message: dict) -> None:
        self._outbox.append(message)

    def close(self) -> None:
        self._quit = True
        self._thread.join(5)


class StallingProxy:
    """A TCP proxy on 127.0.0.1 standing in for the Wi-Fi between the tablet and the server.
    :meth:`stall` makes every connection, open or new, stop forwarding without closing (the
    link is gone, nobody said so); :meth:`restore` lets new connections through again (those
    open during the stall stay dead, as on a real network)."""

    def __init__(self, target_port: int):
        self.target_port = target_port
        self._stalled = False
        self._epoch = 0
        self._loop = asyncio.new_event_loop()
        ready = threading.Event()

        async def pump(reader, writer, epoch):
            try:
                while True:
                    data = await reader.read(65536)
                    if not data:
                        break
                    if self._stalled or epoch != self._epoch:
                        continue  # swallowed: the link is dead
                    writer.write(data)
                    await writer.drain()
            except (ConnectionError, OSError):
                pass
            finally:
                if not self._stalled and epoch == self._epoch:
                    with contextlib.suppress(Exception):
                        writer.close()

        async def handle(client_reader, client_writer):
            epoch = self._epoch
            try:
                server_reader, server_writer = await asyncio.open_connection("127.0.0.1", self.target_port)
            except OSError:
                client_writer.close()
                return
            await asyncio.gather(pump(client_reader, server_writer, epoch), pump(server_reader, client_writer, epoch))

        async def main():
            self._server = await asyncio.start_server(handle, "127.0.0.1", 0)
            self.port = self._server.sockets[0].getsockname()[1]
            ready.set()
            async with self._server:
                with contextlib.suppress(asyncio.CancelledError):  # close() ends it
                    await self._server.serve_forever()

        self._thread = threading.Thread(target=lambda: self._loop.run_until_complete(main()), daemon=True)
        self._thread.start()
        ready.wait(5)

    def url(self, tablet_url: str) -> str:
        """``tablet_url`` (a loopback address with the token) through the proxy."""
        return tablet_url.replace(f":{self.target_port}/", f":{self.port}/")

    def stall(self) -> None:
        self._stalled = True

    def restore(self) -> None:
        self._epoch += 1
        self._stalled = False

    def close(self) -> None:
        self._loop.call_soon_threadsafe(self._server.close)


# ---------------------------------------------------------------- the participant's tablet

DEVICES = {
    "phone": {"viewport": {"width": 390, "height": 844}, "is_mobile": True, "has_touch": True,
              "device_scale_factor": 2},
    "tablet": {"viewport": {"width": 1024, "height": 768}, "is_mobile": False, "has_touch": True,
               "device_scale_factor": 1},
}

# What a person's screen must satisfy, measured in the page: every visible control at least
# 44 × 44 CSS px, every visible text at least 16 px, and the question's picture inside the
# viewport and under neither the header nor the Stop bar.
LAYOUT_CHECK = """() => {
  const problems = [];
  const visible = (el) => { const r = el.getBoundingClientRect(); const s = getComputedStyle(el);
    return r.width > 0 && r.height > 0 && s.visibility !== 'hidden' && s.display !== 'none'; };
  for (const el of document.querySelectorAll('button, input, select, a, [role=button]')) {
    if (!visible(el)) continue;
    const r = el.getBoundingClientRect();
    if (r.width < 44 || r.height < 44) problems.push(`target ${el.textContent.trim()} is ${r.width}x${r.height}`);
  }
  const walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
  while (walker.nextNode()) {
    const node = walker.currentNode;
    if (!node.textContent.trim()) continue;
    const el = node.parentElement;
    if (!visible(el) || el.closest('.visually-hidden')) continue;
    const size = parseFloat(getComputedStyle(el).fontSize);
    if (size < 16) problems.push(`text "${node.textContent.trim().slice(0, 30)}" is ${size}px`);
  }
  const picture = document.getElementById('q-picture');
  let pictureBox = null;
  if (picture && visible(picture)) {
    const p = picture.getBoundingClientRect();
    pictureBox = {x: p.x, y: p.y, width: p.width, height: p.height};
    const stop = document.querySelector('.stopbar').getBoundingClientRect();
    const bar = document.querySelector('.bar').getBoundingClientRect();
    if (p.bottom > stop.top + 0.5) problems.push(`picture bottom ${p.bottom} under the Stop bar at ${stop.top}`);
    if (p.top < bar.bottom - 0.5) problems.push('picture under the header');
    if (p.right > innerWidth + 0.5 || p.left < -0.5) problems.push('picture wider than the screen');
  }
  return {problems, picture: pictureBox, width: innerWidth, height: innerHeight};
}"""


def tablet_page(chromium: Any, url: str, device: str = "phone", shows: str | None = None) -> Any:
    """A touch page of the given device size showing the tablet at ``url`` (once ``shows`` is
    visible on it, when given)."""
    context = chromium.new_context(**DEVICES[device])
    page = context.new_page()
    page.goto(url)
    if shows:
        page.get_by_text(shows).first.wait_for(timeout=15_000)
    return page


def unlocked(page: Any, timeout: float = 10_000) -> None:
    """Wait until the open question's inputs take taps again (its ``lock_ms`` lock is over):
    as long as the page locks them, no fixed time."""
    page.locator("#question:not(.locked)").wait_for(timeout=timeout)


def enabled(locator: Any, timeout: float = 10.0) -> Any:
    """Wait until ``locator`` (a button that locks for a moment, such as Continue or Start,
    whose lock is aria-disabled) takes a press; the locator."""
    wait_for(lambda: locator.is_enabled(), timeout=timeout, what="the button to unlock")
    return locator


def axe_violations(page: Any, impacts: tuple[str, ...] = ("serious", "critical")) -> list[str]:
    """axe-core's violations of the given impacts on ``page``, one line each."""
    from axe_playwright_python.sync_playwright import Axe

    results = Axe().run(page)
    return [f"{v['id']} ({v['impact']}): {v['help']} at {[n['target'] for n in v['nodes']]}"
            for v in results.response["violations"] if v.get("impact") in impacts]


@contextlib.contextmanager
def monitored_run(cfg: Any) -> Iterator[Any]:
    """The run of ``cfg`` played to its end under a started monitor (a free port; the simulated
    arm not in real time) and every event drawn: the monitor, closed on leaving."""
    from empc_core.runner import build_session
    from empc_core.viz.monitor import MonitorObserver, MonitorOptions

    monitor = MonitorObserver(MonitorOptions(port=0))
    monitor.live = False
    session = build_session(cfg, extra_observers=[monitor])
    monitor.bind(session.domain, driver=session.driver)
    monitor.start()
    try:
        session.run()
        assert monitor.flush(10.0)
        yield monitor
    finally:
        monitor.close()


@contextlib.contextmanager
def monitor_on_simulated_driver(speed: float = 4.0) -> Iterator[tuple[Any, Any, Any]]:
    """A started monitor (the Gen3 drawn at 60 Hz, on a free port) bound to a simulated driver
    playing in real time ``speed`` times faster, with a live run begun: ``(chain, monitor,
    driver)``; the monitor is closed on leaving."""
    from empc_core.drivers import DriverRun, SimulatedDriver, SimulatedDriverOptions
    from empc_core.plugins import load_robot
    from empc_core.run_control import RunControl
    from empc_core.viz.monitor import MonitorObserver, MonitorOptions

    chain = load_robot("kinova_gen3")
    monitor = MonitorObserver(MonitorOptions(port=0, robot="kinova_gen3", arm_hz=60.0))
    monitor.robot_loader = load_robot
    driver = SimulatedDriver(SimulatedDriverOptions(timing="real_time", speed=speed))
    monitor.bind(None, driver=driver)
    monitor.start()
    try:
        driver.begin_run(DriverRun(RunControl(), live=True))
        yield chain, monitor, driver
    finally:
        monitor.close()
