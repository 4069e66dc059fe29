"""How fast the robot-side watchdog stops the arm when empc dies: ``--kills`` times, an
``empc run`` of an embodied feeding run (a process of its own, the ``ros2`` driver) against the
fake robot in this process (its watchdog: the logic of ``ros2/empc_watchdog`` with the shipped
parameters), killed with SIGKILL at a random moment 0.1-0.8 s into a motion (the arm at half
speed, so the motion still runs). Figures, on this process's monotonic clock:

* *kill → cancel sent*: the kill to the watchdog's first cancel request;
* *last heartbeat → cancel sent*: the last heartbeat the fake robot heard to that request (the
  timeout, ``heartbeat_timeout_s``, plus up to one ``check_period_s``);
* *kill → goal ended*: the kill to the goal's end (cancelled, the arm held where it is);
* *arm travel after the kill*: the largest joint change from the kill to the end [rad].

All on loopback in one machine: on a robot, add the DDS hop from rosbridge to the watchdog and
the controller's braking. Run from the repository root:
``python benchmarks/bench_watchdog.py [--kills N] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[1]
if str(_ROOT) not in sys.path:  # runnable from a checkout without installing
    sys.path.insert(0, str(_ROOT))

import numpy as np  # noqa: E402

from empc_core.rehearse.fake_robot import FakeRobot, FakeRobotOptions  # noqa: E402
from empc_core.plugins import load_robot  # noqa: E402
from empc_watchdog import CancelRequest  # noqa: E402

CONFIG = """domain: {{name: feeding, options: {{model: embodied, plate: thanksgiving}}}}
driver: {{name: ros2, options: {{url: "{url}"}}}}
user: {{g_des: 0.5, tau_w: 0.5, impacts: {{draw_points: 1.0, shape_mcq: 0.5}}}}
task: {{steps: 3}}
seed: 1
"""


def _wait(predicate, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.002)
    return True


def one_kill(rng: random.Random, folder: Path) -> dict[str, float] | None:
    from empc_core.robots.kinova_gen3 import HOME

    fake = FakeRobot(load_robot("kinova_gen3"), HOME, FakeRobotOptions(port=0, speed=0.5))
    fake.start()
    config = folder / "run.yaml"
    config.write_text(CONFIG.format(url=fake.url))
    process = subprocess.Popen([sys.executable, "-m", "empc_core.cli", "run", str(config), "--quiet"],
                               cwd=_ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        if not _wait(lambda: any(g.status == "executing" for g in fake.goals), 90):
            return None
        goal = next(g for g in fake.goals if g.status == "executing")
        time.sleep(rng.uniform(0.1, 0.8))
        if goal.status != "executing":
            return None
        at_kill = fake.positions.copy()
        os.kill(process.pid, signal.SIGKILL)
        killed = time.monotonic()
        process.wait(10)
        if not _wait(lambda: goal.status != "executing", 5):
            return None
        time.sleep(0.05)
        cancels = [t for t, r in fake.watchdog.requests if isinstance(r, CancelRequest) and t >= killed]
        return {"kill_to_cancel_ms": (cancels[0] - killed) * 1e3,
                "beat_to_cancel_ms": (cancels[0] - fake.heartbeats[-1]) * 1e3,
                "kill_to_end_ms": (goal.ended_at - killed) * 1e3,
                "travel_rad": float(np.max(np.abs(fake.positions - at_kill))),
                "status": goal.status}
    finally:
        if process.poll() is None:
            process.kill()
        fake.stop()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--kills", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    rng = random.Random(args.seed)
    rounds = []
    with tempfile.TemporaryDirectory() as tmp:
        while len(rounds) < args.kills:
            result = one_kill(rng, Path(tmp))
            if result is not None:  # (a motion that ended before the kill: tried again)
                rounds.append(result)
    figures = {}
    for key in ("kill_to_cancel_ms", "beat_to_cancel_ms", "kill_to_end_ms", "travel_rad"):
        values = [r[key] for r in rounds]
        figures[key] = {"median": statistics.median(values), "max": max(values)}
    figures["statuses"] = sorted({r["status"] for r in rounds})
    figures["kills"] = len(rounds)
    if args.json:
        print(json.dumps(figures, indent=2))
    else:
        print(f"{len(rounds)} kills, statuses {figures['statuses']}")
        for key, unit in (("kill_to_cancel_ms", "ms"), ("beat_to_cancel_ms", "ms"), ("kill_to_end_ms", "ms"),
                          ("travel_rad", "rad")):
            print(f"{key:20s} median {figures[key]['median']:8.3f} {unit}   max {figures[key]['max']:8.3f} {unit}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
