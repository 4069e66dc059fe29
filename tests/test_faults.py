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
    # (tests/conftest.py). A kill comes once the log holds a random share of the whole run's
    # bytes: a moment of the run, not of the clock, so a loaded machine kills at the same places.
    config = tmp_path / "long.yaml"
    config.write_text("domain: {name: feeding}\ntask: {steps: 40}\nseed: 3\n", encoding="utf-8")
    args = ["run", str(config), "--quiet", "--log"]
    runs = forked_cli(args + [str(tmp_path / "warm.jsonl")])
    whole = tmp_path / "whole.jsonl"
    assert runs.run(args + [str(whole)]) == 0
    size = whole.stat().st_size
    reference, tail = _events(whole.read_bytes())
    assert tail == b"" and reference[-1]["event"] == "session_end"
    rng = random.Random(0)
    cut_short = 0
    for k in range(KILLS):
        log = tmp_path / f"killed{k}.jsonl"
        target = rng.randint(1, size - 1)
        pid = runs.start(args + [str(log)])
        deadline = time.monotonic() + 60
        while (not log.exists() or log.stat().st_size < target) and time.monotonic() < deadline:
            time.sleep(0.001)
        os.kill(pid, signal.SIGKILL)  # (its pid until reaped: ended or not, the kill reaches no other process)
        assert runs.status() in (signal.SIGKILL, 0), k  # killed, or it had ended already
        events, _ = _events(log.read_bytes()) if log.exists() else ([], b"")
        assert events == reference[: len(events)], k
        cut_short += len(events) < len(reference)
    assert cut_short >= KILLS // 2  # most kills landed mid-run
