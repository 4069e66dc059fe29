"""Bad logs and bad arguments of `empc export`: a clear error or warning naming the file and the
line, never a traceback, and never an output that looks complete when it is not."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from empc_core.cli import main

sys.path.insert(0, str(Path(__file__).resolve().parent))  # export_helpers, beside this file
from export_helpers import mcap_metadata, read_mcap, small_session, write_log  # noqa: E402

pytest.importorskip("mcap")


def run(capsys, *args) -> tuple[int, str, str]:
    code = main(["export", *map(str, args)])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_a_cut_last_line_is_named_skipped_and_the_rest_exported(tmp_path, capsys):
    log = write_log(tmp_path / "cut.jsonl", small_session())
    text = log.read_text(encoding="utf-8")
    log.write_text(text[: len(text) - 25], encoding="utf-8")  # a kill in the middle of session_end
    code, out, err = run(capsys, log, "--to", tmp_path / "cut.mcap")
    assert code == 0
    assert (f"warning: {log}:11: not a complete JSON event (the last line, cut short by a kill or a full disk?); "
            "skipped") in err
    # the session is now unfinished: said with the line it stops at, and in the file itself
    assert f"warning: {log}:10: session 1 (from line 1) is unfinished: it stops here, after step 2" in err
    # 10 events, 2 + 2 numbers, 7 + 7 arm, 1 marks, 2 /arm/clock (one per attempt with a trajectory)
    assert "wrote" in out and "(31 messages)" in out
    assert mcap_metadata(tmp_path / "cut.mcap")["empc"]["unfinished_sessions"] == "1"
    assert mcap_metadata(tmp_path / "cut.mcap")["empc.session.1"]["finished"] == "false"
    assert [m["data"]["event"] for m in read_mcap(tmp_path / "cut.mcap") if m["topic"].startswith("/events/")][-1] \
        == "step_end"


def test_a_cut_line_in_the_middle_is_named_and_skipped(tmp_path, capsys):
    events = small_session()
    log = tmp_path / "mid.jsonl"
    lines = [json.dumps({**e, "run_id": "r1"}) for e in events]
    lines[3] = lines[3][:40]
    log.write_text("\n".join(lines) + "\n", encoding="utf-8")
    code, _, err = run(capsys, log, "--to", tmp_path / "mid.mcap")
    assert code == 0 and err == f"warning: {log}:4: not a complete JSON event; skipped\n"
    assert not [m for m in read_mcap(tmp_path / "mid.mcap") if m["topic"] == "/events/answer"]


def test_an_unfinished_session_among_finished_ones_is_named(tmp_path, capsys):
    log = write_log(tmp_path / "two.jsonl", small_session(finished=False), run_id="r1")
    write_log(log, small_session(t0=3000.0), run_id="r2")
    code, _, err = run(capsys, log, "--to", tmp_path / "two.mcap")
    assert code == 0
    assert err.splitlines() == [f"warning: {log}:10: session 1 (from line 1) is unfinished: it stops here, after "
                                "step 2, without its session_end (the run did not finish); it is exported as far "
                                "as it goes and marked unfinished"]
    assert mcap_metadata(tmp_path / "two.mcap")["empc"]["unfinished_sessions"] == "1"


@pytest.mark.parametrize("content, says", [
    ("", "is empty: there is nothing to export (no file written)"),
    ("\n\n", "is empty: there is nothing to export (no file written)"),
    ('{"event": "sess\n[1, 2]\n', "has 2 line(s) and none of them is an event: there is nothing to export "
                                   "(no file written)"),
])
def test_a_log_without_events_is_an_error_and_writes_nothing(tmp_path, capsys, content, says):
    log = tmp_path / "none.jsonl"
    log.write_text(content, encoding="utf-8")
    for fmt in ("mcap", "rosbag2"):
        code, out, err = run(capsys, log, "--to", tmp_path / f"none.{fmt}", "--format", fmt)
        assert code == 2 and out == ""
        assert err.splitlines()[-1] == f"error: {log}: {says}"
        assert not (tmp_path / f"none.{fmt}").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["none.jsonl"]  # no temporary left behind


def test_missing_times_and_bad_arguments_are_refused_plainly(tmp_path, capsys):
    log = write_log(tmp_path / "s.jsonl", small_session())
    code, _, err = run(capsys, tmp_path / "absent.jsonl", "--to", tmp_path / "x.mcap")
    assert code == 2 and err == f"error: {tmp_path / 'absent.jsonl'}: cannot read: No such file or directory\n"
    code, _, err = run(capsys, tmp_path, "--to", tmp_path / "x.mcap")
    assert code == 2 and "is a directory; give a JSON Lines session log" in err
    code, _, err = run(capsys, log, "--to", tmp_path / "s.mcap", "--session", "2")
    assert code == 2 and err == f"error: {log}: --session 2: the log holds sessions 1 to 1\n"
    assert run(capsys, log, "--to", tmp_path / "s.mcap")[0] == 0
    code, _, err = run(capsys, log, "--to", tmp_path / "s.mcap")
    assert code == 2 and err == f"error: {tmp_path / 's.mcap'}: exists; give --force to replace it, or another --to\n"
    assert run(capsys, log, "--to", tmp_path / "s.mcap", "--force")[0] == 0
    code, _, err = run(capsys, log, "--to", log)
    assert code == 2 and "is the log itself" in err
    code, _, err = run(capsys, log, "--to", log / "x.mcap")
    assert code == 2 and err == f"error: --to {log / 'x.mcap'}: cannot be written ({log} is a file, not a folder); " \
                                "give another --to\n"
    (tmp_path / "folder").mkdir()
    (tmp_path / "folder" / "keep.txt").write_text("mine", encoding="utf-8")
    code, _, err = run(capsys, log, "--to", tmp_path / "folder", "--format", "rosbag2", "--force")
    assert code == 2 and "is not a rosbag2 folder (no metadata.yaml); --force replaces only a rosbag2 folder" in err
    assert (tmp_path / "folder" / "keep.txt").read_text(encoding="utf-8") == "mine"
    # the first event without a wall-clock time: there is no time to give it
    events = small_session()
    del events[0]["logged_at"]
    write_log(tmp_path / "untimed.jsonl", events)
    code, _, err = run(capsys, tmp_path / "untimed.jsonl", "--to", tmp_path / "u.mcap")
    assert code == 2 and f"{tmp_path / 'untimed.jsonl'}:1: logged_at: None is not a wall-clock time" in err
    # a later one takes the time of the one before it, said with its line
    events = small_session()
    events[2]["logged_at"] = "noon"
    write_log(tmp_path / "late.jsonl", events)
    code, _, err = run(capsys, tmp_path / "late.jsonl", "--to", tmp_path / "l.mcap")
    assert code == 0 and (f"warning: {tmp_path / 'late.jsonl'}:3: logged_at: 'noon' is not a wall-clock time "
                          "(seconds since the epoch); the event takes the time of the one before it") in err
    (query,) = [m for m in read_mcap(tmp_path / "l.mcap") if m["topic"] == "/events/query"]
    assert query["log_time"] == 1_000_010_000_000
    # a field the export reads, of the wrong type: refused as the replay refuses it, nothing written
    events = small_session()
    step = next(i for i, e in enumerate(events) if e["event"] == "step_end")
    events[step]["engagement"] = "high"
    write_log(tmp_path / "typed.jsonl", events)
    code, _, err = run(capsys, tmp_path / "typed.jsonl", "--to", tmp_path / "t.mcap")
    assert code == 2 and not (tmp_path / "t.mcap").exists()
    assert err == (f"error: {tmp_path / 'typed.jsonl'}:{step + 1}: this 'step_end' event cannot be exported (could "
                   "not convert string to float: 'high'); the line was changed, or not written by `empc run --log` "
                   "(docs/cli.md lists every event's fields); no file written\n")


@pytest.mark.subprocess
def test_the_command_never_prints_a_traceback(tmp_path):
    log = tmp_path / "cut.jsonl"
    log.write_text('{"event": "session_start", "logged_at": 1.0, "run_id": "a"}\n{"event": "st', encoding="utf-8")
    for args in (["--to", str(tmp_path / "o.mcap")], ["--to", str(tmp_path / "o.bag"), "--format", "rosbag2"],
                 ["--to", str(tmp_path / "o.mcap"), "--format", "csv"]):
        proc = subprocess.run([sys.executable, "-m", "empc_core.cli", "export", str(log), *args],
                              capture_output=True, text=True, timeout=120)
        assert "Traceback" not in proc.stderr, proc.stderr
        if "csv" in args:
            assert proc.returncode == 2 and "invalid choice: 'csv'" in proc.stderr
        else:
            assert proc.returncode == 0 and f"{log}:2: not a complete JSON event (the last line" in proc.stderr
