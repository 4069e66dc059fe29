"""Stop → cancel with the fake robot like ros2_kortex (issue 27): joint states at 1 kHz, the fault
state at 1 kHz, rosbridge 2.1's quirks, the fake robot in a process of its own (``empc
fake-robot --like kortex``), so that the figures of this process are the driver's alone.

* **Stop → cancel confirmed**: ``--presses`` times (≥ 20), a 0.3 rad joint_1 move of about 1 s
  is sent and Stop pressed (``RunControl.stop`` from a thread of its own, as the tablet presses)
  at a random moment 0.1-0.6 s after the goal went out; the figure is the press to the robot's
  ``action_result`` saying *canceled* (one round trip: cancel out, result back); and the press
  to the end of the driver's motion (the stopped pose heard too, within one throttled state). The robot then goes back where it started before the next press.
* **CPU of this process** while the joint states stream, for ``--idle`` seconds, with the
  driver's defaults (``state_throttle_ms: 50``: rosbridge's ``throttle_rate``) and without a
  throttle (every one of the 1000 per second to the driver and its state listener): process
  CPU seconds over wall seconds, in % of one core.

Run from the repository root: ``python benchmarks/bench_kortex_stop.py [--presses N] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import random
import re
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[1]
if str(_ROOT) not in sys.path:  # runnable from a checkout without installing
    sys.path.insert(0, str(_ROOT))

import numpy as np  # noqa: E402

from empc_core.drivers import DriverRun, Motion  # noqa: E402
from empc_core.drivers.ros2 import Ros2Driver, Ros2DriverOptions  # noqa: E402
from empc_core.plugins import load_robot  # noqa: E402
from empc_core.robots import plan_joint_motion  # noqa: E402
from empc_core.run_control import RunControl  # noqa: E402

GEN3 = tuple(f"joint_{i}" for i in range(1, 8))
HOME = [0.0, 0.26, 3.14, -2.27, 0.0, 0.96, 1.57]


def start_fake() -> tuple[subprocess.Popen, str]:
    process = subprocess.Popen([sys.executable, "-m", "empc_core.cli", "fake-robot", "--port", "0", "--home",
                                *map(str, HOME), "--like", "kortex", "--state-hz", "1000"], cwd=_ROOT,
                               stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    line = process.stdout.readline()
    match = re.search(r"rosbridge protocol on (ws://127\.0\.0\.1:\d+)", line)
    if not match:
        process.kill()
        raise SystemExit(f"the fake robot did not start: {line!r}")
    threading.Thread(target=lambda: [None for _ in process.stdout], daemon=True).start()  # keep its pipe drained
    return process, match.group(1)


def connect(url: str, **options) -> tuple[Ros2Driver, RunControl]:
    control = RunControl()
    driver = Ros2Driver(Ros2DriverOptions(url=url, connect_timeout_s=10, **options))
    driver.use_robot(load_robot("kinova_gen3"), HOME)
    control.add_listener(lambda kind, source: driver.on_stop(source) if kind == "stop" else None)
    driver.begin_run(DriverRun(control))
    return driver, control


def cpu_while_streaming(url: str, seconds: float, **options) -> dict[str, float]:
    driver, _ = connect(url, **options)
    heard = []
    driver.add_state_listener(lambda names, q: heard.append(1))
    time.sleep(0.5)
    heard.clear()
    wall, cpu = time.monotonic(), time.process_time()
    time.sleep(seconds)
    wall, cpu = time.monotonic() - wall, time.process_time() - cpu
    driver.close()
    return {"cpu_percent": round(100.0 * cpu / wall, 1), "states_per_s": round(len(heard) / wall, 1)}


def presses(url: str, count: int, seed: int) -> tuple[list[float], list[float]]:
    rng = random.Random(seed)
    chain = load_robot("kinova_gen3")
    driver, control = connect(url)
    took: list[float] = []
    returned: list[float] = []
    try:
        while len(took) < count:
            here = np.array(driver.live_positions(GEN3))
            there = here + [0.3 if len(took) % 2 == 0 else -0.3, 0, 0, 0, 0, 0, 0]
            motion = Motion("skewer", GEN3, (("approach", plan_joint_motion(chain, here, there, dt=0.02)),))
            pressed: list[float] = []

            def press() -> None:
                deadline = time.monotonic() + 5
                while driver._goal is None and time.monotonic() < deadline:
                    time.sleep(0.001)
                time.sleep(rng.uniform(0.1, 0.6))
                pressed.append(time.monotonic())
                control.stop("tablet")

            presser = threading.Thread(target=press, daemon=True)
            presser.start()
            outcome = driver.run(motion)
            presser.join(5)
            if outcome.stopped and pressed and driver.cancel_confirmed:
                returned.append(time.monotonic() - pressed[0])
                took.append(driver._goal_ended - pressed[0])  # (when the canceled result came)
            elif outcome.done:
                pass  # the move ended before the press (it is sent again)
            else:
                raise SystemExit(f"a press was not confirmed: {outcome.reason}")
            control.resume("tablet")
            time.sleep(0.05)
    finally:
        driver.close()
    return took, returned


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--presses", type=int, default=25, help="Stop presses (>= 20)")
    parser.add_argument("--idle", type=float, default=5.0, help="seconds of streaming per CPU figure")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    if args.presses < 20:
        parser.error("--presses: give at least 20")
    process, url = start_fake()
    try:
        throttled = cpu_while_streaming(url, args.idle)
        unthrottled = cpu_while_streaming(url, args.idle, state_throttle_ms=0, fault_throttle_ms=0)
        took, returned = presses(url, args.presses, args.seed)
    finally:
        process.stdin.write("quit\n")
        process.stdin.flush()
        try:
            process.wait(10)
        except subprocess.TimeoutExpired:
            process.kill()
    ms = [t * 1e3 for t in took]
    back = [t * 1e3 for t in returned]
    result = {"presses": len(ms), "stop_to_cancel_confirmed_ms": {
        "median": round(statistics.median(ms), 2), "max": round(max(ms), 2),
        "p90": round(float(np.percentile(ms, 90)), 2)},
        "stop_to_motion_stopped_ms": {"median": round(statistics.median(back), 2), "max": round(max(back), 2)},
        "cpu_streaming_throttled": throttled, "cpu_streaming_unthrottled": unthrottled}
    if args.json:
        print(json.dumps(result, indent=2))
        return
    print(f"Stop -> cancel confirmed, {len(ms)} presses, joint states at 1 kHz on the robot: median "
          f"{result['stop_to_cancel_confirmed_ms']['median']} ms, p90 {result['stop_to_cancel_confirmed_ms']['p90']} "
          f"ms, max {result['stop_to_cancel_confirmed_ms']['max']} ms (target: median <= 50 ms)")
    print(f"Stop -> motion stopped (cancel confirmed and the stopped pose heard): median "
          f"{result['stop_to_motion_stopped_ms']['median']} ms, max {result['stop_to_motion_stopped_ms']['max']} ms")
    print(f"this process while joint states stream, throttled (50 ms): {throttled['cpu_percent']} % of a core, "
          f"{throttled['states_per_s']} states/s heard")
    print(f"this process while joint states stream, unthrottled: {unthrottled['cpu_percent']} % of a core, "
          f"{unthrottled['states_per_s']} states/s heard")


if __name__ == "__main__":
    main()
