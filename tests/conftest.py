"""Fixtures shared by the core tests."""

from __future__ import annotations

import json
import logging
import subprocess
import sys
from typing import Any
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))  # robot_harness, beside this file


@pytest.fixture(scope="module")
def cluster():
    """A Dask LocalCluster of 2 single-threaded worker processes on 127.0.0.1 (its address)."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR) as local:
        yield local.scheduler_address


@pytest.fixture
def small_paper_study(tmp_path):
    """The paper's simulation study (``paper_sim.yaml``) on a 2 × 2 × 2 grid that holds Table I's
    condition and Fig. 3b's g_des, with two tuned values and two values of each appendix sweep:
    ``empc reproduce --config`` on it still writes every table and figure, from 104 conditions
    instead of the paper's 60 × 17 and more (its path, in ``tmp_path``). For the tests of how
    the files are written, not of what the paper's grid gives."""
    import yaml

    study = yaml.safe_load((ROOT / "empc_core/defaults/paper_sim.yaml").read_text(encoding="utf-8"))
    study["grid"] = {"g_des": [0.2, 0.8], "p_success": [0.8, 1.0], "tau_w": [0.5, 1.0]}
    study["methods"]["WorkloadAware"]["tune"]["values"] = [0.0, 4.0]
    study["appendix"]["query_impact"]["values"] = [0.5, 1.0]
    study["appendix"]["lambda_g"]["values"] = study["appendix"]["lambda_g"]["values"][1:3]
    path = tmp_path / "small_paper_sim.yaml"
    path.write_text(yaml.safe_dump(study, sort_keys=False), encoding="utf-8")
    return path


# One interpreter that imports the command line and runs a first command (so that every module
# the commands need is loaded), then forks a process of its own for each command asked of it
# on stdin (a JSON list of arguments) and prints the child's pid; an empty line then reaps the
# child and prints its wait status, so a pid the test signals is always its command's, ended or
# not. Each command runs in a fresh process, as with `python -m empc_core.cli`, without the
# interpreter's start-up each time.
FORKING_CLI = """
import contextlib, io, json, os, sys
from empc_core.cli import main

with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
    main(json.loads(sys.argv[1]))
print("ready", flush=True)
while line := sys.stdin.readline().strip():
    sys.stdout.flush()
    pid = os.fork()
    if pid == 0:
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 1)
        os.dup2(null, 2)
        os._exit(main(json.loads(line)))
    print(pid, flush=True)
    sys.stdin.readline()
    print(os.waitpid(pid, 0)[1], flush=True)
"""


class ForkedCommands:
    """The forking interpreter above, warmed by running ``warm`` (command-line arguments)."""

    def __init__(self, folder: Path, warm: list[str]):
        script = folder / "forking_cli.py"
        script.write_text(FORKING_CLI, encoding="utf-8")
        self.proc = subprocess.Popen([sys.executable, str(script), json.dumps(warm)], cwd=ROOT, stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, text=True)
        assert self.proc.stdout.readline() == "ready\n", "the forking interpreter did not start"

    def start(self, args: list[str]) -> int:
        """Starts ``empc ARGS`` in a process of its own; its pid."""
        self.proc.stdin.write(json.dumps(args) + "\n")
        self.proc.stdin.flush()
        return int(self.proc.stdout.readline())

    def status(self) -> int:
        """The wait status of the command started last, once it has ended (0: it exited with 0;
        9: SIGKILL ended it)."""
        self.proc.stdin.write("\n")
        self.proc.stdin.flush()
        return int(self.proc.stdout.readline())

    def run(self, args: list[str]) -> int:
        """Runs ``empc ARGS`` to its end in a process of its own; its wait status."""
        self.start(args)
        return self.status()

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait(60)


@pytest.fixture
def forked_cli(tmp_path):
    """Makes :class:`ForkedCommands` (``make(warm)``) for the tests that kill commands at random
    moments; closes them after the test."""
    made = []

    def make(warm: list[str]) -> ForkedCommands:
        made.append(ForkedCommands(tmp_path, warm))
        return made[-1]

    yield make
    for commands in made:
        commands.close()


@pytest.fixture
def tablet():
    """Makes started tablets on a free loopback port (``make(**TabletOptions fields)``); closes
    them all after the test."""
    from empc_core.tablet import TabletOptions, TabletResponder

    made = []

    def make(**options):
        t = TabletResponder(TabletOptions(port=0, **options))
        t.start()
        made.append(t)
        return t

    yield make
    for t in made:
        t.close()


def pytest_collection_modifyitems(items):
    """A test that takes the shared chromium or a Dask cluster is in the ``browser`` or the
    ``subprocess`` tier whether or not its module says so (``make test-fast`` leaves it out)."""
    for item in items:
        names = getattr(item, "fixturenames", ())
        if "chromium" in names:
            item.add_marker(pytest.mark.browser)
        if "cluster" in names:
            item.add_marker(pytest.mark.subprocess)
    # the files with slow tiers first (each file kept whole, in its own order), so that the two
    # workers end on short tests instead of one waiting for the other's last browser run
    slow = ("browser", "realtime", "subprocess", "slow")
    first: dict[Any, int] = {}
    for item in items:
        tiered = any(item.get_closest_marker(m) for m in slow)
        first[item.path] = min(first.get(item.path, 1), 0 if tiered else 1)
    order = {id(item): k for k, item in enumerate(items)}
    items.sort(key=lambda item: (first[item.path], order[id(item)]))
