"""``empc study`` on the command line: exit codes and messages."""

import subprocess
import sys
from pathlib import Path

import pytest

from empc_core.cli import main

HERE = Path(__file__).resolve().parent
SHORT = HERE / "short_study.yaml"


@pytest.mark.slow
def test_simulated_run_then_analyze(tmp_path, capsys):
    assert main(["study", "run", str(SHORT), "--out", str(tmp_path / "s"), "--simulated", "2"]) == 0
    out, err = capsys.readouterr()
    assert "2 simulated participants" in out
    assert "counterbalancing: 2 orders (Williams) × 2 levels of domain.options.plate: a complete block is 4 " \
        "participants" in err
    assert "warning: 2 participants are not balanced over the 4 (order, level) cells" in err
    assert sorted(p.name for p in (tmp_path / "s").iterdir() if p.is_dir()) == ["sim-001", "sim-002"]
    assert main(["study", "analyze", str(tmp_path / "s"), "--out", str(tmp_path / "r")]) == 0
    out, err = capsys.readouterr()
    assert "2 participants of 2 enrolled, 2 finished" in out
    assert "study analyze: tests" in err  # the progress bar, on stderr
    assert (tmp_path / "r" / "MANIFEST.json").exists()


def test_bad_inputs_exit_2_with_the_reason(tmp_path, capsys):
    assert main(["study", "run", str(SHORT), "--out", str(tmp_path), "--participant", "Jane Doe"]) == 2
    assert "pseudonymous ID" in capsys.readouterr().err
    assert main(["study", "run", str(SHORT), "--out", str(tmp_path), "--simulated", "2", "--ui"]) == 2
    assert "--simulated runs headless" in capsys.readouterr().err
    assert main(["study", "analyze", str(tmp_path / "nothing"), "--out", str(tmp_path / "r")]) == 2
    assert "not a folder" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main(["study", "analyze", str(tmp_path / "empty"), "--out", str(tmp_path / "r")]) == 2
    assert "holds no participant" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text(SHORT.read_text().replace("counterbalance", "counterbalanse") + "\ncounterbalance: latin\n")
    assert main(["study", "run", str(bad), "--out", str(tmp_path), "--simulated", "1"]) == 2
    assert "counterbalance: Input should be 'williams'" in capsys.readouterr().err


@pytest.mark.subprocess
def test_simulated_zero_is_refused_by_argparse(tmp_path):
    run = subprocess.run([sys.executable, "-m", "empc_core.cli", "study", "run", str(SHORT), "--out", str(tmp_path),
                          "--simulated", "0"], capture_output=True, text=True)
    assert run.returncode == 2 and "give a whole number ≥ 1" in run.stderr
