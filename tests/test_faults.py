"""A run killed with SIGKILL at random points loses nothing it had logged: every complete line
parses and matches the uninterrupted run's (apart from ``run_id`` and ``logged_at``)."""

from __future__ import annotations

import json
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
KILLS = 20


def _events(raw: bytes) -> tuple[list[dict], bytes]:
    """The complete lines as events without their run's id and write time, and the cut tail."""
    *lines, tail = raw.split(b"\n")
    events = []
    for line in lines:
        event = json.loads(line)
        event.pop("run_id")
        event.pop("logged_at")
        events.append(event)
    return events, tail


def _opened(proc: subprocess.Popen, log: Path) -> None:
    """Returns once the run has opened its log (or ended): its start-up is over."""
    deadline = time.monotonic() + 120
    while not log.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)


@pytest.mark.timeout(600)
@pytest.mark.subprocess
def test_sigkill_at_random_points_leaves_a_prefix_of_the_uninterrupted_log(tmp_path):
    # 40 steps (about 270 lines, several per step and attempt): the kills land between and
    # inside lines all through a run; the property does not depend on how long the run is. Each
    # kill waits until the run has opened its log, then lands at a random moment of its writing
    # (not of the interpreter's start-up, where there is nothing to cut).
    config = tmp_path / "long.yaml"
    config.write_text("domain: {name: feeding}\ntask: {steps: 40}\nseed: 3\n", encoding="utf-8")
    args = [sys.executable, "-m", "empc_core.cli", "run", str(config), "--quiet", "--log"]
    whole = tmp_path / "whole.jsonl"
    proc = subprocess.Popen(args + [str(whole)], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _opened(proc, whole)
    start = time.monotonic()
    assert proc.wait(600) == 0
    writing = time.monotonic() - start
    reference, tail = _events(whole.read_bytes())
    assert tail == b"" and reference[-1]["event"] == "session_end"
    rng = random.Random(0)
    cut_short = 0
    for k in range(KILLS):
        log = tmp_path / f"killed{k}.jsonl"
        proc = subprocess.Popen(args + [str(log)], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        _opened(proc, log)
        time.sleep(rng.uniform(0.0, writing))
        proc.send_signal(signal.SIGKILL)
        proc.wait(60)
        events, _ = _events(log.read_bytes()) if log.exists() else ([], b"")
        assert events == reference[: len(events)], k
        cut_short += len(events) < len(reference)
    assert cut_short >= KILLS // 2  # most kills landed mid-run
