"""The operator's Ctrl-C and SIGTERM end ``empc run --ui`` with the arm held, even when the
process was started with SIGINT ignored (a script's background job inherits it so, and Python
then keeps ignoring it: the run went on, deaf to the operator)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from empc_core.operator_signals import REASONS, OperatorSignal, operator_signals


def test_within_the_block_both_signals_raise_and_the_handlers_before_come_back():
    before_term = signal.getsignal(signal.SIGTERM)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # as a background job inherits it
    try:
        with operator_signals():
            for signum, code in ((signal.SIGINT, 130), (signal.SIGTERM, 143)):
                with pytest.raises(OperatorSignal) as caught:
                    os.kill(os.getpid(), signum)
                    time.sleep(1.0)  # (the handler runs at the next bytecode; never reached)
                assert (caught.value.signum, caught.value.exit_code) == (signum, code)
                assert caught.value.reason == REASONS[signum]
                assert isinstance(caught.value, KeyboardInterrupt)  # the path Ctrl-C takes
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
        assert signal.getsignal(signal.SIGTERM) == before_term
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def test_off_the_main_thread_the_handlers_are_left_as_they_are():
    seen = []

    def body():
        with operator_signals():
            seen.append(signal.getsignal(signal.SIGTERM))

    before = signal.getsignal(signal.SIGTERM)
    worker = threading.Thread(target=body)
    worker.start()
    worker.join(5)
    assert seen == [before]


def _signalled(argv: list[str], cwd: Path, ready: str, signum: int, started=lambda: True) -> tuple[int, str]:
    """``empc ARGV`` started with SIGINT inherited ignored (as a script's background job starts
    it), sent ``signum`` once a line it prints starts with ``ready`` and ``started()`` holds;
    its exit code and all it printed (stdout and stderr, read as it comes: a full pipe would
    block the command). Fails the test if it does not end within 10 s of the signal."""
    proc = subprocess.Popen([sys.executable, "-m", "empc_core.cli", *argv], cwd=cwd, text=True,
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    said: list[str] = []
    seen = threading.Event()

    def read() -> None:
        for line in proc.stdout:
            said.append(line)
            if line.startswith(ready):
                seen.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        deadline = time.monotonic() + 60
        while not (seen.is_set() and started()):
            assert time.monotonic() < deadline and proc.poll() is None, "".join(said)
            time.sleep(0.05)
        proc.send_signal(signum)
        try:
            exit_code = proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            pytest.fail(f"empc {argv[0]} did not end within 10 s of {signal.Signals(signum).name} with SIGINT "
                        "inherited ignored")
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    reader.join(5)
    return exit_code, "".join(said)


CONFIG = ("domain: {name: feeding, options: {model: abstract}}\ntask: {steps: 400}\nseed: 1\n"
          "user: {g_des: 0.0}\nresponder: {name: tablet, options: {lock_ms: 0}}\n")


@pytest.mark.subprocess
@pytest.mark.parametrize("ui", [True, False], ids=["--ui", "headless"])
@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)], ids=["SIGINT", "SIGTERM"])
def test_run_started_with_sigint_ignored_still_ends_on_the_operators_signal(tmp_path, signum, code, ui):
    # with the views, and without them (the tablet served by the responder itself)
    (tmp_path / "long.yaml").write_text(CONFIG if ui else CONFIG.replace("lock_ms: 0}", "lock_ms: 0, port: 0}"))
    log = tmp_path / "run.jsonl"
    # the views are up once the tablet's address is printed; the run began once it was held (no tablet)
    exit_code, said = _signalled(["run", "long.yaml", *(["--ui", "--port", "0"] if ui else []), "--log", str(log),
                                  "--quiet"], tmp_path, "tablet:", signum,
                                 started=lambda: log.exists() and '"event": "stop"' in log.read_text())
    assert exit_code == code, said
    assert "interrupted: the arm was told to stop where it is and will not move by itself" in said
    lines = log.read_text().splitlines(keepends=True)
    assert lines and all(line.endswith("\n") for line in lines)
    events = [json.loads(line) for line in lines]
    assert [e["source"] for e in events if e["event"] == "stop"] == ["watchdog"]  # held from the start
    assert not [e for e in events if e["event"] == "motion"]



def _a_logged_run(tmp_path) -> list[str]:
    (tmp_path / "short.yaml").write_text("domain: {name: feeding, options: {model: abstract}}\ntask: {steps: 3}\n")
    subprocess.run([sys.executable, "-m", "empc_core.cli", "run", "short.yaml", "--log", "run.jsonl", "--quiet"],
                   cwd=tmp_path, check=True, capture_output=True)
    return ["replay", "run.jsonl", "--ui", "--port", "0"]


def _the_fake_robot(tmp_path) -> list[str]:
    return ["fake-robot", str(Path(__file__).resolve().parents[1] / "configs" / "feeding_ros2.yaml"), "--port", "0"]


@pytest.mark.subprocess
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("command, ready", [(_a_logged_run, "replay: http"), (_the_fake_robot, "fake robot")],
                         ids=["replay --ui", "fake-robot"])
def test_a_command_that_serves_until_ctrl_c_hears_it_with_sigint_inherited_ignored(tmp_path, command, ready, signum):
    # (found by timing the README's commands from a script: the replay served on after Ctrl-C)
    exit_code, said = _signalled(command(tmp_path), tmp_path, ready, signum)
    assert exit_code == 0, said


STUDY = """name: signal_study
run:
  domain: {name: feeding, options: {model: abstract}}
  responder: {name: tablet, options: {on_timeout: wait, lock_ms: 0, port: 0}}
  task: {steps: 50}
  seed: 1
conditions:
  - {name: Autonomous, policy: {name: never_query}}
"""


@pytest.mark.subprocess
@pytest.mark.parametrize("signum, code, words", [(signal.SIGINT, 130, "Ctrl-C in the terminal"),
                                                 (signal.SIGTERM, 143, "SIGTERM: the system asked the run to end")],
                         ids=["SIGINT", "SIGTERM"])
def test_a_participants_study_started_with_sigint_ignored_ends_on_the_operators_signal(tmp_path, signum, code, words):
    # the protocol waits on the participant's tablet; the operator's signal ends it with a word
    # on what was kept and how to go on, whatever the process inherited
    (tmp_path / "study.yaml").write_text(STUDY)
    exit_code, said = _signalled(["study", "run", "study.yaml", "--participant", "P01", "--out", "out", "--port", "0"],
                                 tmp_path, "P01: part 1 of", signum)  # (the protocol's first part waits on the tablet)
    assert exit_code == code, said
    assert (f"P01: interrupted ({words}): the robot was held where it is and will not move by itself; what was "
            f"done is in {Path('out') / 'P01'}/; run the same command again to go on from there") in said
    assert "Traceback" not in said
    lines = (tmp_path / "out" / "P01" / "protocol.jsonl").read_text().splitlines(keepends=True)
    assert lines and all(line.endswith("\n") for line in lines)  # every line whole
