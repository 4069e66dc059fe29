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
    (["compare", "configs/feeding.yaml", "--out", "x", "--tau-w", "0.5", "0.3", "0.5"],
     "error: --tau-w: 0.5 is given twice; give each value once (a repeated one would count its rollouts twice"),
    (["replay", "run.jsonl", "--session", "0"], "argument --session: 0 is not allowed; give a whole number ≥ 1"),
    (["study", "gaze", "x", "--out", "x", "--max-gap", "-1"], "argument --max-gap: -1 is not allowed; give seconds in"),
    (["study", "gaze", "x", "--out", "x", "--threshold", "nan"], "argument --threshold: nan is not allowed"),
    (["study", "attach-video", "x", "--participant", "P1", "--run", "1", "--video", "v.avi", "--tolerance", "0"],
     "argument --tolerance: 0 is not allowed; give seconds in (0, 3600]"),
    (["run", "configs/feeding.yaml", "--ui", "--port", "70000"], "argument --port: 70000 is not a port; give 0"),
])
def test_bad_values_are_refused_before_anything_runs(args, message, tmp_path, capsys, monkeypatch):
    # through the CLI's main in this process, from the repository as `empc` would be run there
    # (argparse's refusal is its SystemExit(2)); the commands as processes of their own are
    # the other tests of this file
    from empc_core.cli import main

    monkeypatch.chdir(ROOT)
    try:
        code = main(list(args))
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and message in err and "Traceback" not in err, err
    assert not (ROOT / "x").exists()


@pytest.mark.subprocess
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


@pytest.mark.subprocess
def test_a_log_cut_mid_line_replays_its_complete_sessions_and_a_new_run_starts_on_a_new_line(tmp_path):
    import json

    log = tmp_path / "run.jsonl"
    first = empc("run", "configs/feeding.yaml", "--quiet", "--log", str(log))
    assert first.returncode == 0
    whole = log.read_bytes()
    log.write_bytes(whole + whole[: len(whole) // 3 + 7])  # a second session cut mid-line
    replay = empc("replay", str(log), "--session", "1")
    assert replay.returncode == 0 and "Skill Success" in replay.stdout
    lines = whole.count(b"\n") + (whole[: len(whole) // 3 + 7]).count(b"\n") + 1
    assert f"run.jsonl:{lines}: not a complete JSON event (cut by a crash?); skipped" in replay.stderr
    assert "session 2 is incomplete" in replay.stderr
    again = empc("run", "configs/feeding.yaml", "--quiet", "--log", str(log), "--seed", "4")
    assert again.returncode == 0
    events = []
    for line in log.read_bytes().split(b"\n"):
        try:
            events.append(json.loads(line))
        except ValueError:
            pass
    starts = [e for e in events if e["event"] == "session_start"]
    assert [e["seed"] for e in starts] == [1, 1, 4]  # the third run's first line is whole
    assert len({e["run_id"] for e in events}) == 2  # the cut copy repeats the first run's id
    assert all(isinstance(e["logged_at"], float) for e in events)
    third = empc("replay", str(log))
    assert third.returncode == 0 and "Skill Success" in third.stdout


@pytest.mark.subprocess
def test_run_and_replay_print_the_same_metric_names(tmp_path):
    log = tmp_path / "run.jsonl"
    run = empc("run", "configs/feeding.yaml", "--log", str(log))
    replay = empc("replay", str(log))
    tail = lambda text: text[text.index("metrics (fractions"):]  # noqa: E731
    assert tail(run.stdout) == tail(replay.stdout)
    assert "Engagement Accuracy" in tail(run.stdout) and "engagement_acc" not in tail(run.stdout)


@pytest.mark.subprocess
def test_compare_works_from_any_directory_with_the_packaged_study(tmp_path):
    out = subprocess.run([sys.executable, "-m", "empc_core.cli", "compare", str(ROOT / "configs" / "meal_prep.yaml"),
                          "--out", str(tmp_path / "cmp"), "--rollouts", "1", "--no-progress"], cwd=tmp_path,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "cmp" / "compare.csv").read_text(encoding="utf-8").startswith("g_des,method,")


@pytest.mark.subprocess
def test_a_killed_reproduce_over_an_old_output_never_looks_complete(tmp_path, small_paper_study):
    import json
    import signal
    import time

    # the paper's study on a small grid: every table, figure, report and manifest entry is still
    # written, and what the kill may leave does not depend on how many conditions were run
    out = tmp_path / "study"
    args = [sys.executable, "-m", "empc_core.cli", "reproduce", "--out", str(out), "--config", str(small_paper_study),
            "--rollouts", "1", "--no-progress"]
    assert subprocess.run(args, cwd=tmp_path, capture_output=True, timeout=600).returncode == 0
    manifest = json.loads((out / "MANIFEST.json").read_text(encoding="utf-8"))
    assert manifest["complete"] and "table1.csv" in manifest["files"] and "report.md" in manifest["files"]
    for name, digest in manifest["files"].items():
        import hashlib

        assert hashlib.sha256((out / name).read_bytes()).hexdigest() == digest, name
    # A second run killed while it writes its results: the old manifest is gone from the start.
    proc = subprocess.Popen(args[:-1] + ["--rollouts", "2"], cwd=tmp_path, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 300
    while (out / "MANIFEST.json").exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait(60)
    if proc.returncode == -signal.SIGKILL:
        assert not (out / "MANIFEST.json").exists()
    else:  # it finished before the kill: then it is complete, with a manifest of its own
        assert json.loads((out / "MANIFEST.json").read_text(encoding="utf-8"))["command"].endswith("--rollouts 2")


@pytest.mark.timeout(600)
@pytest.mark.subprocess
def test_what_the_commands_print_reads_plainly(tmp_path):
    import json

    bench = empc("bench", "--json", "--instances", "2", "--large-instances", "1")
    assert bench.returncode == 0 and isinstance(json.loads(bench.stdout), list)  # stdout is the JSON alone
    assert "bench: |A|=" in bench.stderr  # progress on stderr
    run = empc("run", "configs/feeding.yaml")
    assert "False" not in run.stdout and "True" not in run.stdout
    rows = [line for line in run.stdout.splitlines() if line[:3].strip().isdigit()]
    assert rows and len({line.index(" yes ") if " yes " in line[:60] else -1 for line in rows} - {-1}) >= 1
    assert "steps with workload w_t <= tau_w" in run.stdout
    out = tmp_path / "study"
    reproduce = empc("reproduce", "--out", str(out), "--rollouts", "1", "--no-progress")
    assert reproduce.returncode == 0, reproduce.stderr
    assert f"wrote {out}/: the CSVs and PNGs of every table and figure, report.md, MANIFEST.json" in reproduce.stdout
    assert "the paper's claims: " in reproduce.stdout and " of 16 hold" in reproduce.stdout  # 1 rollout: some may not


def _main(args, capsys, monkeypatch):
    from empc_core.cli import main

    monkeypatch.chdir(ROOT)
    try:
        code = main([str(a) for a in args])
    except SystemExit as exc:
        code = exc.code
    return code, capsys.readouterr()


def test_a_run_refuses_before_it_starts_to_write_its_log_or_state_where_it_would_lose_something(
        tmp_path, capsys, monkeypatch):
    # every refusal comes before the session runs (nothing printed on stdout) and leaves every file as it was
    config = tmp_path / "feeding.yaml"
    config.write_text((ROOT / "configs/feeding.yaml").read_text())
    state = tmp_path / "me.json"
    state.write_text('{"estimator": "open_loop"}\n')
    (tmp_path / "afile").write_text("x")
    notes = tmp_path / "notes.txt"
    notes.write_text("the participant's notes\n")
    cases = [
        (["--log", config], f"--log {config}: it is the run config itself; give another file"),
        (["--estimator-state", config], f"--estimator-state {config}: it is the run config itself"),
        (["--log", tmp_path], f"{tmp_path}: is a directory; --log takes a file to append the session to"),
        (["--estimator-state", tmp_path], f"--estimator-state {tmp_path}: a folder, not a file; give a file's path"),
        (["--log", tmp_path / "afile" / "run.jsonl"],
         f"--log {tmp_path / 'afile' / 'run.jsonl'}: cannot be written ({tmp_path / 'afile'} is not a folder this user "
         "can write); give a path in a writable folder"),
        (["--estimator-state", tmp_path / "afile" / "me.json"], "is not a folder this user can write"),
        (["--log", state, "--estimator-state", state],
         f"--log and --estimator-state are the same file ({state}); give each its own"),
        (["--log", notes], f"--log {notes}: the file exists and is not an empc log (its first line is not a JSON "
                           "event); --log appends to it, so give a new file or the log of earlier sessions"),
        (["--log", state], f"--log {state}: the file exists and is not an empc log"),
    ]
    before = {p: p.read_bytes() for p in (config, state, notes, tmp_path / "afile")}
    for extra, message in cases:
        code, out = _main(["run", config, "--quiet", *extra], capsys, monkeypatch)
        assert code == 2 and message in out.err and "Traceback" not in out.err, (extra, out.err)
        assert "metrics" not in out.out, extra
    assert {p: p.read_bytes() for p in before} == before
    # an empc log is appended to, as before
    log = tmp_path / "run.jsonl"
    for _ in range(2):
        code, out = _main(["run", config, "--quiet", "--log", log], capsys, monkeypatch)
        assert code == 0, out.err
    assert sum(line.startswith('{"event": "session_start"') for line in log.read_text().splitlines()) == 2


def test_a_saved_state_of_another_estimator_is_refused_and_kept(tmp_path, capsys, monkeypatch):
    state = tmp_path / "me.json"
    code, out = _main(["run", "configs/feeding_particle.yaml", "--quiet", "--estimator-state", state], capsys,
                      monkeypatch)
    assert code == 0 and "wrote the estimator's state (particle)" in out.out, out.err
    saved = state.read_bytes()
    code, out = _main(["run", "configs/feeding.yaml", "--quiet", "--estimator-state", state], capsys, monkeypatch)
    assert code == 2 and "metrics" not in out.out
    assert out.err.strip() == (
        f"error: --estimator-state {state}: it is the state of the estimator 'particle', and this run's is "
        "'open_loop' (estimator.name in configs/feeding.yaml); the run would start afresh and write over what "
        "'particle' learned: run with a config whose estimator is 'particle', or give another file")
    assert state.read_bytes() == saved
    # the same estimator goes on from it
    code, out = _main(["run", "configs/feeding_particle.yaml", "--quiet", "--estimator-state", state], capsys,
                      monkeypatch)
    assert code == 0 and state.read_bytes() != saved
