"""How fast Stop reaches the arm: a tap pressed the way the tablet presses it
(``RunControl.stop("tablet")``, from a thread of its own) during a motion of an embodied feeding
run (``configs/feeding.yaml``'s plate), ``--presses`` times, each at a random moment 0.1-0.8 s
into a motion, Continue 0.05 s after the stopped motion is logged.

* **Simulated arm** (issue 18): the ``simulated`` driver in real time (as under ``--ui``), the
  session logged to a JSON Lines file; *tap → motion stopped* from the log (the ``stop`` event's
  ``at`` to the ``motion_stopped`` event's ``at``, both rounded to the millisecond) and from the
  clocks (the press to the driver's ``MotionOutcome.ended_at``).
* **ROS 2 driver on the fake robot** (issue 20): the ``ros2`` driver connected over loopback to
  the fake robot (``empc_core.rehearse.fake_robot``) in this process, in real time; *tap → cancel
  received by the fake robot* (the press to the fake robot's receipt of ``cancel_action_goal``,
  one monotonic clock) and *tap → motion stopped* (the press to the end of the driver's
  ``execute``, the cancel confirmed and the arm's stopped pose heard).

Run from the repository root: ``python benchmarks/bench_stop.py [--presses N] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import random
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

_ROOT = Path(__file__).resolve().parents[1]
if str(_ROOT) not in sys.path:  # runnable from a checkout without installing
    sys.path.insert(0, str(_ROOT))

from empc_core.config import parse_run_config  # noqa: E402
from empc_core.drivers import SimulatedDriver, SimulatedDriverOptions  # noqa: E402
from empc_core.observers import JsonlLog, JsonlLogOptions  # noqa: E402
from empc_core.runner import build_session  # noqa: E402

FEEDING = {"domain": {"name": "feeding", "options": {"model": "embodied", "plate": "thanksgiving"}},
           "user": {"g_des": 0.5, "tau_w": 0.5, "impacts": {"draw_points": 1.0, "shape_mcq": 0.5}},
           "task": {"steps": 10}, "seed": 1}


class Presser:
    """Presses Stop at a random moment into each motion until ``presses`` presses, Continue
    after each stopped motion; keeps every press's clocks and every driver outcome."""

    def __init__(self, session: Any, presses: int, seed: int = 0):
        self.session, self.left = session, presses
        self.rng = random.Random(seed)
        self.pressed: list[tuple[float, float]] = []  # (time.monotonic(), time.time()) of each press
        self.stopped: list[dict[str, Any]] = []
        self.done = threading.Event()

    def on_event(self, event: dict[str, Any]) -> None:
        kind = event.get("event")
        if kind == "motion" and self.left > 0:
            self.left -= 1
            threading.Thread(target=self._press, args=(self.rng.uniform(0.1, 0.8),), daemon=True).start()
        elif kind == "motion_stopped":
            self.stopped.append(event)
            threading.Thread(target=self._continue, daemon=True).start()
        elif kind == "stop" and event.get("before") == "decision":  # the motion ended first: go on
            threading.Thread(target=self._continue, daemon=True).start()

    def _press(self, delay: float) -> None:
        time.sleep(delay)
        self.pressed.append((time.monotonic(), time.time()))
        self.session.control.stop("tablet")

    def _continue(self) -> None:
        time.sleep(0.05)
        if self.left <= 0 and len(self.stopped) >= len(self.pressed):
            self.done.set()
        self.session.control.resume("tablet")

    def close(self) -> None:
        pass


class Outcomes:
    """Wraps a driver's ``execute`` to keep each stopped outcome with the monotonic time it ended."""

    def __init__(self, driver: Any):
        self.stopped: list[tuple[float, Any]] = []
        execute = driver.execute

        def timed(motion):
            outcome = execute(motion)
            if outcome.stopped:
                self.stopped.append((time.monotonic(), outcome))
            return outcome

        driver.execute = timed


def run_until_pressed(session: Any, presser: Presser, timeout: float) -> None:
    """Run ``session`` in a thread until every press was made and answered; then end it."""
    from empc_core.testing import SessionThread

    run = SessionThread(session).start()
    if not presser.done.wait(timeout):
        raise SystemExit(f"timed out after {timeout} s with {len(presser.stopped)} stopped motions")
    run.end(30)
    if run.error is not None:
        raise run.error


def after_each(presses: list[float], ends: list[float]) -> list[float]:
    """For each press, the time [ms] to the first of ``ends`` after it and before the next press."""
    ends, out = sorted(ends), []
    for i, pressed in enumerate(presses):
        following = presses[i + 1] if i + 1 < len(presses) else float("inf")
        found = [e for e in ends if pressed <= e < following]
        if found:
            out.append(1e3 * (found[0] - pressed))
    return out


def stats(values_ms: list[float]) -> dict[str, float]:
    return {"n": len(values_ms), "median_ms": round(statistics.median(values_ms), 2),
            "max_ms": round(max(values_ms), 2)}


def simulated(presses: int) -> dict[str, Any]:
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "run.jsonl"
        session = build_session(parse_run_config(FEEDING), "<bench>", extra_observers=[JsonlLog(JsonlLogOptions(path=log))])
        session.driver = SimulatedDriver(SimulatedDriverOptions(timing="real_time"))
        outcomes = Outcomes(session.driver)
        presser = Presser(session, presses)
        session.observers.append(presser)
        run_until_pressed(session, presser, timeout=60.0 * presses)
        for obs in session.observers:
            obs.close()
        events = [json.loads(line) for line in log.read_text().splitlines()]
    from_log, stops = [], None
    for e in events:
        if e["event"] == "stop":
            stops = e
        elif e["event"] == "motion_stopped":
            from_log.append(1e3 * (e["at"] - stops["at"]))
    clocks = after_each([wall for _, wall in presser.pressed], [o.ended_at for _, o in outcomes.stopped])
    return {"from_the_log": stats(from_log), "from_the_clocks": stats(clocks)}


def ros2(presses: int) -> dict[str, Any]:
    from empc_core.rehearse.fake_robot import FakeRobot, FakeRobotOptions
    from empc_core.plugins import load_robot

    from empc_core.robots.kinova_gen3 import HOME

    fake = FakeRobot(load_robot("kinova_gen3"), HOME, FakeRobotOptions(port=0))
    fake.start()
    try:
        cfg = parse_run_config({**FEEDING, "driver": {"name": "ros2", "options": {"url": fake.url}}})
        session = build_session(cfg, "<bench>")
        outcomes = Outcomes(session.driver)
        presser = Presser(session, presses)
        session.observers.append(presser)
        run_until_pressed(session, presser, timeout=60.0 * presses)
        session.driver.close()
    finally:
        fake.stop()
    cancels = [g.cancel_received_at for g in fake.goals if g.cancel_received_at is not None]
    presses_at = [mono for mono, _ in presser.pressed]
    to_cancel = after_each(presses_at, cancels)
    stopped = after_each(presses_at, [ended for ended, _ in outcomes.stopped])
    return {"to_cancel_received": stats(to_cancel), "to_motion_stopped": stats(stopped),
            "cancels_received": len(cancels)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--presses", type=int, default=25, help="Stop presses per part (>= 20)")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--only", choices=("simulated", "ros2"), default=None)
    args = parser.parse_args()
    if args.presses < 1:
        parser.error("--presses must be >= 1")
    out: dict[str, Any] = {"presses": args.presses}
    if args.only in (None, "simulated"):
        out["simulated"] = simulated(args.presses)
    if args.only in (None, "ros2"):
        out["ros2_fake_robot"] = ros2(args.presses)
    if args.json:
        print(json.dumps(out, indent=2))
        return
    for part, figures in out.items():
        if part == "presses":
            continue
        for name, value in figures.items():
            print(f"{part:<16} {name:<20} {value}")


if __name__ == "__main__":
    main()
