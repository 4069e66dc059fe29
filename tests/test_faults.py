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
KILLS = 25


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


@pytest.mark.timeout(600)
@pytest.mark.subprocess
def test_sigkill_at_random_points_leaves_a_prefix_of_the_uninterrupted_log(tmp_path):
    config = tmp_path / "long.yaml"
    config.write_text("domain: {name: feeding}\ntask: {steps: 120}\nseed: 3\n", encoding="utf-8")
    args = [sys.executable, "-m", "empc_core.cli", "run", str(config), "--quiet", "--log"]
    whole = tmp_path / "whole.jsonl"
    start = time.monotonic()
    subprocess.run(args + [str(whole)], cwd=ROOT, check=True, capture_output=True, timeout=600)
    duration = time.monotonic() - start
    reference, tail = _events(whole.read_bytes())
    assert tail == b"" and reference[-1]["event"] == "session_end"
    rng = random.Random(0)
    cut_short = 0
    for k in range(KILLS):
        log = tmp_path / f"killed{k}.jsonl"
        proc = subprocess.Popen(args + [str(log)], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(rng.uniform(0.2, max(0.3, duration)))
        proc.send_signal(signal.SIGKILL)
        proc.wait(60)
        events, _ = _events(log.read_bytes()) if log.exists() else ([], b"")
        assert events == reference[: len(events)], k
        cut_short += len(events) < len(reference)
    assert cut_short >= KILLS // 2  # most kills landed mid-run
