"""Bad values on the command line are refused before anything runs (exit 2, the option, the
value and what is allowed); a closed pipe ends quietly; output files get normal permissions."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from empc_core.atomic import write_text_atomic

ROOT = Path(__file__).resolve().parents[1]


def empc(*args, **kw):
    return subprocess.run([sys.executable, "-m", "empc_core.cli", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=120, **kw)


@pytest.mark.parametrize("args, message", [
    (["run", "configs/feeding.yaml", "--seed", "-1"], "argument --seed: -1 is not allowed; give a whole number ≥ 0"),
    (["run", "configs/feeding.yaml", "--seed", "1.5"], "argument --seed: '1.5' is not a whole number"),
    (["reproduce", "--out", "x", "--rollouts", "0"], "argument --rollouts: 0 is not allowed; give a whole number ≥ 1"),
    (["reproduce", "--out", "x", "--workers", "0"], "argument --workers: 0 is not allowed; give a whole number ≥ 1"),
    (["bench", "--instances", "0"], "argument --instances: 0 is not allowed; give a whole number ≥ 1"),
    (["bench", "--large-instances", "-3"], "argument --large-instances: -3 is not allowed"),
    (["compare", "configs/feeding.yaml", "--out", "x", "--tau-w", "nan"], "argument --tau-w: nan is not allowed; give a number in [0, 1]"),
    (["compare", "configs/feeding.yaml", "--out", "x", "--tau-w", "1.5"], "argument --tau-w: 1.5 is not allowed"),
    (["compare", "configs/feeding.yaml", "--out", "x", "--rollouts", "0"], "argument --rollouts: 0 is not allowed"),
    (["replay", "run.jsonl", "--session", "0"], "argument --session: 0 is not allowed; give a whole number ≥ 1"),
    (["run", "configs/feeding.yaml", "--ui", "--port", "70000"], "argument --port: 70000 is not a port; give 0"),
])
def test_bad_values_are_refused_before_anything_runs(args, message, tmp_path):
    out = empc(*args)
    assert out.returncode == 2 and message in out.stderr and "Traceback" not in out.stderr, out.stderr
    assert not (ROOT / "x").exists()


def test_a_closed_pipe_ends_the_run_quietly():
    proc = subprocess.Popen([sys.executable, "-m", "empc_core.cli", "run", "configs/feeding.yaml"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    first = proc.stdout.readline()
    proc.stdout.close()  # like `| head -1`
    _, err = proc.communicate(timeout=120)
    assert first.startswith(b"domain feeding") and proc.returncode == 0 and err == b"", err


def test_atomic_output_has_the_permissions_open_would_give(tmp_path):
    old = os.umask(0o022)
    try:
        write_text_atomic(tmp_path / "a.csv", "x\n")
        os.umask(0o077)
        write_text_atomic(tmp_path / "b.csv", "x\n")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "a.csv").stat().st_mode) == 0o644
    assert stat.S_IMODE((tmp_path / "b.csv").stat().st_mode) == 0o600
