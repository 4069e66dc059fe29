"""Simulated participants killed with SIGKILL at random moments, resumed by running the same
command again: nothing lost, nothing repeated; and the same folder on every executor."""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from empc_core.study.schema import load_study
from empc_core.study.store import read_events

from .test_protocol import SHORT, _check_complete

CLI = [sys.executable, "-m", "empc_core.cli", "study", "run", str(SHORT), "--simulated", "2", "--executor", "serial"]


def _answers_and_steps(folder: Path):
    strip = {"at", "logged_at", "run_id", "response_time_s"}
    answers = [{k: v for k, v in e.items() if k not in strip} for e in read_events(folder / "protocol.jsonl")
               if e["event"] == "answer"]
    runs = {}
    for log in sorted(folder.glob("run-*.jsonl")):
        runs[log.name] = [{k: v for k, v in e.items() if k not in strip} for e in read_events(log)
                          if e["event"] == "step_end"]
    return answers, runs


def _lines(folder: Path) -> int:
    """Complete lines written so far in the folder's append-only logs."""
    if not folder.exists():
        return 0
    return sum(p.read_bytes().count(b"\n") for p in folder.rglob("*.jsonl"))


@pytest.mark.timeout(600)
@pytest.mark.subprocess
def test_sigkill_at_random_moments_then_resume(tmp_path, forked_cli):
    # every command is a process of its own, forked from one interpreter that has imported the
    # command line and run the study once (tests/conftest.py): the kills and resumes are as
    # with `python -m empc_core.cli`, without the interpreter's start-up each time
    args = CLI[3:]
    commands = forked_cli(args + ["--out", str(tmp_path / "warm")])
    whole = tmp_path / "whole"
    assert commands.run(args + ["--out", str(whole)]) == 0
    study = load_study(SHORT)
    total = _lines(whole)
    rng = random.Random(7)
    kills = 0
    for trial in range(8):
        out = tmp_path / f"killed{trial}"
        # kill when the folder holds a random share of the lines the whole command writes: a moment
        # of the protocol, not of the clock, so a slow machine kills at the same places
        target = rng.randint(1, total - 1)
        child = commands.start(args + ["--out", str(out)])
        deadline = time.monotonic() + 120
        while _lines(out) < target and time.monotonic() < deadline:
            time.sleep(0.002)
        os.kill(child, signal.SIGKILL)  # (its pid until reaped: ended or not, the kill reaches no other process)
        status = commands.status()
        assert status in (signal.SIGKILL, 0), status
        kills += status == signal.SIGKILL
        before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} if out.exists() else {}
        assert commands.run(args + ["--out", str(out)]) == 0
        for path, data in before.items():  # what was written before the kill is still there, unchanged
            assert path.read_bytes().startswith(data), path
        for pid in ("sim-001", "sim-002"):
            _check_complete(out / pid, study, whole / pid, kills_per_log=1)
            assert _answers_and_steps(out / pid) == _answers_and_steps(whole / pid)
    assert kills >= 6  # (a trial whose command finished between two looks is not killed)


@pytest.mark.subprocess
def test_the_same_folder_on_every_executor(tmp_path):
    base = [sys.executable, "-m", "empc_core.cli", "study", "run", str(SHORT), "--simulated", "3"]
    subprocess.run(base + ["--out", str(tmp_path / "serial"), "--executor", "serial"], check=True, capture_output=True)
    subprocess.run(base + ["--out", str(tmp_path / "pool"), "--executor", "process", "--workers", "2"], check=True,
                   capture_output=True)
    for pid in ("sim-001", "sim-002", "sim-003"):
        assert _answers_and_steps(tmp_path / "serial" / pid) == _answers_and_steps(tmp_path / "pool" / pid)
        a = json.loads((tmp_path / "serial" / pid / "participant.json").read_text())
        b = json.loads((tmp_path / "pool" / pid / "participant.json").read_text())
        assert a == b
