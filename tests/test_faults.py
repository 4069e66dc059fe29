"""A run killed with SIGKILL at random points loses nothing it had logged: every complete line
parses and matches the uninterrupted run's (apart from ``run_id`` and ``logged_at``)."""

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


# One interpreter imports the command and runs it once (so that every module a run needs is
# loaded), then forks a fresh process for each run asked of it on stdin: "<log path>" starts
# `empc run CONFIG --quiet --log <log path>` and prints the child's pid; an empty line then
# reaps it and prints its wait status (so a pid killed is always the run's, ended or not).
# The runs killed are processes of their own, as with `python -m empc_core.cli`, without the
# interpreter's start-up each time.
FORKER = """
import contextlib, io, os, sys
from empc_core.cli import main

config, warm = sys.argv[1:3]
with contextlib.redirect_stdout(io.StringIO()):
    main(["run", config, "--quiet", "--log", warm])
print("ready", flush=True)
while log := sys.stdin.readline().strip():
    sys.stdout.flush()
    pid = os.fork()
    if pid == 0:
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 1)
        os.dup2(null, 2)
        os._exit(main(["run", config, "--quiet", "--log", log]))
    print(pid, flush=True)
    sys.stdin.readline()  # reaped only when asked: until then its pid is the child's, alive or not
    print(os.waitpid(pid, 0)[1], flush=True)
"""


class Runs:
    """The forking interpreter above, for ``config``."""

    def __init__(self, tmp_path: Path, config: Path):
        script = tmp_path / "forker.py"
        script.write_text(FORKER, encoding="utf-8")
        self.proc = subprocess.Popen([sys.executable, str(script), str(config), str(tmp_path / "warm.jsonl")],
                                     cwd=ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        assert self.proc.stdout.readline() == "ready\n"

    def start(self, log: Path) -> int:
        """Starts a run logging to ``log``; returns once it has opened its log (its pid)."""
        self.proc.stdin.write(f"{log}\n")
        self.proc.stdin.flush()
        pid = int(self.proc.stdout.readline())
        deadline = time.monotonic() + 60
        while not log.exists() and time.monotonic() < deadline:
            time.sleep(0.002)
        return pid

    def status(self) -> int:
        """The wait status of the run started last, once it has ended."""
        self.proc.stdin.write("\n")
        self.proc.stdin.flush()
        return int(self.proc.stdout.readline())

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait(60)


@pytest.mark.timeout(600)
@pytest.mark.subprocess
def test_sigkill_at_random_points_leaves_a_prefix_of_the_uninterrupted_log(tmp_path):
    # 40 steps (about 270 lines, several per step and attempt): the kills land between and
    # inside lines all through a run; the property does not depend on how long the run is. Each
    # kill lands at a random moment of the run's writing, from the moment it opened its log.
    config = tmp_path / "long.yaml"
    config.write_text("domain: {name: feeding}\ntask: {steps: 40}\nseed: 3\n", encoding="utf-8")
    runs = Runs(tmp_path, config)
    try:
        whole = tmp_path / "whole.jsonl"
        runs.start(whole)
        start = time.monotonic()
        assert runs.status() == 0
        writing = time.monotonic() - start
        reference, tail = _events(whole.read_bytes())
        assert tail == b"" and reference[-1]["event"] == "session_end"
        rng = random.Random(0)
        cut_short = 0
        for k in range(KILLS):
            log = tmp_path / f"killed{k}.jsonl"
            pid = runs.start(log)
            time.sleep(rng.uniform(0.0, writing))
            os.kill(pid, signal.SIGKILL)
            assert runs.status() in (signal.SIGKILL, 0), k  # killed, or it had ended already
            events, _ = _events(log.read_bytes()) if log.exists() else ([], b"")
            assert events == reference[: len(events)], k
            cut_short += len(events) < len(reference)
    finally:
        runs.close()
    assert cut_short >= KILLS // 2  # most kills landed mid-run
