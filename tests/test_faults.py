"""A run killed with SIGKILL at random points loses nothing it had logged: every complete line
parses and matches the uninterrupted run's (apart from ``run_id`` and ``logged_at``)."""

from __future__ import annotations

import json
import os
import random
import signal
import time
from pathlib import Path

import pytest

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
def test_sigkill_at_random_points_leaves_a_prefix_of_the_uninterrupted_log(tmp_path, forked_cli):
    # 40 steps (about 270 lines, several per step and attempt): the kills land between and
    # inside lines all through a run; the property does not depend on how long the run is. Each
    # run is a process of its own, forked from one interpreter that has imported the command
    # (tests/conftest.py), and each kill lands at a random moment of its writing, from the
    # moment it opened its log.
    config = tmp_path / "long.yaml"
    config.write_text("domain: {name: feeding}\ntask: {steps: 40}\nseed: 3\n", encoding="utf-8")
    args = ["run", str(config), "--quiet", "--log"]
    runs = forked_cli(args + [str(tmp_path / "warm.jsonl")])

    def start(log: Path) -> int:
        pid = runs.start(args + [str(log)])
        deadline = time.monotonic() + 60
        while not log.exists() and time.monotonic() < deadline:
            time.sleep(0.002)
        return pid

    whole = tmp_path / "whole.jsonl"
    start(whole)
    begun = time.monotonic()
    assert runs.status() == 0
    writing = time.monotonic() - begun
    reference, tail = _events(whole.read_bytes())
    assert tail == b"" and reference[-1]["event"] == "session_end"
    rng = random.Random(0)
    cut_short = 0
    for k in range(KILLS):
        log = tmp_path / f"killed{k}.jsonl"
        pid = start(log)
        time.sleep(rng.uniform(0.0, writing))
        os.kill(pid, signal.SIGKILL)
        assert runs.status() in (signal.SIGKILL, 0), k  # killed, or it had ended already
        events, _ = _events(log.read_bytes()) if log.exists() else ([], b"")
        assert events == reference[: len(events)], k
        cut_short += len(events) < len(reference)
    assert cut_short >= KILLS // 2  # most kills landed mid-run
